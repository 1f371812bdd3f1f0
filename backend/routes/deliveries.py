"""``/api/v1/jobs/{id}/result/deliveries`` and ``/api/v1/deliveries/{id}``: a job's trajectory sent to a vehicle.

The route makes the plan's payload (setpoints quantized by the bridge's DBC) and queues the delivery;
``worksite gateway``, a process of its own, takes queued deliveries from the database and sends them,
so bus I/O never blocks the web server. Status: queued -> sending -> delivered | failed (with a reason).

The plan's poses go out as metres from the site's plan origin (:mod:`backend.site_origin`), which the
delivery keeps and the manifest states; a value the DBC cannot carry is refused (409) with a sentence
naming the trajectory's field, the value and the range, and nothing is stored.
"""

from __future__ import annotations

import json

from fastapi import APIRouter, Response, status
from sqlalchemy import select

from api_schemas.can_bridge import DeliveriesPublic, DeliveryCreate, DeliveryPublic
from backend.access import visible_delivery, visible_job, visible_vehicle
from backend.dependencies import CallerDep, RowId, SessionDep, SettingsDep, require_write
from backend.errors import COMMON_ERRORS, WRITE_ERRORS, ServiceError
from backend.orm import Result
from backend.paging import LIST_RESPONSES, PageDep, paged
from backend.site_origin import site_plan_origin
from backend.vehicle_orm import Delivery
from worksite_engine import api
from worksite_engine.errors import WorksiteInputError

router = APIRouter(tags=["deliveries"])


def delivery_public(delivery: Delivery) -> DeliveryPublic:
    return DeliveryPublic(
        id=delivery.id,
        job_id=delivery.job_id,
        vehicle_id=delivery.vehicle_id,
        status=delivery.status,  # type: ignore[arg-type]
        plan_id=delivery.id,
        sequence=delivery.sequence,
        origin_x_m=delivery.origin_x_m,
        origin_y_m=delivery.origin_y_m,
        chunks_acked=delivery.chunks_acked,
        chunks_total=delivery.chunks_total,
        attempts=delivery.attempts,
        retransmitted_chunks=delivery.retransmitted_chunks,
        reason=delivery.reason,
        created_at=delivery.created_at,
        started_at=delivery.started_at,
        finished_at=delivery.finished_at,
        url=f"/api/v1/deliveries/{delivery.id}",
    )


@router.post(
    "/jobs/{job_id}/result/deliveries",
    response_model=DeliveryPublic,
    status_code=status.HTTP_202_ACCEPTED,
    operation_id="create_delivery",
    responses={
        **WRITE_ERRORS,
        409: {
            "description": "the job has no trajectory, a value of it is outside what CAN carries (the field, value "
            "and range named), or the vehicle is on another site"
        },
    },
)
def create_delivery(
    job_id: RowId,
    body: DeliveryCreate,
    response: Response,
    session: SessionDep,
    caller: CallerDep,
    settings: SettingsDep,
) -> DeliveryPublic:
    job = visible_job(session, caller, job_id)
    vehicle = visible_vehicle(session, caller, body.vehicle_id)
    require_write(caller)
    if vehicle.site_id != job.site_id:
        raise ServiceError(
            409, f"vehicle {vehicle.id} works on site {vehicle.site_id}, job {job.id} on site {job.site_id}"
        )
    result = session.scalar(select(Result).where(Result.job_id == job.id))
    if result is None or result.trajectory_json is None:
        raise ServiceError(409, f"job {job.id} has no trajectory to send (it is {job.status}: {job.message})")
    columns = json.loads(result.trajectory_json)["columns"]
    try:
        origin_x_m, origin_y_m = origin = site_plan_origin(session, job.site_id)
        payload = api.vehicle_plan_payload(
            columns, settings.can_gateway_address, vehicle.can_address, settings.can_setpoint_rate_hz, origin
        )
    except WorksiteInputError as exc:  # the job's trajectory, not the request, is what cannot be sent
        raise ServiceError(409, f"job {job.id}'s trajectory cannot be sent: {exc}") from exc
    delivery = Delivery(
        job_id=job.id,
        vehicle_id=vehicle.id,
        site_id=job.site_id,
        sequence=vehicle.next_sequence,
        payload=payload,
        origin_x_m=origin_x_m,
        origin_y_m=origin_y_m,
    )
    vehicle.next_sequence += 1
    session.add(delivery)
    session.commit()
    response.headers["Location"] = f"/api/v1/deliveries/{delivery.id}"
    return delivery_public(delivery)


@router.get(
    "/jobs/{job_id}/result/deliveries",
    response_model=DeliveriesPublic,
    operation_id="list_deliveries",
    responses=LIST_RESPONSES,
)
def list_deliveries(job_id: RowId, session: SessionDep, caller: CallerDep, page: PageDep) -> DeliveriesPublic:
    job = visible_job(session, caller, job_id)
    deliveries = paged(session, select(Delivery).where(Delivery.job_id == job.id), Delivery.id, page)
    return DeliveriesPublic(**deliveries.fields([delivery_public(d) for d in deliveries.rows]))


@router.get(
    "/deliveries/{delivery_id}", response_model=DeliveryPublic, operation_id="get_delivery", responses=COMMON_ERRORS
)
def get_delivery(delivery_id: RowId, session: SessionDep, caller: CallerDep) -> DeliveryPublic:
    return delivery_public(visible_delivery(session, caller, delivery_id))
