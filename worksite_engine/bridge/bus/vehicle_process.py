"""``worksite vehicle``: a stand-in for a machine on the bus.

It receives and acks plans (refusing what fails the manifest's checks), follows a live setpoint
stream under its watchdog, and drives an accepted plan on the reduced-order model
(:mod:`~worksite_engine.bridge.plan_drive`): it simulates the whole plan first (state ``preparing``, a
few seconds, in a thread so the bus keeps being served), then plays the simulated machine back in
time as its telemetry, at 10 Hz. Its replay memory lives in a state file beside its key.

A plan's poses are metres from the site origin its manifest states; the vehicle drives in that
relative frame (the reduced-order model's numbers stay small on any CRS), reports its position
relative to the same origin (PropB SitePosition), and :meth:`VehicleNode.site_setpoints` gives the
plan back in site coordinates. Live setpoints are relative to the latest accepted plan's origin.
"""

from __future__ import annotations

import os
import threading
import time
from dataclasses import asdict, replace
from pathlib import Path

from api_schemas.can_bridge import VehicleStateFile
from worksite_engine.bridge import codec
from worksite_engine.bridge.bus.link import CanLink
from worksite_engine.bridge.errors import FrameError, KeyFileError
from worksite_engine.bridge.frames import CanFrame
from worksite_engine.bridge.j1939 import GATEWAY_ADDRESS
from worksite_engine.bridge.manifest import Manifest
from worksite_engine.bridge.plan_drive import drive_plan, trace_sample
from worksite_engine.bridge.setpoints import Setpoint, decode_payload
from worksite_engine.bridge.site_origin import SiteOrigin
from worksite_engine.bridge.streaming import DEFAULT_STREAM_TIMEOUT_S, StreamWatchdog
from worksite_engine.bridge.telemetry import TELEMETRY_RATE_HZ, Telemetry, telemetry_frames
from worksite_engine.bridge.transfer_receiver import PlanReceiver, ReceiverMemory
from worksite_engine.errors import WorksiteInputError
from worksite_engine.vehicle.machine_simulation import MachineTrace
from worksite_engine.vehicle.params import load_machine
from worksite_engine.vehicle.simulation import SimulationError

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


def load_memory(path: Path) -> ReceiverMemory:
    if not path.exists():
        return ReceiverMemory()
    state = VehicleStateFile.model_validate_json(path.read_text())
    return ReceiverMemory(state.last_sequence, list(state.accepted_plan_ids), state.current_plan_id, state.current_mac)


def save_memory(path: Path, memory: ReceiverMemory) -> None:
    """Written to a temporary file and renamed, so a kill mid-write leaves the old state, never half a file."""
    state = VehicleStateFile(**asdict(memory))
    temporary = path.with_suffix(path.suffix + ".tmp")
    temporary.write_text(state.model_dump_json())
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
        self.memory = load_memory(state_path)
        self.receiver = PlanReceiver(address, key, self.memory, self._accepted)
        # Stopped, the engine falls to the machine's low idle (its parameter file).
        self.machine = load_machine(machine)
        self.low_idle_rad_s = self.machine.engine.low_idle_speed_rad_s
        self.watchdog = StreamWatchdog(stream_timeout_s, self.low_idle_rad_s)
        self.plan: tuple[Manifest, int, list[Setpoint]] | None = None  # setpoints relative to the origin
        self.origin = SiteOrigin()  # the latest accepted plan's site origin
        self.trace: MachineTrace | None = None
        self.delivered_body: bytes | None = None  # the latest accepted plan's body as this vehicle assembled it
        self.transfer_only = transfer_only
        self.drive_error = ""
        self._plan_started_s = 0.0
        self._next_telemetry_s = 0.0
        self._counter = 0
        self.state = "idle"
        self.running = False

    def _accepted(self, manifest: Manifest, body: bytes) -> None:
        save_memory(self.state_path, self.memory)
        self.delivered_body = body
        rate_hz, setpoints = decode_payload(body, self.gateway_address, self.address)
        self.origin = SiteOrigin(manifest.origin_x_m, manifest.origin_y_m)
        self.plan = (manifest, rate_hz, setpoints)
        self.trace = None
        self.state = "preparing"
        if not self.transfer_only:  # a drive is seconds of CPU, which would slow the next transfer measured
            threading.Thread(target=self._simulate, args=(manifest.plan_id, rate_hz, setpoints), daemon=True).start()

    def site_setpoints(self) -> list[Setpoint]:
        """The accepted plan's setpoints in site coordinates (its origin added back); empty without a plan."""
        if self.plan is None:
            return []
        return [self.origin.site(sp) for sp in self.plan[2]]

    def _simulate(self, plan_id: int, rate_hz: int, setpoints: list[Setpoint]) -> None:
        try:
            trace = drive_plan(self.machine, setpoints, rate_hz)
        except (SimulationError, WorksiteInputError) as exc:
            self.drive_error = f"plan {plan_id} could not be driven on the reduced-order model: {exc}"
            self.state = "stopped"
            return
        if self.plan is not None and self.plan[0].plan_id == plan_id:
            self.trace = trace
            self._plan_started_s = time.monotonic()
            self.state = "driving"

    def _on_frame(self, frame: CanFrame, now_s: float) -> None:
        self.link.send_all(self.receiver.on_frame(frame, now_s))
        if (frame.arbitration_id >> 16) & 0x1FF != 0xEF or (frame.arbitration_id >> 8) & 0xFF != self.address:
            return
        try:
            decoded = codec.decode(frame)
        except FrameError:
            return
        if decoded.function == codec.COMMAND and int(decoded.signals["CmdCode"]) == 2:
            self.state = "stopped"
            self.plan = None
        elif self.watchdog.on_setpoint_frame(decoded, now_s) is not None:
            self.state = "streaming"

    def _telemetry(self, now_s: float) -> Telemetry:
        plan_id, percent, index, fuel_rate_l_h = self.memory.current_plan_id or 0, 0.0, 0, 0.0
        point: Setpoint | None = None
        if self.state == "streaming":
            if self.watchdog.check(now_s):
                self.state = "stopped_stream_timeout"
            point = self.watchdog.latest
        if self.state == "stopped_stream_timeout":
            point = self.watchdog.safe_setpoint()
        elif self.plan is not None and self.state in ("preparing", "driving", "done"):
            manifest, rate_hz, setpoints = self.plan
            plan_id = manifest.plan_id
            if self.state == "preparing" or self.trace is None:
                point = replace(setpoints[0], speed_m_s=0.0, engine_speed_rad_s=self.low_idle_rad_s)
            else:
                elapsed_s = now_s - self._plan_started_s
                index = min(int(elapsed_s * rate_hz), len(setpoints) - 1)
                percent = 100.0 * index / max(len(setpoints) - 1, 1)
                simulated = trace_sample(self.trace, self.machine, elapsed_s)
                fuel_rate_l_h = simulated.pop("fuel_rate_l_h")
                point = Setpoint(index, **simulated)
                if elapsed_s >= float(self.trace.t_s[-1]):
                    self.state = "done"
        if point is None:
            point = Setpoint(0, 0.0, 0.0, 0.0, 0.0, 0.0, self.low_idle_rad_s, 0.0)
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
            state=self.state,
            sample_index=index,
        )

    def step(self, poll_s: float = 0.002) -> None:
        frame = self.link.recv(poll_s)
        now_s = time.monotonic()
        if frame is not None:
            self._on_frame(frame, now_s)
        self.link.send_all(self.receiver.on_tick(now_s))
        if now_s >= self._next_telemetry_s and not self.transfer_only:
            self._next_telemetry_s = now_s + 1.0 / TELEMETRY_RATE_HZ
            self.link.send_all(telemetry_frames(self._telemetry(now_s), self.address, self._counter))
            self._counter = (self._counter + 1) & 0x0F

    def run(self, duration_s: float | None = None) -> None:
        end_s = None if duration_s is None else time.monotonic() + duration_s
        self.running = True
        while self.running and (end_s is None or time.monotonic() < end_s):
            self.step()

    def stop(self) -> None:
        self.running = False
