"""Issue 26's security targets on real python-can buses: forgers, forged setpoints, safe stops.

Run: python -m benchmarks.can_secure [--runs 3] [--trajectory FILE]

1. Delivery of the reference plan (1,221 chunks) to a vehicle node on a ``virtual`` bus, clean and
   while a forger sends a forged manifest (a newer sequence, another key) every 0.5 s from 0x99 and
   spoofing the gateway's 0x80; ``--runs`` each, median time. Target: forged <= 2x clean.
2. A live stream of 100 authentic setpoints with 200 forged ones between them (another source; the
   gateway's address spoofed with another key and freshness far ahead). Target: 0 forged acted on.
3. Safe stops: after a stream timeout, a plan delivered and prepared, 3 s of watching. Target: 0
   resumptions without an authenticated command.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import tempfile
import threading
import time
from pathlib import Path

from worksite_engine.bridge.bus.delivery import deliver
from worksite_engine.bridge.bus.exchange import run_exchange
from worksite_engine.bridge.bus.link import CanLink
from worksite_engine.bridge.bus.settings import BusSettings
from worksite_engine.bridge.bus.vehicle_process import VehicleNode
from worksite_engine.bridge.command_sender import START_STREAM, CommandSender, FreshnessCounter
from worksite_engine.bridge.manifest import build_manifest, manifest_frames
from worksite_engine.bridge.run_state import MOVING_STATES
from worksite_engine.bridge.setpoints import encode_payload, resample
from worksite_engine.bridge.streaming import stream_frames
from worksite_engine.bridge.transfer_sender import PlanSender

GATEWAY, VEHICLE, FORGER = 0x80, 0x85, 0x99  # the vehicle in the self-configurable 0x81-0xF7 (#882)
KEY, WRONG_KEY = bytes(range(32)), bytes(range(32, 64))
REFERENCE = Path(__file__).resolve().parents[1] / "tests" / "bridge" / "cycle_reference_trajectory.json"


class _Vehicle:
    def __init__(self, settings: BusSettings, folder: str):
        self.link = CanLink(settings)
        self.node = VehicleNode(self.link, VEHICLE, KEY, Path(folder) / "state.json")
        self.thread = threading.Thread(target=self.node.run, daemon=True)
        self.thread.start()
        self.node.wait_claimed()

    def close(self) -> None:
        # The plan's simulation runs in a thread of this process: let it end, or it slows the next run.
        end_s = time.monotonic() + 120.0
        while self.node.state == "preparing" and time.monotonic() < end_s:
            time.sleep(0.1)
        self.node.stop()
        self.thread.join(5)
        self.link.close()


def _forge(settings: BusSettings, every_s: float, halt: threading.Event) -> None:
    manifest, _ = build_manifest(900, 10**6, b"forged" * 10, WRONG_KEY)
    frames = manifest_frames(manifest, FORGER, VEHICLE) + manifest_frames(manifest, GATEWAY, VEHICLE)
    with CanLink(settings) as link:
        while not halt.wait(every_s):
            link.send_all(frames)


def delivery_s(payload: bytes, plan_id: int, forger_every_s: float | None) -> float:
    settings = BusSettings("virtual", f"secure-bench-{plan_id}")
    with tempfile.TemporaryDirectory() as folder:
        vehicle = _Vehicle(settings, folder)
        vehicle.node._next_telemetry_s = float("inf")  # telemetry off: the figures are the transfer's alone
        halt = threading.Event()
        forger = threading.Thread(target=_forge, args=(settings, forger_every_s or 1.0, halt), daemon=True)
        if forger_every_s is not None:
            forger.start()
        manifest, body = build_manifest(plan_id, 1, payload, KEY)
        with CanLink(settings) as gateway:
            started = time.perf_counter()
            sender = deliver(gateway, PlanSender(manifest, body, GATEWAY, VEHICLE))
            elapsed_s = time.perf_counter() - started
        halt.set()
        vehicle.close()
    if sender.state != "delivered":
        raise SystemExit(f"delivery failed: {sender.reason}")
    return elapsed_s


def forged_setpoints_acted(setpoints: list) -> tuple[int, int]:
    settings = BusSettings("virtual", "secure-bench-stream")
    with tempfile.TemporaryDirectory() as folder:
        vehicle = _Vehicle(settings, folder)
        with CanLink(settings) as gateway, CanLink(settings) as forger:
            counter = FreshnessCounter(KEY, GATEWAY, VEHICLE)
            run_exchange(gateway, CommandSender(counter, START_STREAM))
            spoofed = FreshnessCounter(WRONG_KEY, GATEWAY, VEHICLE, last=50_000)
            for k in range(100):
                fake = setpoints[(k + 120) % len(setpoints)]
                forger.send_all(stream_frames(fake, KEY, 90_000 + k, FORGER, VEHICLE))
                forger.send_all(stream_frames(fake, WRONG_KEY, spoofed.next(), GATEWAY, VEHICLE))
                gateway.send_all(stream_frames(setpoints[k], KEY, counter.next(), GATEWAY, VEHICLE))
                time.sleep(0.1)
            acted = vehicle.node.protocol.counts.setpoints_acted
            # Resumptions without a command: the stream stops, a plan comes and is prepared, nothing moves.
            time.sleep(0.5)
            deliver(gateway, PlanSender(*build_manifest(77, 1, encode_payload(setpoints, 10, GATEWAY, VEHICLE), KEY),
                                        GATEWAY, VEHICLE))  # fmt: skip
            resumptions, previous, end_s = 0, vehicle.node.state, time.monotonic() + 15.0
            while time.monotonic() < end_s and (77 not in vehicle.node.traces or time.monotonic() < end_s - 12.0):
                state = vehicle.node.state
                resumptions += state in MOVING_STATES and previous not in MOVING_STATES
                previous = state
                time.sleep(0.01)
        vehicle.close()
    return acted - 100, resumptions


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=3)
    parser.add_argument("--trajectory", type=Path, default=REFERENCE)
    args = parser.parse_args()
    setpoints = resample(json.loads(args.trajectory.read_text()), 10)
    payload = encode_payload(setpoints, 10, GATEWAY, VEHICLE)
    clean, forged = [], []
    for k in range(args.runs):  # interleaved, so a change of the host's load hits both alike
        clean.append(delivery_s(payload, 100 + k, None))
        forged.append(delivery_s(payload, 200 + k, 0.5))
    ratio = statistics.median(forged) / statistics.median(clean)
    print(f"clean runs {', '.join(f'{t:.2f}' for t in clean)} s; forged {', '.join(f'{t:.2f}' for t in forged)} s")
    print(f"delivery, median of {args.runs}: clean {statistics.median(clean):.2f} s, "
          f"forged manifest every 0.5 s {statistics.median(forged):.2f} s ({ratio:.2f}x, target <= 2x)")  # fmt: skip
    extra, resumptions = forged_setpoints_acted(setpoints)
    print(
        f"setpoints acted on: {100 + extra} with 100 authentic among 200 forged, so forged acted on: {extra} "
        f"(target 0; below 0: authentic ones were missed); resumptions without a command: {resumptions}"
    )
    return 0 if ratio <= 2.0 and extra == 0 and resumptions == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
