"""``/api/v1/jobs/{id}/result``: the summary, the trajectory, and the trajectory files to download.

The trajectory is stored serialized (and gzipped) when the job finishes, so serving it costs a
read, not a re-encoding: a fleet system polling a 10,000-point trajectory is cheap to serve.
"""

from __future__ import annotations

import json
import re
from datetime import UTC
from typing import Annotated, Any

from fastapi import APIRouter, Header, Response
from fastapi.responses import JSONResponse
from sqlalchemy import select
from sqlalchemy.orm import Session

from api_schemas.http_errors import ErrorPublic
from api_schemas.result_resource import ResultPublic, TrajectoryPublic
from api_schemas.solution import TransportSolution
from backend.access import visible_job
from backend.dependencies import CallerDep, RowId, SessionDep
from backend.downloads import content_disposition
from backend.errors import COMMON_ERRORS, ServiceError
from backend.orm import Job, Result, Scenario, Site
from worksite_engine.trajectory_files import columns_csv

NOT_FINISHED: dict[int | str, dict[str, Any]] = {
    409: {"model": ErrorPublic, "description": "the job has not finished: its result is not ready yet"},
}
router = APIRouter(prefix="/jobs/{job_id}/result", tags=["results"], responses={**COMMON_ERRORS, **NOT_FINISHED})


def _plan_url(job: Job) -> str:
    return f"/api/v1/plans/{job.plan_id}"


def _plan_job_sentence(job: Job) -> str:
    return (
        f"job {job.id} makes plan {job.plan_id}, not a single optimization, so it has no result here: "
        f"the plan is at {_plan_url(job)} (its cycles, vehicles, trajectories and paths under it)"
    )


def _result(session: Session, job: Job) -> Result:
    if job.plan_id is not None:  # the plan's own routes serve it (decision #673)
        raise ServiceError(409, _plan_job_sentence(job))
    result = session.scalar(select(Result).where(Result.job_id == job.id))
    if result is None:
        # Not yet is not "not found": the job exists and its result is coming (409, the job's state).
        raise ServiceError(409 if job.status in ("queued", "running") else 404, _no_result(job))
    return result


def _no_result(job: Job) -> str:
    """Why there is no result: not yet (queued or running), or never (cancelled, or failed before a solve)."""
    if job.status == "cancelled":
        return f"job {job.id} was cancelled, so it has no result; submit the scenario again to solve it"
    if job.status == "failed":
        return f"job {job.id} failed before it produced a result: {job.message}"
    return (
        f"job {job.id} has no result yet (it is {job.status}: {job.message}); it comes when the job finishes: "
        f"follow /api/v1/jobs/{job.id} or /api/v1/jobs/{job.id}/events"
    )


def _trajectory(result: Result, job: Job) -> bytes:
    if result.trajectory_json is None:
        raise ServiceError(404, f"job {job.id} produced no trajectory: {job.message}")
    return result.trajectory_json


def download_slug(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9]+", "-", text).strip("-")[:60] or "unnamed"


def _download_name(session: Session, job: Job, result: Result, extension: str) -> str:
    site = session.get(Site, job.site_id)
    scenario = session.get(Scenario, job.scenario_id)
    when = result.created_at.astimezone(UTC).strftime("%Y%m%dT%H%M%SZ")
    site_name = site.name if site is not None else f"site-{job.site_id}"
    scenario_name = scenario.name if scenario is not None else f"scenario-{job.scenario_id}"
    return f"{download_slug(site_name)}_{download_slug(scenario_name)}_{when}.{extension}"


PLAN_JOB_RESPONSES: dict[int | str, dict[str, Any]] = {
    303: {
        "model": ErrorPublic,
        "description": "a plan job: what it made is its plan, at `Location` (/api/v1/plans/{plan_id})",
        "headers": {"Location": {"description": "the plan's URL", "schema": {"type": "string"}}},
    },
}
PLAN_JOB_REFUSAL: dict[int | str, dict[str, Any]] = {
    409: {
        "model": ErrorPublic,
        "description": "the job has not finished yet, or is a plan job, which has no single trajectory "
        "(the sentence names its plan)",
    },
}


@router.get("", response_model=ResultPublic, operation_id="get_result", responses=PLAN_JOB_RESPONSES)
def get_result(job_id: RowId, session: SessionDep, caller: CallerDep) -> Any:
    job = visible_job(session, caller, job_id)
    if job.plan_id is not None:  # See Other: the plan describes what this job made (RFC 9110 15.4.4; #672)
        return JSONResponse(
            ErrorPublic(detail=_plan_job_sentence(job)).model_dump(),
            status_code=303,
            headers={"Location": _plan_url(job)},
        )
    result = _result(session, job)
    summary = result.summary
    base = f"/api/v1/jobs/{job.id}/result"
    has_trajectory = result.point_count > 0
    return ResultPublic(
        job_id=job.id,
        site_id=job.site_id,
        scenario_id=job.scenario_id,
        status=result.status,
        message=summary["message"],
        cycle_time_s=summary["cycle_time_s"],
        fuel_g=summary["fuel_g"],
        cost=summary["cost"],
        stages=summary["stages"],
        verification=summary["verification"],
        solver=summary["solver"],
        gear_search=summary.get("gear_search", []),  # results stored before gear choice have none
        point_count=result.point_count,
        created_at=result.created_at,
        trajectory_url=f"{base}/trajectory" if has_trajectory else None,
        csv_url=f"{base}/trajectory.csv" if has_trajectory else None,
        json_url=f"{base}/solution.json" if has_trajectory else None,
    )


@router.get("/trajectory", response_model=TrajectoryPublic, operation_id="get_trajectory", responses=PLAN_JOB_REFUSAL)
def get_trajectory(
    job_id: RowId,
    session: SessionDep,
    caller: CallerDep,
    accept_encoding: Annotated[str, Header()] = "",
) -> Response:
    job = visible_job(session, caller, job_id)
    result = _result(session, job)
    if "gzip" in accept_encoding.lower() and result.point_count > 0:
        zipped = result.trajectory_json_gzip  # deferred: only this encoding is read from the database
        if zipped is not None:
            return Response(
                zipped, media_type="application/json", headers={"Content-Encoding": "gzip", "Vary": "Accept-Encoding"}
            )
    return Response(_trajectory(result, job), media_type="application/json", headers={"Vary": "Accept-Encoding"})


@router.get(
    "/trajectory.csv",
    operation_id="download_trajectory_csv",
    response_class=Response,
    responses={
        **PLAN_JOB_REFUSAL,
        200: {
            "description": "the trajectory as CSV, one row per time point",
            "content": {"text/csv": {"schema": {"type": "string"}}},
        },
    },
)
def download_trajectory_csv(job_id: RowId, session: SessionDep, caller: CallerDep) -> Response:
    job = visible_job(session, caller, job_id)
    result = _result(session, job)
    columns = json.loads(_trajectory(result, job))["columns"]
    name = _download_name(session, job, result, "csv")
    return Response(
        columns_csv(columns),
        media_type="text/csv",
        headers={"Content-Disposition": content_disposition(name)},
    )


@router.get(
    "/solution.json",
    operation_id="download_solution_json",
    response_class=Response,
    responses={
        **PLAN_JOB_REFUSAL,
        200: {
            "model": TransportSolution,
            "description": "the whole solution (summary and trajectory), as the CLI's solution.json",
        },
    },
)
def download_solution_json(job_id: RowId, session: SessionDep, caller: CallerDep) -> Response:
    job = visible_job(session, caller, job_id)
    result = _result(session, job)
    columns = json.loads(_trajectory(result, job))["columns"]
    name = _download_name(session, job, result, "json")
    document = {**result.summary, "trajectory": columns}
    return Response(
        json.dumps(document, indent=1),
        media_type="application/json",
        headers={"Content-Disposition": content_disposition(name)},
    )
