"""Frame-by-frame plan transfers between a PlanSender and a PlanReceiver on a simulated clock.

Each frame occupies the wire for FRAME_TIME_S (a worst-case stuffed 8-byte extended frame at 250 kbit/s);
faults come from the same seeded FaultyLink the lossy bus uses.
"""

from __future__ import annotations

import json
from collections import deque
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


def run(
    sender: PlanSender,
    receiver: PlanReceiver,
    down: FaultSettings | None = None,
    up: FaultSettings | None = None,
    limit_s: float = 120.0,
    cut: tuple[float, float] | None = None,
    start_s: float = 0.0,
) -> float:
    """Run until the sender is done; ``cut`` = (from, to) drops every frame both ways in that span."""
    to_vehicle, to_gateway = FaultyLink(down or FaultSettings()), FaultyLink(up or FaultSettings(seed=1))
    wire: deque[tuple[str, CanFrame]] = deque(("v", f) for f in sender.start(start_s))
    now = start_s
    while not sender.done and now < limit_s:
        if wire:
            direction, frame = wire.popleft()
            now += FRAME_TIME_S
            if cut is not None and cut[0] <= now < cut[1]:
                continue
            link = to_vehicle if direction == "v" else to_gateway
            for arrived in link.pass_frame(frame):
                if direction == "v":
                    wire.extend(("g", f) for f in receiver.on_frame(arrived, now))
                else:
                    wire.extend(("v", f) for f in sender.on_frame(arrived, now))
        else:
            now += 0.005
        wire.extend(("g", f) for f in receiver.on_tick(now))
        wire.extend(("v", f) for f in sender.on_tick(now))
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
