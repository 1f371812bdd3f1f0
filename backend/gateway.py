"""``worksite gateway``: the service's CAN node, a process of its own so bus I/O never blocks the web server.

It takes deliveries from the database (oldest first; one found ``sending`` is a transfer a previous
gateway left, and is resumed: same plan id, sequence and payload, so the vehicle answers with its own
progress), sends them over the bus named by the settings, waits for the vehicle to say the plan
started (a plan it took but did not start is ``failed`` with the vehicle's reason, never
``delivered``), writes progress and the outcome to the delivery row, and writes each vehicle's
latest telemetry to its row at most every 0.5 s.

A CAN address names a node on one bus, and each site has its own bus, so two sites may use the same
address (decision #669). A gateway is told which site's bus it serves (``WORKSITE_CAN_SITE_ID``):
it sends that site's deliveries and writes telemetry to that site's vehicle at the frame's address.
Without it, the gateway serves every site's vehicles as one bus, which is sound only while no two
of them share an address: telemetry from a shared address is written to no vehicle, and a delivery
to one fails with the reason (decision #670).

A vehicle reports its position relative to the site origin of the plan it runs (PropB SitePosition,
docs/can-bridge.md): the gateway adds that plan's origin back (the delivery its plan id names, or the
site's plan origin when it names none of this vehicle's), so the stored telemetry is in site coordinates.
"""

from __future__ import annotations

import logging
import signal
import sys
import threading
import time
from datetime import datetime
from pathlib import Path
from typing import Any

from cryptography.fernet import MultiFernet
from sqlalchemy import Select, select
from sqlalchemy.orm import Session, sessionmaker

from backend.database import make_engine, migrate, session_factory
from backend.gateway_addresses import VehicleAddresses, names_of, open_key
from backend.orm import Site, utc_now
from backend.settings import Settings
from backend.site_origin import site_plan_origin
from backend.vehicle_keys import ServiceKeyError, service_key, service_key_source
from backend.vehicle_orm import Delivery, Vehicle
from worksite_engine.bridge import codec
from worksite_engine.bridge.address_claim import (
    CANNOT_CLAIM_MAX_DELAY_S,
    CLAIM_SETTLE_S,
    PGN_ADDRESS_CLAIMED,
    gateway_name,
    request_frame,
)
from worksite_engine.bridge.bus.delivery import deliver
from worksite_engine.bridge.bus.exchange import run_exchange
from worksite_engine.bridge.bus.link import CanLink
from worksite_engine.bridge.bus.settings import BusSettings, parse_bus
from worksite_engine.bridge.command_sender import StartWatcher
from worksite_engine.bridge.diagnostics import Dm1Listener
from worksite_engine.bridge.errors import FrameError
from worksite_engine.bridge.frames import CanFrame
from worksite_engine.bridge.j1939 import pgn_of
from worksite_engine.bridge.manifest import build_manifest
from worksite_engine.bridge.network_manners import NetworkManners
from worksite_engine.bridge.telemetry import TELEMETRY_MESSAGES, TelemetryAssembler
from worksite_engine.bridge.transfer_sender import PlanSender
from worksite_engine.cli import EXIT_BAD_INPUT

log = logging.getLogger("worksite.gateway")
TELEMETRY_WRITE_S = 0.5  # the vehicles send at 10 Hz; the page needs a few updates a second, the database less
IDLE_POLL_S = 0.2  # how long the gateway listens between looks for new deliveries
# A delivery the gateway has started this many times (restarts under it included) fails with the reason.
MAX_DELIVERY_ATTEMPTS = 5


def shared_address_reason(address: int) -> str:
    return (
        f"CAN address 0x{address:02X} is used by vehicles of more than one site, and this gateway serves every "
        "site as one bus: run one gateway per site's bus, with WORKSITE_CAN_SITE_ID"
    )


class Gateway:
    def __init__(
        self,
        sessions: sessionmaker[Session],
        link: CanLink,
        gateway_address: int,
        site_id: int | None = None,
        service_keys: MultiFernet | None = None,
        name_identity: int = 1,
    ):
        self.sessions = sessions
        self.link = link
        self.address = gateway_address
        self.site_id = site_id  # None: every site's vehicles, as one bus
        self.service_keys = service_keys  # opens the vehicles' sealed keys (backend/vehicle_keys.py)
        self.telemetry = TelemetryAssembler()
        self._written_s: dict[int, float] = {}
        self.stop_event = threading.Event()
        # J1939 manners (issue 26): the gateway claims its address (not arbitrary-address-capable: the vehicles
        # know it by its address), answers Requests, hears the vehicles' claims and DM1s.
        self.manners = NetworkManners(gateway_name(name_identity), gateway_address, diagnostics=False)
        self.addresses = VehicleAddresses()
        self.diagnostics = Dm1Listener()
        self.bus_state = link.health.report()

    def claim_address(self) -> None:
        """Claim the gateway's address and listen out the 250 ms J1939-81 gives others to contest it."""
        self.link.send_all(self.manners.start(time.monotonic()))
        self.listen(CLAIM_SETTLE_S + 0.05)
        if not self.manners.ready:
            log.error("address 0x%02X is held by a node with a lower NAME: the gateway sent Cannot Claim", self.address)
            return
        # Ask every node for its claim, so vehicles that moved before the gateway started are found at once.
        self.link.send(request_frame(PGN_ADDRESS_CLAIMED, self.address))
        self.listen(CANNOT_CLAIM_MAX_DELAY_S + 0.05)

    def run(self) -> None:
        self.claim_address()
        while not self.stop_event.is_set():
            if not self.manners.ready or not self.send_next():
                self.listen(IDLE_POLL_S)

    def listen(self, seconds: float) -> None:
        end_s = time.monotonic() + seconds
        while time.monotonic() < end_s:
            frame = self.link.recv(0.02)
            if frame is not None:
                self.on_frame(frame)
            self.link.send_all(self.manners.on_tick(time.monotonic()))
            self._report_bus()

    def _report_bus(self) -> None:
        report = self.link.health.report()
        if report != self.bus_state:
            self.bus_state = report
            (log.info if self.link.health.state == "active" else log.warning)("%s", report)

    def _on_network_frame(self, frame: CanFrame) -> None:
        """Address claims (where each vehicle is now), Requests, and the vehicles' DM1s."""
        self.link.send_all(self.manners.on_frame(frame, time.monotonic()))
        if pgn_of(frame.arbitration_id) == PGN_ADDRESS_CLAIMED:
            with self.sessions() as session:
                vehicles = list(session.scalars(self._vehicles()))
                self.addresses.learn(self.manners.claimer.claimed_by, names_of(vehicles, self.service_keys))
        source = self.diagnostics.on_frame(frame)
        if source is not None:
            dtcs, amber = self.diagnostics.latest[source]
            codes = ", ".join(f"SPN {d.spn} FMI {d.fmi} OC {d.occurrences}" for d in dtcs) or "none"
            log.info("vehicle at 0x%02X: DM1 active DTCs %s%s", source, codes, " (amber lamp)" if amber else "")

    def on_frame(self, frame: CanFrame) -> None:
        self._on_network_frame(frame)
        try:
            decoded = codec.decode(frame)
        except FrameError:
            return
        if not self.telemetry.on_decoded(decoded) or decoded.name != TELEMETRY_MESSAGES[-1]:
            return
        # Stored at the end of a telemetry burst (PlanProgress comes last): the position is then the same
        # burst's as the plan id whose origin turns it back into site coordinates.
        now_s = time.monotonic()
        if now_s - self._written_s.get(decoded.source, 0.0) >= TELEMETRY_WRITE_S:
            latest = self.telemetry.latest(decoded.source)
            if latest is not None:
                self._written_s[decoded.source] = now_s
                self._write_telemetry(self.addresses.stored(decoded.source), latest.model_dump(), utc_now())

    def _vehicles(self) -> Select[Vehicle]:
        """The vehicles on this gateway's bus."""
        query = select(Vehicle)
        return query if self.site_id is None else query.where(Vehicle.site_id == self.site_id)

    def _write_telemetry(self, address: int, values: dict[str, Any], when: datetime) -> None:
        with self.sessions() as session:
            vehicles = list(session.scalars(self._vehicles().where(Vehicle.can_address == address).limit(2)))
            if len(vehicles) > 1:  # only without a site setting: which site's vehicle spoke cannot be told
                log.warning("telemetry from 0x%02X not stored: %s", address, shared_address_reason(address))
            elif vehicles:
                vehicle = vehicles[0]
                vehicle.telemetry, vehicle.telemetry_at = self._in_site_coordinates(session, vehicle, values), when
                session.commit()

    @staticmethod
    def _in_site_coordinates(session: Session, vehicle: Vehicle, values: dict[str, Any]) -> dict[str, Any]:
        """The telemetry with its position moved from the plan's origin back into site coordinates."""
        plan_id = values.get("plan_id")
        delivery = session.get(Delivery, plan_id) if isinstance(plan_id, int) and plan_id > 0 else None
        if delivery is not None and delivery.vehicle_id == vehicle.id:
            origin = (delivery.origin_x_m, delivery.origin_y_m)
        else:
            origin = site_plan_origin(session, vehicle.site_id)
        return {**values, "x_m": values["x_m"] + origin[0], "y_m": values["y_m"] + origin[1]}

    def send_next(self) -> bool:
        """Send the oldest unfinished delivery; False if there is none."""
        with self.sessions() as session:
            query = select(Delivery).where(Delivery.status.in_(("sending", "queued")))
            if self.site_id is not None:
                query = query.where(Delivery.site_id == self.site_id)
            delivery = session.scalar(query.order_by(Delivery.id).limit(1))
            if delivery is None:
                return False
            vehicle = session.get(Vehicle, delivery.vehicle_id)
            assert vehicle is not None  # the foreign key cascades
            delivery_id, address = delivery.id, vehicle.can_address
            if delivery.attempts >= MAX_DELIVERY_ATTEMPTS:
                self._finish(session, delivery, "failed", f"the gateway stopped under it {delivery.attempts} times")
                return True
            if self.site_id is None and self._shares_address(session, vehicle):
                self._finish(session, delivery, "failed", shared_address_reason(address))
                return True
            try:
                key = open_key(self.service_keys, vehicle)
            except ServiceKeyError as exc:
                self._finish(session, delivery, "failed", str(exc))
                return True
            origin = (delivery.origin_x_m, delivery.origin_y_m)
            manifest, body = build_manifest(delivery.id, delivery.sequence, delivery.payload, key, origin)
            delivery.status, delivery.attempts = "sending", delivery.attempts + 1
            delivery.chunks_total = manifest.chunk_count
            delivery.started_at = delivery.started_at or utc_now()
            session.commit()
        log.info("delivery %s: plan to vehicle 0x%02X, %s chunks", delivery_id, address, manifest.chunk_count)
        sender = deliver(
            self.link,
            PlanSender(manifest, body, self.address, self.addresses.current(address)),
            on_progress=lambda s: self._progress(delivery_id, s),
            on_frame=self.on_frame,
        )
        status, reason = sender.state, sender.reason
        if status == "delivered":
            # The vehicle holds the plan; the service says delivered only once it says the plan started.
            watcher = StartWatcher(manifest.plan_id, self.address, self.addresses.current(address))
            run_exchange(self.link, watcher, on_frame=self.on_frame)
            status, reason = ("delivered", "") if watcher.state == "done" else ("failed", watcher.reason)
        with self.sessions() as session:
            row = session.get(Delivery, delivery_id)
            if row is not None:
                self._progress_row(row, sender)
                if status == "failed" and self.link.health.state != "active":
                    reason = f"{reason}; {self.link.health.report()}"  # why the vehicle may not have heard
                self._finish(session, row, status, reason)
        log.info("delivery %s: %s %s", delivery_id, status, reason)
        return True

    @staticmethod
    def _shares_address(session: Session, vehicle: Vehicle) -> bool:
        """Whether a vehicle of another site has this one's address (it would answer on one bus too)."""
        other = select(Vehicle.id).where(Vehicle.can_address == vehicle.can_address, Vehicle.id != vehicle.id)
        return session.scalar(other.limit(1)) is not None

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


def write_site_dbc(
    sessions: sessionmaker[Session], path: Path, gateway_address: int, site_id: int | None = None
) -> None:
    """Beside the log, the DBC with the bus's real addresses: ``cantools decode site.dbc < gateway.log``."""
    query = select(Vehicle.can_address).distinct().order_by(Vehicle.can_address)
    if site_id is not None:
        query = query.where(Vehicle.site_id == site_id)
    with sessions() as session:
        addresses = list(session.scalars(query))
    path.write_text(codec.site_dbc(addresses, gateway_address))


def check_site(sessions: sessionmaker[Session], site_id: int | None) -> str | None:
    """Why the gateway cannot serve the site setting (no such site), or None."""
    if site_id is None:
        return None
    with sessions() as session:
        if session.get(Site, site_id) is None:
            return f"WORKSITE_CAN_SITE_ID names site {site_id}, which does not exist; name the site whose bus this is"
    return None


def bus_settings(settings: Settings) -> BusSettings:
    return parse_bus(f"{settings.can_interface}:{settings.can_channel}", settings.can_bitrate_bit_s)


def run_gateway(settings: Settings) -> int:
    engine = make_engine(settings.sqlalchemy_url)
    migrate(engine, service_key_source(settings))
    sessions = session_factory(engine)
    site_id = settings.can_site_id
    problem = check_site(sessions, site_id)
    if problem is not None:
        print(f"worksite gateway: error: {problem}", file=sys.stderr)
        engine.dispose()
        return EXIT_BAD_INPUT
    if settings.can_log_path is not None:
        write_site_dbc(sessions, settings.can_log_path.with_suffix(".dbc"), settings.can_gateway_address, site_id)
    with CanLink(bus_settings(settings), log_path=settings.can_log_path) as link:
        try:
            keys = service_key(settings)
        except ServiceKeyError as exc:
            keys = None
            log.warning("deliveries will fail: %s", exc)
        gateway = Gateway(
            sessions, link, settings.can_gateway_address, site_id, keys, settings.can_gateway_name_identity
        )
        signal.signal(signal.SIGTERM, lambda *_: gateway.stop_event.set())
        signal.signal(signal.SIGINT, lambda *_: gateway.stop_event.set())
        serves = f"site {site_id}'s bus" if site_id is not None else "every site's vehicles as one bus"
        print(
            f"worksite gateway: address 0x{settings.can_gateway_address:02X} on {link.settings.label}, {serves}",
            flush=True,
        )
        gateway.run()
    engine.dispose()
    return 0
