"""``/api/v1/vehicles``: the machines on a site's CAN bus, their keys, and their telemetry (latest, or SSE)."""

from __future__ import annotations

import json
import secrets
import time
from collections.abc import AsyncIterator, Collection
from contextlib import aclosing
from typing import Annotated

from fastapi import APIRouter, Request, Response, status
from fastapi.responses import StreamingResponse
from sqlalchemy import select
from sqlalchemy.exc import IntegrityError
from sqlalchemy.orm import Session

from api_schemas.can_bridge import VehicleCreate, VehicleCreated, VehiclePublic, VehiclesPublic, VehicleTelemetry
from backend.access import visible_rows, visible_site, visible_vehicle
from backend.dependencies import CallerDep, RowId, RowIdQuery, SessionDep, SettingsDep, require_write
from backend.errors import COMMON_ERRORS, STREAM_ERRORS, WRITE_ERRORS, ServiceError
from backend.event_streams import STREAM_MAX_S, StreamHub, event_schema, sse
from backend.optional_fields import optional_query
from backend.paging import LIST_RESPONSES, PageDep, paged
from backend.vehicle_keys import ServiceKeyError, seal, service_key
from backend.vehicle_orm import Vehicle
from worksite_engine.api import machines

router = APIRouter(prefix="/vehicles", tags=["vehicles"])
KEY_BYTES = 32  # HMAC-SHA256's own block of security: a 256-bit key
_VEHICLE_ID: dict[str, object] = {
    "type": "object",
    "required": ["vehicle_id"],
    "properties": {"vehicle_id": {"type": "integer"}},
}
TELEMETRY_EVENT_SCHEMA = {
    "oneOf": [
        event_schema("telemetry", {"$ref": "#/components/schemas/VehicleTelemetry"}),
        event_schema("waiting", _VEHICLE_ID),
        event_schema("end", _VEHICLE_ID),
    ]
}


def telemetry_of(vehicle: Vehicle) -> VehicleTelemetry | None:
    if vehicle.telemetry is None or vehicle.telemetry_at is None:
        return None
    return VehicleTelemetry(**vehicle.telemetry, received_at=vehicle.telemetry_at)


def vehicle_public(vehicle: Vehicle) -> VehiclePublic:
    return VehiclePublic(
        id=vehicle.id,
        site_id=vehicle.site_id,
        name=vehicle.name,
        can_address=vehicle.can_address,
        machine=vehicle.machine,
        telemetry=telemetry_of(vehicle),
        url=f"/api/v1/vehicles/{vehicle.id}",
    )


def _refuse_taken_address(session: Session, site_id: int, address: int) -> None:
    """A 409 if a vehicle of this site has the address; another site's vehicle is on another bus (#669)."""
    taken = session.scalar(select(Vehicle).where(Vehicle.site_id == site_id, Vehicle.can_address == address))
    if taken is not None:
        raise ServiceError(
            409,
            f"CAN address {address} is already vehicle {taken.id}'s ({taken.name}) on this site's bus; "
            "give this one another (0x81-0xF7, 129-247)",
            "can_address",
        )


@router.post(
    "",
    response_model=VehicleCreated,
    status_code=status.HTTP_201_CREATED,
    operation_id="create_vehicle",
    responses={**WRITE_ERRORS, 409: {"description": "the CAN address is taken on the site's bus"}},
)
def create_vehicle(
    body: VehicleCreate, response: Response, session: SessionDep, caller: CallerDep, settings: SettingsDep
) -> VehicleCreated:
    site = visible_site(session, caller, body.site_id)
    require_write(caller)
    if body.machine not in {machine.model_id for machine in machines()}:
        raise ServiceError(
            422, f"machine model {body.machine!r} is not known; GET /api/v1/machines lists them", "machine"
        )
    _refuse_taken_address(session, site.id, body.can_address)
    key = secrets.token_bytes(KEY_BYTES)
    try:  # stored only sealed under the service key (backend/vehicle_keys.py); shown in clear only in this answer
        sealed = seal(service_key(settings, may_create=session.scalar(select(Vehicle.id).limit(1)) is None), key)
    except ServiceKeyError as exc:
        raise ServiceError(503, f"the vehicle cannot be registered now: {exc}") from exc
    vehicle = Vehicle(
        site_id=site.id, name=body.name, can_address=body.can_address, machine=body.machine, key_sealed=sealed
    )
    session.add(vehicle)
    try:
        session.commit()
    except IntegrityError:  # a racing request took the address between the look and the write
        session.rollback()
        _refuse_taken_address(session, site.id, body.can_address)
        raise
    response.headers["Location"] = f"/api/v1/vehicles/{vehicle.id}"
    return VehicleCreated(**vehicle_public(vehicle).model_dump(), key_hex=key.hex())


@router.get("", response_model=VehiclesPublic, operation_id="list_vehicles", responses=LIST_RESPONSES)
def list_vehicles(session: SessionDep, caller: CallerDep, page: PageDep, site_id: RowIdQuery = None) -> VehiclesPublic:
    query = visible_rows(session, caller, select(Vehicle), Vehicle.site_id, site_id)
    vehicles = paged(session, query, Vehicle.id, page)
    return VehiclesPublic(**vehicles.fields([vehicle_public(v) for v in vehicles.rows]))


@router.get("/{vehicle_id}", response_model=VehiclePublic, operation_id="get_vehicle", responses=COMMON_ERRORS)
def get_vehicle(vehicle_id: RowId, session: SessionDep, caller: CallerDep) -> VehiclePublic:
    return vehicle_public(visible_vehicle(session, caller, vehicle_id))


@router.get(
    "/{vehicle_id}/telemetry",
    response_model=VehicleTelemetry,
    operation_id="get_vehicle_telemetry",
    responses=COMMON_ERRORS,
)
def get_vehicle_telemetry(vehicle_id: RowId, session: SessionDep, caller: CallerDep) -> VehicleTelemetry:
    vehicle = visible_vehicle(session, caller, vehicle_id)
    telemetry = telemetry_of(vehicle)
    if telemetry is None:
        raise ServiceError(404, f"vehicle {vehicle_id} has sent no telemetry yet; is it on the gateway's bus?")
    return telemetry


@router.get(
    "/{vehicle_id}/telemetry/events",
    operation_id="stream_vehicle_telemetry",
    response_class=StreamingResponse,
    responses={
        **STREAM_ERRORS,
        200: {
            "description": "Server-Sent Events: a `telemetry` event (a VehicleTelemetry) whenever it changes; "
            "`waiting` first if the vehicle has sent none yet; `end` when the stream closes",
            "content": {"text/event-stream": {"schema": TELEMETRY_EVENT_SCHEMA}},
        },
    },
)
def stream_vehicle_telemetry(
    vehicle_id: RowId,
    request: Request,
    session: SessionDep,
    caller: CallerDep,
    max_events: Annotated[int | None, optional_query(ge=1, le=100_000, description="close after this many")] = None,
) -> StreamingResponse:
    visible_vehicle(session, caller, vehicle_id)  # 404 before the stream starts
    session.close()  # the stream loop reads the vehicle with a session of its own
    hub: StreamHub = request.app.state.stream_hub

    async def events() -> AsyncIterator[str]:
        last = None
        ids = json.dumps({"vehicle_id": vehicle_id})
        sent = 0
        first = True
        ends_at_s = time.monotonic() + STREAM_MAX_S
        async with aclosing(hub.watch("vehicle", vehicle_id)) as snapshots:
            async for exists, telemetry in snapshots:
                if not exists:
                    break
                if first and telemetry is None:
                    yield sse("waiting", ids)
                first = False
                text = telemetry.model_dump_json() if telemetry is not None else None
                if text is not None and text != last:
                    last = text
                    sent += 1
                    yield sse("telemetry", text)
                    if max_events is not None and sent >= max_events:
                        break
                if time.monotonic() > ends_at_s or await request.is_disconnected():
                    break
        yield sse("end", ids)

    return StreamingResponse(events(), media_type="text/event-stream", headers={"Cache-Control": "no-cache"})


def telemetry_snapshots(session: Session, vehicle_ids: Collection[int]) -> dict[int, VehicleTelemetry | None]:
    """The stream loop's reader of vehicles: each one's latest telemetry, or None if it has sent none."""
    vehicles = session.scalars(select(Vehicle).where(Vehicle.id.in_(vehicle_ids)))
    return {vehicle.id: telemetry_of(vehicle) for vehicle in vehicles}
