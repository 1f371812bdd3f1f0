"""ORM rows of the CAN bridge (issue 17): vehicles on a site's bus and plan deliveries to them.

In a file of their own beside :mod:`backend.orm` (same ``Base``), so the bridge's tables merge apart
from the job tables other work changes.
"""

from __future__ import annotations

from datetime import datetime
from typing import Any

from sqlalchemy import JSON, ForeignKey, Integer, LargeBinary, String, Text, UniqueConstraint
from sqlalchemy.orm import Mapped, mapped_column

from backend.orm import Base, utc_now


class Vehicle(Base):
    __tablename__ = "vehicles"
    # A J1939 source address names a node on one bus, and each site has its own (migration 0007).
    __table_args__ = (UniqueConstraint("site_id", "can_address", name="uq_vehicles_site_address"),)

    id: Mapped[int] = mapped_column(primary_key=True)
    site_id: Mapped[int] = mapped_column(ForeignKey("sites.id", ondelete="CASCADE"), index=True)
    name: Mapped[str] = mapped_column(String(200))
    # J1939 source address on the site's bus, in the self-configurable 0x81-0xF7 (migration 0009, decision #882):
    # unique per site, not across sites (decision #669). The vehicle claims it under its NAME at start.
    can_address: Mapped[int] = mapped_column(Integer)
    machine: Mapped[str] = mapped_column(String(100))
    # The per-vehicle HMAC key, sealed under the service key (Fernet token; backend/vehicle_keys.py, migration
    # 0010): the gateway opens it to sign, a database dump alone does not (decision #886).
    key_sealed: Mapped[str] = mapped_column(Text)
    # The next delivery's sequence number; only ever grows.
    next_sequence: Mapped[int] = mapped_column(Integer, default=1)
    telemetry: Mapped[dict[str, Any] | None] = mapped_column(JSON, default=None)
    telemetry_at: Mapped[datetime | None] = mapped_column(default=None)
    created_at: Mapped[datetime] = mapped_column(default=utc_now)


class Delivery(Base):
    __tablename__ = "deliveries"

    id: Mapped[int] = mapped_column(primary_key=True)  # also the plan id on the bus: never reused
    job_id: Mapped[int] = mapped_column(ForeignKey("jobs.id", ondelete="CASCADE"), index=True)
    vehicle_id: Mapped[int] = mapped_column(ForeignKey("vehicles.id", ondelete="CASCADE"), index=True)
    site_id: Mapped[int] = mapped_column(ForeignKey("sites.id", ondelete="CASCADE"), index=True)
    status: Mapped[str] = mapped_column(String(16), index=True, default="queued")
    sequence: Mapped[int] = mapped_column(Integer)
    # The plan's payload, made when the delivery is asked for, so a restarted gateway sends the same bytes.
    payload: Mapped[bytes] = mapped_column(LargeBinary, deferred=True)
    # The site origin the payload's poses are metres from (whole metres; the manifest states it; migration 0008).
    origin_x_m: Mapped[int] = mapped_column(Integer, default=0)
    origin_y_m: Mapped[int] = mapped_column(Integer, default=0)
    chunks_acked: Mapped[int] = mapped_column(Integer, default=0)
    chunks_total: Mapped[int] = mapped_column(Integer, default=0)
    attempts: Mapped[int] = mapped_column(Integer, default=0)
    retransmitted_chunks: Mapped[int] = mapped_column(Integer, default=0)
    reason: Mapped[str] = mapped_column(Text, default="")
    created_at: Mapped[datetime] = mapped_column(default=utc_now)
    started_at: Mapped[datetime | None] = mapped_column(default=None)
    finished_at: Mapped[datetime | None] = mapped_column(default=None)
