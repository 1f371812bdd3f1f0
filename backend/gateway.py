"""``worksite gateway``: the service's CAN node, a process of its own so bus I/O never blocks the web server.

It takes deliveries from the database (oldest first; one found ``sending`` is a transfer a previous
gateway left, and is resumed: same plan id, sequence and payload, so the vehicle answers with its own
progress), sends them over the bus named by the settings, writes progress and the outcome to the
delivery row, and writes each vehicle's latest telemetry to its row at most every 0.5 s.
"""

from __future__ import annotations

import logging
import signal
import threading
import time
from datetime import datetime
from pathlib import Path

from sqlalchemy import select
from sqlalchemy.orm import Session, sessionmaker

from backend.database import make_engine, migrate, session_factory
from backend.orm import utc_now
from backend.settings import Settings
from backend.vehicle_orm import Delivery, Vehicle
from worksite_engine.bridge import codec
from worksite_engine.bridge.bus.delivery import deliver
from worksite_engine.bridge.bus.link import CanLink
from worksite_engine.bridge.bus.settings import BusSettings, parse_bus
from worksite_engine.bridge.errors import FrameError
from worksite_engine.bridge.frames import CanFrame
from worksite_engine.bridge.manifest import build_manifest
from worksite_engine.bridge.telemetry import TelemetryAssembler
from worksite_engine.bridge.transfer_sender import PlanSender

log = logging.getLogger("worksite.gateway")
TELEMETRY_WRITE_S = 0.5  # the vehicles send at 10 Hz; the page needs a few updates a second, the database less
IDLE_POLL_S = 0.2  # how long the gateway listens between looks for new deliveries
# A delivery the gateway has started this many times (restarts under it included) fails with the reason.
MAX_DELIVERY_ATTEMPTS = 5


class Gateway:
    def __init__(self, sessions: sessionmaker[Session], link: CanLink, gateway_address: int):
        self.sessions = sessions
        self.link = link
        self.address = gateway_address
        self.telemetry = TelemetryAssembler()
        self._written_s: dict[int, float] = {}
        self.stop_event = threading.Event()

    def run(self) -> None:
        while not self.stop_event.is_set():
            if not self.send_next():
                self.listen(IDLE_POLL_S)

    def listen(self, seconds: float) -> None:
        end_s = time.monotonic() + seconds
        while time.monotonic() < end_s:
            frame = self.link.recv(0.02)
            if frame is not None:
                self.on_frame(frame)

    def on_frame(self, frame: CanFrame) -> None:
        try:
            decoded = codec.decode(frame)
        except FrameError:
            return
        if not self.telemetry.on_decoded(decoded):
            return
        now_s = time.monotonic()
        if now_s - self._written_s.get(decoded.source, 0.0) >= TELEMETRY_WRITE_S:
            latest = self.telemetry.latest(decoded.source)
            if latest is not None:
                self._written_s[decoded.source] = now_s
                self._write_telemetry(decoded.source, latest.model_dump(), utc_now())

    def _write_telemetry(self, address: int, values: dict[str, object], when: datetime) -> None:
        with self.sessions() as session:
            vehicle = session.scalar(select(Vehicle).where(Vehicle.can_address == address))
            if vehicle is not None:
                vehicle.telemetry, vehicle.telemetry_at = values, when
                session.commit()

    def send_next(self) -> bool:
        """Send the oldest unfinished delivery; False if there is none."""
        with self.sessions() as session:
            delivery = session.scalar(
                select(Delivery).where(Delivery.status.in_(("sending", "queued"))).order_by(Delivery.id).limit(1)
            )
            if delivery is None:
                return False
            vehicle = session.get(Vehicle, delivery.vehicle_id)
            assert vehicle is not None  # the foreign key cascades
            delivery_id, address, key = delivery.id, vehicle.can_address, bytes.fromhex(vehicle.key_hex)
            if delivery.attempts >= MAX_DELIVERY_ATTEMPTS:
                self._finish(session, delivery, "failed", f"the gateway stopped under it {delivery.attempts} times")
                return True
            manifest, body = build_manifest(delivery.id, delivery.sequence, delivery.payload, key)
            delivery.status, delivery.attempts = "sending", delivery.attempts + 1
            delivery.chunks_total = manifest.chunk_count
            delivery.started_at = delivery.started_at or utc_now()
            session.commit()
        log.info("delivery %s: plan to vehicle 0x%02X, %s chunks", delivery_id, address, manifest.chunk_count)
        sender = deliver(
            self.link,
            PlanSender(manifest, body, self.address, address),
            on_progress=lambda s: self._progress(delivery_id, s),
            on_frame=self.on_frame,
        )
        with self.sessions() as session:
            row = session.get(Delivery, delivery_id)
            if row is not None:
                self._progress_row(row, sender)
                self._finish(session, row, sender.state, sender.reason)
        log.info("delivery %s: %s %s", delivery_id, sender.state, sender.reason)
        return True

    @staticmethod
    def _progress_row(row: Delivery, sender: PlanSender) -> None:
        row.chunks_acked = sender.acked_chunks
        # A resumed transfer's sender starts counting afresh; the row keeps the larger figure.
        row.retransmitted_chunks = max(row.retransmitted_chunks, sender.chunks_retransmitted)

    def _progress(self, delivery_id: int, sender: PlanSender) -> None:
        with self.sessions() as session:
            row = session.get(Delivery, delivery_id)
            if row is not None and row.status == "sending":
                self._progress_row(row, sender)
                session.commit()

    @staticmethod
    def _finish(session: Session, row: Delivery, status: str, reason: str) -> None:
        row.status, row.reason, row.finished_at = status, reason, utc_now()
        session.commit()


def write_site_dbc(sessions: sessionmaker[Session], path: Path, gateway_address: int) -> None:
    """Beside the log, the DBC with every vehicle's real addresses: ``cantools decode site.dbc < gateway.log``."""
    with sessions() as session:
        addresses = list(session.scalars(select(Vehicle.can_address).order_by(Vehicle.can_address)))
    path.write_text(codec.site_dbc(addresses, gateway_address))


def bus_settings(settings: Settings) -> BusSettings:
    return parse_bus(f"{settings.can_interface}:{settings.can_channel}", settings.can_bitrate_bit_s)


def run_gateway(settings: Settings) -> int:
    engine = make_engine(settings.sqlalchemy_url)
    migrate(engine)
    sessions = session_factory(engine)
    if settings.can_log_path is not None:
        write_site_dbc(sessions, settings.can_log_path.with_suffix(".dbc"), settings.can_gateway_address)
    with CanLink(bus_settings(settings), log_path=settings.can_log_path) as link:
        gateway = Gateway(sessions, link, settings.can_gateway_address)
        signal.signal(signal.SIGTERM, lambda *_: gateway.stop_event.set())
        signal.signal(signal.SIGINT, lambda *_: gateway.stop_event.set())
        print(f"worksite gateway: address 0x{settings.can_gateway_address:02X} on {link.settings.label}", flush=True)
        gateway.run()
    engine.dispose()
    return 0
