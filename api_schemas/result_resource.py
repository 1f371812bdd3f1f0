"""``/api/v1/jobs/{id}/result``: a finished job's solution summary and trajectory."""

from __future__ import annotations

from datetime import datetime

from pydantic import BaseModel

from api_schemas.solution import GearTrialSummary, SolverStatistics, StageSummary, Verification


class ResultPublic(BaseModel):
    job_id: int
    site_id: int
    scenario_id: int
    status: str
    message: str
    cycle_time_s: float | None
    fuel_g: float | None
    cost: float | None
    stages: list[StageSummary]
    verification: Verification | None
    solver: SolverStatistics
    gear_search: list[GearTrialSummary] = []  # every solve of a gear search; empty with gear_selection "fixed"
    point_count: int
    created_at: datetime
    trajectory_url: str | None
    csv_url: str | None
    json_url: str | None


class TrajectoryPublic(BaseModel):
    """Column name -> values on the time grid; ``stage`` holds stage names, every other column numbers."""

    job_id: int
    point_count: int
    columns: dict[str, list[float] | list[str]]
