"""Shift plans: ``POST /sites/{id}/plans`` starts one as a job; ``/plans/{id}`` and its parts serve it.

A request is checked against the site before anything is stored: it needs a terrain and a design,
known machine models, faces, dump points and start positions on the terrain's extent (422 with the
pose and the extent), goals from cut regions the cut/fill has, and no goal larger than its region
holds. Such a refusal is a 4xx with a sentence; a plan that cannot meet its goals for lack of
hours, trucks or money is not an error but a result, ``infeasible``, with its reason.
"""

from __future__ import annotations

import json
from typing import Annotated, Any, Literal

from fastapi import APIRouter, Query, Response, status
from fastapi.responses import JSONResponse
from sqlalchemy import select
from sqlalchemy.orm import Session

from api_schemas.plan_document import PlanDocument
from api_schemas.plan_request import PlanRequest
from api_schemas.plan_resource import PlanCyclesPublic, PlanPublic, PlansPublic, PlanVehiclesPublic
from backend.access import visible_site
from backend.auth import Caller
from backend.dependencies import CallerDep, RowId, RunnerDep, SessionDep, SettingsDep, require_write
from backend.downloads import content_disposition
from backend.errors import COMMON_ERRORS, ServiceError, not_found
from backend.idempotency import (
    ACCEPTED_HEADERS,
    OPENAPI_EXTRA,
    REPLAYED_HEADER,
    SUBMISSION_ERRORS,
    IdempotencyKeyDep,
    submission,
)
from backend.orm import CycleCostRow, Job, Plan, Site
from backend.paging import LIST_RESPONSES, PageDep, paged
from backend.routes.results import download_slug
from backend.site_surfaces import latest_inputs, projected_epsg
from worksite_engine import api
from worksite_engine.scheduling.plan_exports import (
    cycle_table_csv,
    paths_geojson,
    vehicle_trajectory,
    vehicle_trajectory_csv,
)

site_router = APIRouter(prefix="/sites/{site_id}/plans", tags=["plans"])
router = APIRouter(prefix="/plans", tags=["plans"])


def visible_plan(session: Session, caller: Caller, plan_id: int) -> Plan:
    plan = session.get(Plan, plan_id)
    if plan is None or not caller.sees(plan.site_id):
        raise not_found(f"plan {plan_id}")
    return plan


def _job(session: Session, plan: Plan) -> Job:
    job = session.scalar(select(Job).where(Job.plan_id == plan.id).order_by(Job.id.desc()).limit(1))
    assert job is not None  # a plan is created with its job
    return job


def _document(plan: Plan) -> PlanDocument:
    if plan.document is None:
        raise ServiceError(404, f"plan {plan.id} is not finished yet: follow its job for progress")
    return PlanDocument.model_validate(plan.document)


def plan_public(session: Session, plan: Plan) -> PlanPublic:
    job = _job(session, plan)
    summary = None
    if plan.document is not None:
        summary = PlanDocument.model_validate({**plan.document, "vehicles": [], "cycles": []})
    return PlanPublic(
        id=plan.id,
        site_id=plan.site_id,
        name=plan.name,
        job_id=job.id,
        status=job.status,  # type: ignore[arg-type]
        progress=job.progress,
        message=job.message,
        created_at=plan.created_at,
        url=f"/api/v1/plans/{plan.id}",
        summary=summary,
    )


@site_router.post(
    "",
    response_model=PlanPublic,
    status_code=status.HTTP_202_ACCEPTED,
    operation_id="create_plan",
    responses={
        **SUBMISSION_ERRORS,
        202: {"description": "the plan, its job queued", "headers": ACCEPTED_HEADERS},
        409: {"description": "the site has no terrain or no design yet"},
    },
    openapi_extra=OPENAPI_EXTRA,
)
def create_plan(
    site_id: RowId,
    body: PlanRequest,
    response: Response,
    session: SessionDep,
    caller: CallerDep,
    settings: SettingsDep,
    runner: RunnerDep,
    key: IdempotencyKeyDep,
) -> PlanPublic:
    site = visible_site(session, caller, site_id)
    require_write(caller)

    def make() -> Job:
        inputs = latest_inputs(session, settings.upload_dir, site, "before asking for a plan")
        api.check_plan_request(body, inputs.terrain, inputs.design, inputs.materials)
        plan = Plan(
            site_id=site.id,
            name=body.name,
            request=body.model_dump(mode="json"),
            terrain_file_id=inputs.terrain_row.id,
            design_file_id=inputs.design_row.id,
            material_file_id=inputs.material_row.id if inputs.material_row is not None else None,
        )
        session.add(plan)
        session.flush()
        job = Job(site_id=site.id, scenario_id=None, plan_id=plan.id)
        session.add(job)
        return job

    once = submission(caller, key, f"POST /api/v1/sites/{site.id}/plans", body, settings.idempotency_retention_s)
    job, replayed = once.submit(session, make)
    if replayed:
        response.headers[REPLAYED_HEADER] = "true"
    else:
        runner.notify()
    plan = session.get(Plan, job.plan_id)
    assert plan is not None  # a plan job's plan cascades with it
    response.headers["Location"] = f"/api/v1/plans/{plan.id}"
    return plan_public(session, plan)


@site_router.get("", response_model=PlansPublic, operation_id="list_plans", responses=LIST_RESPONSES)
def list_plans(site_id: RowId, session: SessionDep, caller: CallerDep, page: PageDep) -> PlansPublic:
    site = visible_site(session, caller, site_id)
    plans = paged(session, select(Plan).where(Plan.site_id == site.id), Plan.id, page)
    return PlansPublic(**plans.fields([plan_public(session, plan) for plan in plans.rows]))


@router.get("/{plan_id}", response_model=PlanPublic, operation_id="get_plan", responses=COMMON_ERRORS)
def get_plan(plan_id: RowId, session: SessionDep, caller: CallerDep) -> PlanPublic:
    return plan_public(session, visible_plan(session, caller, plan_id))


@router.get("/{plan_id}/request", response_model=PlanRequest, operation_id="get_plan_request", responses=COMMON_ERRORS)
def get_plan_request(plan_id: RowId, session: SessionDep, caller: CallerDep) -> PlanRequest:
    """The request the plan was asked with, as stored: the plan form starts from it (decision #762)."""
    return PlanRequest.model_validate(visible_plan(session, caller, plan_id).request)


@router.get(
    "/{plan_id}/vehicles", response_model=PlanVehiclesPublic, operation_id="get_plan_vehicles", responses=COMMON_ERRORS
)
def get_plan_vehicles(plan_id: RowId, session: SessionDep, caller: CallerDep) -> PlanVehiclesPublic:
    document = _document(visible_plan(session, caller, plan_id))
    return PlanVehiclesPublic(
        plan_id=plan_id, currency=document.currency, data=document.vehicles, count=len(document.vehicles)
    )


CSV_RESPONSE: dict[int | str, dict[str, Any]] = {
    200: {"content": {"text/csv": {"schema": {"type": "string"}}}, "description": "a CSV download"}
}


@router.get(
    "/{plan_id}/cycles",
    response_model=PlanCyclesPublic,
    operation_id="get_plan_cycles",
    responses={**COMMON_ERRORS, **CSV_RESPONSE},
)
def get_plan_cycles(
    plan_id: RowId,
    session: SessionDep,
    caller: CallerDep,
    format: Annotated[Literal["json", "csv"], Query()] = "json",
) -> Any:
    document = _document(visible_plan(session, caller, plan_id))
    if format == "csv":
        return Response(
            cycle_table_csv(document),
            media_type="text/csv",
            headers={"Content-Disposition": content_disposition(f"plan-{plan_id}-cycles.csv")},
        )
    return PlanCyclesPublic(
        plan_id=plan_id,
        currency=document.currency,
        fuel_model=document.fuel_model,
        data=document.cycles,
        count=len(document.cycles),
    )


def _solutions(session: Session, document: PlanDocument, vehicle_id: str | None = None) -> dict[str, dict[str, Any]]:
    keys = {c.trajectory_key for c in document.cycles if vehicle_id is None or c.vehicle_id == vehicle_id}
    if not keys:
        return {}
    rows = session.scalars(select(CycleCostRow).where(CycleCostRow.key.in_(keys)))
    return {row.key: row.document.get("solution") or {} for row in rows}


@router.get(
    "/{plan_id}/paths",
    operation_id="get_plan_paths",
    responses={
        **COMMON_ERRORS,
        200: {"content": {"application/geo+json": {"schema": {"type": "object"}}}, "description": "GeoJSON"},
    },
)
def get_plan_paths(plan_id: RowId, session: SessionDep, caller: CallerDep) -> Response:
    plan = visible_plan(session, caller, plan_id)
    document = _document(plan)
    site = session.get(Site, plan.site_id)
    epsg = projected_epsg(site) if site is not None else None
    collection = paths_geojson(document, _solutions(session, document), f"EPSG:{epsg}" if epsg else None)
    return Response(json.dumps(collection), media_type="application/geo+json")


@router.get(
    "/{plan_id}/vehicles/{vehicle_id}/trajectory",
    operation_id="get_vehicle_trajectory",
    responses={**COMMON_ERRORS, **CSV_RESPONSE},
)
def get_vehicle_trajectory(
    plan_id: RowId,
    vehicle_id: str,
    session: SessionDep,
    caller: CallerDep,
    format: Annotated[Literal["json", "csv"], Query()] = "json",
) -> Response:
    document = _document(visible_plan(session, caller, plan_id))
    if vehicle_id not in {v.vehicle_id for v in document.vehicles}:
        raise not_found(f"vehicle {vehicle_id} of plan {plan_id}")
    columns = vehicle_trajectory(document, vehicle_id, _solutions(session, document, vehicle_id))
    if format == "csv":
        return Response(
            vehicle_trajectory_csv(columns),
            media_type="text/csv",
            headers={
                "Content-Disposition": content_disposition(f"plan-{plan_id}-vehicle-{download_slug(vehicle_id)}.csv")
            },
        )
    return JSONResponse({"plan_id": plan_id, "vehicle_id": vehicle_id, "columns": columns})


@router.get(
    "/{plan_id}/trajectories/{key}",
    operation_id="get_plan_cycle_solution",
    responses=COMMON_ERRORS,
)
def get_plan_cycle_solution(plan_id: RowId, key: str, session: SessionDep, caller: CallerDep) -> JSONResponse:
    """The optimized cycle (solution and trajectory) a plan's cycle row links to by its ``trajectory_key``."""
    plan = visible_plan(session, caller, plan_id)
    document = _document(plan)
    if key not in {k for c in document.candidates for k in c.cost_keys}:
        raise not_found(f"cycle {key} of plan {plan_id}")
    row = session.get(CycleCostRow, key)
    if row is None or not row.document.get("solution"):
        raise not_found(f"solved cycle {key}")
    return JSONResponse(row.document["solution"])
