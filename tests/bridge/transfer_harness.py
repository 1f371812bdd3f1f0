"""Frame-by-frame plan transfers between a PlanSender and a PlanReceiver on a simulated clock.

Each frame occupies its direction's wire for FRAME_TIME_S (a worst-case stuffed 8-byte extended frame at
250 kbit/s), then travels the one-way delay; faults come from the same seeded FaultyLink the lossy bus uses.
"""

from __future__ import annotations

import heapq
import itertools
import json
import random
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path

from worksite_engine.bridge.faults import FaultSettings, FaultyLink
from worksite_engine.bridge.frames import CanFrame
from worksite_engine.bridge.manifest import Manifest, build_manifest
from worksite_engine.bridge.setpoints import encode_payload, resample
from worksite_engine.bridge.transfer_receiver import PlanReceiver, ReceiverMemory
from worksite_engine.bridge.transfer_sender import PlanSender

GATEWAY, VEHICLE = 0x80, 0x85  # vehicles in the self-configurable 0x81-0xF7 (decision #882)
KEY = bytes(range(32))
FRAME_TIME_S = 160 / 250_000
REFERENCE = Path(__file__).with_name("cycle_reference_trajectory.json")


@lru_cache(maxsize=1)
def reference_trajectory() -> dict[str, list[float]]:
    return json.loads(REFERENCE.read_text())


def reference_payload() -> bytes:
    return encode_payload(resample(reference_trajectory(), 10), 10, GATEWAY, VEHICLE)


@dataclass
class Vehicle:
    memory: ReceiverMemory = field(default_factory=ReceiverMemory)
    accepted: list[tuple[Manifest, bytes]] = field(default_factory=list)
    key: bytes = KEY

    def receiver(self) -> PlanReceiver:
        return PlanReceiver(VEHICLE, self.key, self.memory, lambda m, b: self.accepted.append((m, b)))


TICK_S = 0.001  # the bus loops poll every 1-2 ms (delivery.py, vehicle_process.py)


@dataclass
class Trace:
    """Every frame of a run: when it left and whether it was lost, and when it arrived; "v" is toward the vehicle,
    "g" toward the gateway."""

    departures: list[tuple[float, str, CanFrame, bool]] = field(default_factory=list)
    arrivals: list[tuple[float, str, CanFrame]] = field(default_factory=list)


@dataclass
class Wire:
    """One direction of the link: frames leave one frame time apart, then arrive ``delay_s`` (+ jitter) later."""

    faults: FaultyLink
    direction: str
    trace: Trace
    delay_s: float = 0.0
    jitter_s: float = 0.0  # uniform extra delay per frame: frames overtake each other (reordering)
    free_at_s: float = 0.0
    frames: int = 0
    rng: random.Random = field(default_factory=lambda: random.Random(7))

    def send(
        self, frames: list[CanFrame], now_s: float, cut: tuple[float, float] | None
    ) -> list[tuple[float, CanFrame]]:
        arrivals = []
        for frame in frames:
            self.free_at_s = max(now_s, self.free_at_s) + FRAME_TIME_S
            self.frames += 1
            if cut is not None and cut[0] <= self.free_at_s < cut[1]:
                continue
            passed = self.faults.pass_frame(frame)
            self.trace.departures.append((self.free_at_s, self.direction, frame, frame not in passed))
            for arrived in passed:
                arrivals.append((self.free_at_s + self.delay_s + self.rng.uniform(0.0, self.jitter_s), arrived))
        return arrivals


def run(
    sender: PlanSender,
    receiver: PlanReceiver,
    down: FaultSettings | None = None,
    up: FaultSettings | None = None,
    limit_s: float = 120.0,
    cut: tuple[float, float] | None = None,
    start_s: float = 0.0,
    delay_s: float = 0.0,
    jitter_s: float = 0.0,
    trace: Trace | None = None,
) -> float:
    """Run until the sender is done; ``cut`` = (from, to) drops every frame both ways that leaves in that span.

    ``delay_s`` is each direction's one-way delay (a radio between two buses), ``jitter_s`` a uniform extra
    delay per frame; ``trace`` collects every frame.
    """
    trace = trace if trace is not None else Trace()
    to_vehicle = Wire(FaultyLink(down or FaultSettings()), "v", trace, delay_s, jitter_s, start_s)
    to_gateway = Wire(FaultyLink(up or FaultSettings(seed=1)), "g", trace, delay_s, jitter_s, start_s)
    queue: list[tuple[float, int, str, CanFrame]] = []
    order = itertools.count()

    def post(direction: str, frames: list[CanFrame], now_s: float) -> None:
        wire = to_vehicle if direction == "v" else to_gateway
        for at_s, frame in wire.send(frames, now_s, cut):
            heapq.heappush(queue, (at_s, next(order), direction, frame))

    post("v", sender.start(start_s), start_s)
    now = start_s
    next_tick = start_s
    while not sender.done and now < limit_s:
        if queue and queue[0][0] <= next_tick:
            now, _, direction, frame = heapq.heappop(queue)
            trace.arrivals.append((now, direction, frame))
            if direction == "v":
                post("g", receiver.on_frame(frame, now), now)
            else:
                post("v", sender.on_frame(frame, now), now)
        else:
            now = next_tick
            next_tick += TICK_S
            post("g", receiver.on_tick(now), now)
            post("v", sender.on_tick(now), now)
    return now


def new_sender(
    plan_id: int = 7,
    sequence: int = 1,
    payload: bytes | None = None,
    key: bytes = KEY,
    origin_m: tuple[int, int] = (0, 0),
) -> PlanSender:
    manifest, body = build_manifest(
        plan_id, sequence, reference_payload() if payload is None else payload, key, origin_m
    )
    return PlanSender(manifest, body, GATEWAY, VEHICLE)
