"""CAN bridge payloads that cross a process boundary: the vehicle's state file, vehicles, deliveries, telemetry."""

from __future__ import annotations

from datetime import datetime
from typing import Literal

from pydantic import BaseModel, Field

from api_schemas.common import NO_NUL_PATTERN, StrictModel, WireInt
from api_schemas.page import PageFields

DeliveryStatus = Literal["queued", "sending", "delivered", "failed"]
FINISHED_DELIVERY_STATUSES: tuple[DeliveryStatus, ...] = ("delivered", "failed")


class VehicleStateFile(StrictModel):
    """What ``worksite vehicle`` keeps on disk so replay and staleness checks survive a restart."""

    format: Literal["worksite-vehicle-state/1"] = "worksite-vehicle-state/1"
    last_sequence: int = Field(default=-1, ge=-1, le=2**32 - 1)
    accepted_plan_ids: list[int] = []
    current_plan_id: int | None = None
    current_mac: int | None = None
    # Issue 26: what must survive a kill at any point (docs/can-bridge.md, "Safe states and restarts").
    # Freshness values up to this one count as used after a restart (reserved in blocks, secure.py).
    freshness_reserved: int = Field(default=0, ge=0, le=2**33)
    run_state: str = Field(default="idle", max_length=32)
    stop_latched: bool = False
    stop_reason: str = Field(default="", max_length=500)
    plan_status: Literal["", "accepted", "started", "not_run"] = ""
    # The held plan: its manifest's fields and body, so a plan killed while preparing runs after a restart.
    plan_manifest: dict[str, int] | None = None
    plan_body_hex: str = ""


class VehicleCreate(StrictModel):
    site_id: WireInt = Field(ge=1, le=2**31 - 1)
    name: str = Field(min_length=1, max_length=200, pattern=NO_NUL_PATTERN)
    # The vehicle's J1939 source address on the gateway's bus: J1939's self-configurable 0x81-0xF7 (129-247),
    # clear of the preassigned 0-127 (docs/can-bridge.md, decision #882).
    can_address: WireInt = Field(ge=0x81, le=0xF7)
    machine: str = Field(default="reference-midsize", max_length=100, pattern=NO_NUL_PATTERN)


class TelemetryValues(BaseModel):
    """A vehicle's telemetry as its frames carry it (CCVS1's speed is a magnitude)."""

    x_m: float
    y_m: float
    heading_rad: float
    lift_cylinder_m: float
    bucket_angle_rad: float
    engine_speed_rad_s: float
    speed_m_s: float
    fuel_rate_l_h: float
    plan_id: int
    progress_percent: float
    state: str
    sample_index: int


class VehicleTelemetry(TelemetryValues):
    received_at: datetime


class VehiclePublic(BaseModel):
    id: int
    site_id: int
    name: str
    can_address: int
    machine: str
    telemetry: VehicleTelemetry | None
    url: str


class VehicleCreated(VehiclePublic):
    # The vehicle's HMAC key, hex: shown only in this answer. Put it in the vehicle's --key-file.
    key_hex: str


class VehiclesPublic(PageFields):
    data: list[VehiclePublic]


class DeliveryCreate(StrictModel):
    vehicle_id: WireInt = Field(ge=1, le=2**31 - 1)


class DeliveryPublic(BaseModel):
    id: int
    job_id: int
    vehicle_id: int
    status: DeliveryStatus
    plan_id: int  # the id on the bus (manifest), not a shift plan's
    sequence: int
    # The site origin (site coordinates, whole metres) the plan's CAN poses are metres from; its manifest states it.
    origin_x_m: int
    origin_y_m: int
    chunks_acked: int
    chunks_total: int
    attempts: int
    retransmitted_chunks: int
    reason: str
    created_at: datetime
    started_at: datetime | None
    finished_at: datetime | None
    url: str


class DeliveriesPublic(PageFields):
    data: list[DeliveryPublic]
