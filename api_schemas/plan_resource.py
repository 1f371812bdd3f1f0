"""``/api/v1/sites/{id}/plans`` and ``/api/v1/plans/{id}``: shift plans and the job that makes each."""

from __future__ import annotations

from datetime import datetime

from pydantic import BaseModel

from api_schemas.job_resource import JobStatus
from api_schemas.page import PageFields
from api_schemas.plan_document import CycleOut, PlanDocument, VehicleOut


class PlanPublic(BaseModel):
    id: int
    site_id: int
    name: str
    job_id: int
    # The job's state: queued, running (progress: candidate solves done, then allocation, then simulation), ...
    status: JobStatus
    progress: float
    message: str
    created_at: datetime
    url: str
    # The finished plan, its per-vehicle events and cycle rows left out (GET .../vehicles, .../cycles).
    summary: PlanDocument | None


class PlansPublic(PageFields):
    data: list[PlanPublic]


class PlanVehiclesPublic(BaseModel):
    plan_id: int
    currency: str
    data: list[VehicleOut]
    count: int


class PlanCyclesPublic(BaseModel):
    plan_id: int
    currency: str
    fuel_model: str
    data: list[CycleOut]
    count: int
