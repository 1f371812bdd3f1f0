"""Frame-by-frame helpers for the vehicle's pure protocol: a gateway's authenticated commands and streams."""

from __future__ import annotations

from collections import deque
from collections.abc import Iterable

from tests.bridge.transfer_harness import FRAME_TIME_S, GATEWAY, KEY, VEHICLE
from worksite_engine.bridge import codec
from worksite_engine.bridge.command_sender import FreshnessCounter
from worksite_engine.bridge.errors import FrameError
from worksite_engine.bridge.frames import CanFrame
from worksite_engine.bridge.secure import command_frames
from worksite_engine.bridge.setpoints import Setpoint
from worksite_engine.bridge.streaming import stream_frames
from worksite_engine.bridge.transfer_codes import ResultCode
from worksite_engine.bridge.transfer_sender import PlanSender
from worksite_engine.bridge.vehicle_protocol import VehicleProtocol

FORGER = 0x99
WRONG_KEY = b"someone else's key, 32 bytes...."


def new_protocol(**options: object) -> VehicleProtocol:
    return VehicleProtocol(VEHICLE, GATEWAY, KEY, **options)  # type: ignore[arg-type]


def feed(protocol: VehicleProtocol, frames: Iterable[CanFrame], now_s: float) -> list[CanFrame]:
    out: list[CanFrame] = []
    for frame in frames:
        out += protocol.on_frame(frame, now_s)
    return out + protocol.on_tick(now_s)


def results(frames: Iterable[CanFrame]) -> list[tuple[ResultCode, int]]:
    """(code, plan id) of each Result among ``frames``."""
    found = []
    for frame in frames:
        try:
            decoded = codec.decode(frame)
        except FrameError:
            continue
        if decoded.function == codec.RESULT:
            found.append((ResultCode(int(decoded.signals["ResCode"])), int(decoded.signals["ResPlanId"])))
    return found


def command(code: int, plan_id: int, freshness: int, key: bytes = KEY, source: int = GATEWAY) -> list[CanFrame]:
    return command_frames(key, code, plan_id, freshness, source, VEHICLE)


class Gateway:
    """The gateway's freshness for the vehicle, and the frames it sends."""

    def __init__(self, key: bytes = KEY, source: int = GATEWAY):
        self.key, self.source = key, source
        self.counter = FreshnessCounter(key, source, VEHICLE)

    def command(self, code: int, plan_id: int = 0) -> list[CanFrame]:
        return command(code, plan_id, self.counter.next(), self.key, self.source)

    def setpoint(self, setpoint: Setpoint) -> list[CanFrame]:
        return stream_frames(setpoint, self.key, self.counter.next(), self.source, VEHICLE)


def run_with_forger(
    sender: PlanSender, vehicle: VehicleProtocol, forged: list[CanFrame], every_s: float, limit_s: float = 60.0
) -> float:
    """Like ``transfer_harness.run`` on a clean wire, with ``forged`` frames sent every ``every_s`` (they take
    their wire time too); the time the sender is done."""
    wire: deque[tuple[str, CanFrame]] = deque(("v", f) for f in forged)  # the forger speaks first
    wire.extend(("v", f) for f in sender.start(0.0))
    now, next_forgery_s = 0.0, every_s
    while not sender.done and now < limit_s:
        if now >= next_forgery_s:
            next_forgery_s += every_s
            wire.extend(("v", f) for f in forged)
        if wire:
            direction, frame = wire.popleft()
            now += FRAME_TIME_S
            if direction == "v":
                wire.extend(("g", f) for f in vehicle.on_frame(frame, now))
            else:
                wire.extend(("v", f) for f in sender.on_frame(frame, now))
        else:
            now += 0.005
        wire.extend(("g", f) for f in vehicle.on_tick(now))
        wire.extend(("v", f) for f in sender.on_tick(now))
    return now
