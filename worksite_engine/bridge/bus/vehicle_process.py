"""``worksite vehicle``: a stand-in for a machine on the bus.

The protocol is :class:`~worksite_engine.bridge.vehicle_protocol.VehicleProtocol` (pure); this node
does its I/O. It drives an accepted plan on the reduced-order model
(:mod:`~worksite_engine.bridge.plan_drive`): it simulates the whole plan first (state ``preparing``, a
few seconds, in a thread so the bus keeps being served), then plays the simulated machine back in
time as its telemetry, at 10 Hz. Its state (replay memory, freshness, run state and the held plan)
lives in a state file beside its key, written before any answer that depends on it goes out.

A plan's poses are metres from the site origin its manifest states; the vehicle drives in that
relative frame (the reduced-order model's numbers stay small on any CRS), reports its position
relative to the same origin (PropB SitePosition), and :meth:`VehicleNode.site_setpoints` gives the
plan back in site coordinates. Live setpoints are relative to the latest accepted plan's origin.
"""

from __future__ import annotations

import logging
import os
import queue
import threading
import time
from dataclasses import replace
from pathlib import Path

from api_schemas.can_bridge import VehicleStateFile
from worksite_engine.bridge import codec
from worksite_engine.bridge.address_claim import NULL_ADDRESS, VEHICLE_ADDRESSES, vehicle_name
from worksite_engine.bridge.bus.link import CanLink
from worksite_engine.bridge.diagnostics import SPN_PLAN_REFUSED_BASE, STREAM_TIMEOUT, plan_refused
from worksite_engine.bridge.errors import KeyFileError, SignalRangeError
from worksite_engine.bridge.frames import CanFrame
from worksite_engine.bridge.j1939 import GATEWAY_ADDRESS, pgn_of
from worksite_engine.bridge.manifest import Manifest
from worksite_engine.bridge.network_manners import NetworkManners
from worksite_engine.bridge.plan_drive import drive_plan, trace_sample
from worksite_engine.bridge.run_state import STOP_STATES
from worksite_engine.bridge.setpoints import Setpoint
from worksite_engine.bridge.site_origin import SiteOrigin
from worksite_engine.bridge.streaming import DEFAULT_STREAM_TIMEOUT_S, StreamWatchdog
from worksite_engine.bridge.telemetry import TELEMETRY_MESSAGES, TELEMETRY_RATE_HZ, Telemetry, telemetry_frames
from worksite_engine.bridge.vehicle_protocol import HeldPlan, VehicleProtocol
from worksite_engine.vehicle.machine_simulation import MachineTrace
from worksite_engine.vehicle.params import load_machine

log = logging.getLogger("worksite.vehicle")
MIN_KEY_BYTES = 16  # HMAC keys shorter than 128 bits are refused (NIST SP 800-107 r1, section 5.2)


def read_key(path: Path) -> bytes:
    """A key file holds the vehicle's key as hex (one line); the service writes the same format."""
    try:
        text = path.read_text().strip()
    except OSError as exc:
        raise KeyFileError(f"cannot read the key file {path}: {exc.strerror}") from exc
    try:
        key = bytes.fromhex(text)
    except ValueError as exc:
        raise KeyFileError(f"the key file {path} must hold the key as hexadecimal digits") from exc
    if len(key) < MIN_KEY_BYTES:
        raise KeyFileError(f"the key in {path} has {len(key)} bytes; use at least {MIN_KEY_BYTES} (32 hex digits)")
    return key


def load_state(path: Path) -> VehicleStateFile | None:
    if not path.exists():
        return None
    return VehicleStateFile.model_validate_json(path.read_text())


def save_state(path: Path, state: VehicleStateFile) -> None:
    """Written to a temporary file, synced and renamed, so a kill mid-write leaves the old state, never half a file."""
    temporary = path.with_suffix(path.suffix + ".tmp")
    with temporary.open("w") as handle:
        handle.write(state.model_dump_json())
        handle.flush()
        os.fsync(handle.fileno())
    os.replace(temporary, path)


class VehicleNode:
    def __init__(
        self,
        link: CanLink,
        address: int,
        key: bytes,
        state_path: Path,
        gateway_address: int = GATEWAY_ADDRESS,
        stream_timeout_s: float = DEFAULT_STREAM_TIMEOUT_S,
        machine: str = "reference-midsize",
        transfer_only: bool = False,  # receive plans, neither drive them nor send telemetry (transfer benchmarks)
    ):
        self.link = link
        self.address = address
        self.gateway_address = gateway_address
        self.state_path = state_path
        # J1939 manners (issue 26): claim the address under the vehicle's NAME, move within the vehicles' range if
        # a lower NAME holds it, answer Requests, send DM1. Plans keep the address they were made for (the
        # payload's checksums cover it), so a moved vehicle still reads them (VehicleProtocol.payload_address).
        self.manners = NetworkManners(vehicle_name(key), address, VEHICLE_ADDRESSES)
        self.manners.answer_with_latest(
            pgn_of(codec.database().get_message_by_name(m).frame_id) for m in TELEMETRY_MESSAGES
        )
        self._claim_started = False
        self._refusals_seen = 0
        self._accepted_plan_id: int | None = None
        # Stopped, the engine falls to the machine's low idle (its parameter file).
        self.machine = load_machine(machine)
        self.low_idle_rad_s = self.machine.engine.low_idle_speed_rad_s
        self.protocol = VehicleProtocol(
            address, gateway_address, key, load_state(state_path), stream_timeout_s, self.low_idle_rad_s
        )
        self.traces: dict[int, MachineTrace] = {}
        self.transfer_only = transfer_only
        self.drive_error = ""
        self._prepared: queue.Queue[tuple[int, MachineTrace | None, str]] = queue.Queue()
        self._next_telemetry_s = 0.0
        self._counter = 0
        self._last_point: Setpoint | None = None
        self._point: Setpoint | None = None
        self.running = False
        self._flush([])

    @property
    def state(self) -> str:
        return self.protocol.run.state

    @property
    def watchdog(self) -> StreamWatchdog:
        return self.protocol.watchdog

    @property
    def plan(self) -> tuple[Manifest, int, list[Setpoint]] | None:
        held = self.protocol.plan
        return None if held is None else (held.manifest, held.rate_hz, held.setpoints)

    @property
    def origin(self) -> SiteOrigin:
        """The held plan's site origin; live setpoints are relative to it ((0, 0) before any plan)."""
        held = self.protocol.plan
        return SiteOrigin() if held is None else SiteOrigin(held.manifest.origin_x_m, held.manifest.origin_y_m)

    @property
    def delivered_body(self) -> bytes | None:
        """The held plan's body as this vehicle assembled it (what a transfer benchmark compares)."""
        held = self.protocol.plan
        return None if held is None else held.body

    def site_setpoints(self) -> list[Setpoint]:
        """The held plan's setpoints in site coordinates (its origin added back); empty without a plan."""
        held = self.protocol.plan
        return [] if held is None else [self.origin.site(sp) for sp in held.setpoints]

    def _flush(self, frames: list[CanFrame]) -> None:
        """Save the state the frames depend on, start simulations asked for, then send the frames."""
        protocol = self.protocol
        if protocol.dirty:
            try:
                save_state(self.state_path, protocol.saved())
            except OSError as exc:
                # Nothing that depends on unsaved state goes out, and a machine that cannot keep its memory stops.
                if protocol.run.state not in STOP_STATES:
                    print(f"vehicle 0x{self.address:02X}: cannot write {self.state_path}: {exc}", flush=True)
                protocol.run.stop(f"cannot write the state file: {exc.strerror}")
                return
            protocol.dirty = False
        while protocol.to_prepare:
            held = protocol.to_prepare.pop(0)
            self.traces.pop(held.manifest.plan_id, None)
            if not self.transfer_only:  # a drive is seconds of CPU, which would slow the next transfer measured
                threading.Thread(target=self._simulate, args=(held,), daemon=True).start()
        self._send(frames)

    def _send(self, frames: list[CanFrame]) -> None:
        self.link.send_all(frames)
        self.manners.sent(frames)

    def _follow_address(self) -> None:
        if self.manners.address not in (NULL_ADDRESS, self.address):
            log.warning("a node with a lower NAME holds 0x%02X: now at 0x%02X", self.address, self.manners.address)
            self.address = self.protocol.address = self.protocol.receiver.address = self.manners.address

    def _diagnose(self, now_s: float) -> None:
        """DM1's DTCs: a stream timeout while the machine stands for it, a refused plan until one is accepted."""
        dm1 = self.manners.dm1
        if dm1 is None:
            return
        if self.state == "stopped_stream_timeout":
            dm1.set_active(STREAM_TIMEOUT, now_s)
        else:
            dm1.clear(STREAM_TIMEOUT, now_s)
        held = self.protocol.plan
        accepted = held.manifest.plan_id if held is not None else None
        if accepted is not None and accepted != self._accepted_plan_id:  # a plan accepted: refusals are past
            dm1.clear_where(SPN_PLAN_REFUSED_BASE, SPN_PLAN_REFUSED_BASE + 256, now_s)
        self._accepted_plan_id = accepted
        receiver = self.protocol.receiver
        unseen = min(receiver.rejection_count - self._refusals_seen, len(receiver.rejections))
        for _plan_id, code in list(receiver.rejections)[len(receiver.rejections) - unseen :]:
            dm1.clear_where(SPN_PLAN_REFUSED_BASE, SPN_PLAN_REFUSED_BASE + 256, now_s)
            dm1.set_active(plan_refused(int(code)), now_s)
        self._refusals_seen = receiver.rejection_count

    def _simulate(self, held: HeldPlan) -> None:
        """In a thread: the plan on the reduced-order model; the bus loop hears the outcome through a queue."""
        try:
            trace = drive_plan(self.machine, held.setpoints, held.rate_hz)
        except Exception as exc:  # noqa: BLE001 - any failure to prepare is the plan's, reported, never a dead vehicle
            self._prepared.put((held.manifest.plan_id, None, f"{type(exc).__name__}: {exc}"))
            return
        self._prepared.put((held.manifest.plan_id, trace, ""))

    def _collect_prepared(self, now_s: float) -> list[CanFrame]:
        out: list[CanFrame] = []
        while not self._prepared.empty():
            plan_id, trace, problem = self._prepared.get()
            if trace is None:
                self.drive_error = f"plan {plan_id} could not be driven on the reduced-order model: {problem}"
                out += self.protocol.plan_failed(plan_id, problem)
            else:
                held = self.protocol.plan
                if held is not None and held.manifest.plan_id == plan_id:
                    self.traces = {plan_id: trace}  # only the held plan's: a trace is megabytes
                out += self.protocol.plan_prepared(plan_id, float(trace.t_s[-1]), now_s)
        return out

    def _telemetry(self, now_s: float) -> Telemetry:
        run = self.protocol.run
        held = self.protocol.plan
        plan_id, percent, index, fuel_rate_l_h = self.protocol.memory.current_plan_id or 0, 0.0, 0, 0.0
        point: Setpoint | None = None
        trace = self.traces.get(held.manifest.plan_id) if held is not None else None
        if run.state == "streaming":
            point = self.watchdog.latest
        elif run.state in STOP_STATES and self._last_point is not None:
            # Stopped where it was: standing, the bucket held, the engine at low idle.
            point = replace(self._last_point, speed_m_s=0.0, engine_speed_rad_s=self.low_idle_rad_s)
        if held is not None and point is None and run.state != "idle":
            plan_id = held.manifest.plan_id
            if run.state == "driving" and trace is not None:
                elapsed_s = now_s - run.plan_started_s
                index = min(int(elapsed_s * held.rate_hz), len(held.setpoints) - 1)
                percent = 100.0 * index / max(len(held.setpoints) - 1, 1)
                simulated = trace_sample(trace, self.machine, elapsed_s)
                fuel_rate_l_h = simulated.pop("fuel_rate_l_h")
                point = Setpoint(index, **simulated)
            else:  # preparing, held in a stop, done: standing, engine at low idle
                where = held.setpoints[-1] if run.state == "done" else held.setpoints[0]
                point = replace(where, speed_m_s=0.0, engine_speed_rad_s=self.low_idle_rad_s)
                if run.state == "done":
                    index, percent = where.sample_index, 100.0
        if point is None:
            point = Setpoint(0, 0.0, 0.0, 0.0, 0.0, 0.0, self.low_idle_rad_s, 0.0)
        self._point = point
        return Telemetry(
            x_m=point.x_m,
            y_m=point.y_m,
            heading_rad=point.heading_rad,
            lift_cylinder_m=max(point.lift_cylinder_m, 0.0),
            bucket_angle_rad=point.bucket_angle_rad,
            engine_speed_rad_s=point.engine_speed_rad_s,
            speed_m_s=point.speed_m_s,
            fuel_rate_l_h=max(fuel_rate_l_h, 0.0),
            plan_id=plan_id,
            progress_percent=round(percent, 1),
            state=run.state,
            sample_index=index,
        )

    def step(self, poll_s: float = 0.002) -> None:
        frame = self.link.recv(poll_s)
        now_s = time.monotonic()
        if not self._claim_started:
            self._claim_started = True
            self._send(self.manners.start(now_s))
        out: list[CanFrame] = []
        if frame is not None:
            self._send(self.manners.on_frame(frame, now_s))
            self._follow_address()
            if self.manners.ready:
                out += self.protocol.on_frame(frame, now_s)
        self._send(self.manners.on_tick(now_s))
        if not self.manners.ready:  # claiming, or silenced by a lost address (J1939-81): nothing else goes out
            return
        out += self._collect_prepared(now_s)
        out += self.protocol.on_tick(now_s)
        self._flush(out)
        if now_s >= self._next_telemetry_s and not self.transfer_only:
            self._next_telemetry_s = now_s + 1.0 / TELEMETRY_RATE_HZ
            try:
                frames = telemetry_frames(self._telemetry(now_s), self.address, self._counter)
            except SignalRangeError as exc:  # the simulated machine left what the DBC carries: a fault, and a stop
                self.protocol.run.stop(f"telemetry out of range: {exc}")
                self.protocol.dirty = True
                return
            self._last_point = self._point  # where a stop holds: the last position the machine reported
            self._send(frames)
            self._counter = (self._counter + 1) & 0x0F
            self._diagnose(now_s)

    def wait_claimed(self, timeout_s: float = 5.0) -> bool:
        """For a caller whose thread runs :meth:`run`: wait until the address claim has settled (J1939-81, about
        250 ms), before which the node sends and acts on nothing else. Whether it settled within ``timeout_s``."""
        deadline_s = time.monotonic() + timeout_s
        while not self.manners.ready and time.monotonic() < deadline_s:
            time.sleep(0.01)
        return self.manners.ready

    def run(self, duration_s: float | None = None) -> None:
        end_s = None if duration_s is None else time.monotonic() + duration_s
        self.running = True
        while self.running and (end_s is None or time.monotonic() < end_s):
            self.step()

    def stop(self) -> None:
        self.running = False
