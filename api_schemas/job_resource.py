"""``/api/v1/jobs``: optimization jobs and their progress."""

from __future__ import annotations

from datetime import datetime
from typing import Literal

from pydantic import BaseModel, Field

from api_schemas.common import StrictModel, WireInt
from api_schemas.page import PageFields

JobStatus = Literal["queued", "running", "succeeded", "failed", "cancelled"]
FINISHED_STATUSES: tuple[JobStatus, ...] = ("succeeded", "failed", "cancelled")


class JobCreate(StrictModel):
    # "2" (text) is refused: the document says integer (decision #506).
    scenario_id: WireInt = Field(ge=1, le=2**31 - 1)


class JobPublic(BaseModel):
    id: int
    site_id: int
    # A job optimizes one scenario or makes one shift plan: one of the two is set.
    scenario_id: int | None
    plan_id: int | None = None
    status: JobStatus
    # Share of the work done, 0..1, from real milestones (IPOPT iterations against the limit).
    progress: float
    message: str
    attempts: int
    created_at: datetime
    started_at: datetime | None
    finished_at: datetime | None
    url: str
    result_url: str | None


class JobsPublic(PageFields):
    data: list[JobPublic]
