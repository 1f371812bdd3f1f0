"""Plan delivery for ``benchmarks.can_link``: the reference plan under loss, across a delay relay, and over 20 seeds.

Each delivery runs a vehicle node on its own virtual bus; a run is intact only if the body the vehicle
assembled is the body the gateway sent (not the manifest's CRC compared with itself). Delay conditions put a
:class:`~worksite_engine.bridge.bus.delay_relay.DelayRelay` between the gateway's bus and the vehicle's,
and their baseline is the same relay at 0 ms in the same run.

Targets (issue 26): at 100 ms one way, the plan in <= 3x the 0 ms time with <= 10 % of its packets sent
again; at 1 % loss, the slowest of 20 seeds <= 2x the fastest.
"""

from __future__ import annotations

import statistics
import tempfile
import threading
import time
from contextlib import ExitStack
from dataclasses import dataclass
from pathlib import Path

import can

from worksite_engine.bridge.bus.delay_relay import DelayRelay
from worksite_engine.bridge.bus.delivery import deliver
from worksite_engine.bridge.bus.link import CanLink
from worksite_engine.bridge.bus.settings import BusSettings
from worksite_engine.bridge.bus.vehicle_process import VehicleNode
from worksite_engine.bridge.faults import FaultSettings
from worksite_engine.bridge.j1939 import GATEWAY_ADDRESS
from worksite_engine.bridge.manifest import build_manifest
from worksite_engine.bridge.transfer_sender import PlanSender

BITRATE_BIT_S = 250_000
VEHICLE = 0x85  # in the self-configurable 0x81-0xF7 (decision #882)
KEY = bytes(range(32))
LOSS_CONDITIONS = {
    "0 %": FaultSettings(),
    "1 %": FaultSettings(loss=0.01),
    "5 % bursty": FaultSettings(burst_loss=0.05, mean_burst_frames=8),
    "10 %": FaultSettings(loss=0.10),
}
DELAYS_S = (0.0, 0.05, 0.1)
RADIO_TARGET_RATIO = 3.0
RADIO_TARGET_RETRANSMITTED = 0.10
LOSS_SPREAD_TARGET = 2.0


@dataclass(frozen=True)
class Delivery:
    state: str
    reason: str
    intact: bool
    time_s: float
    retransmitted: float  # share of the body's packets sent more than once
    frames_over_minimum: float
    bus_load: float
    packets: int


def deliver_once(payload: bytes, plan_id: int, fault: FaultSettings | None = None, seed: int = 0,
                 delay_s: float | None = None) -> Delivery:  # fmt: skip
    """One delivery; ``delay_s`` (None: one bus, no relay) puts a relay of that one-way delay in between."""
    gateway_bus = BusSettings("virtual", f"benchmark-plan-{plan_id}", BITRATE_BIT_S)
    vehicle_bus = gateway_bus if delay_s is None else BusSettings("virtual", f"benchmark-far-{plan_id}", BITRATE_BIT_S)
    fault = fault or FaultSettings()
    down = FaultSettings(**{**fault.__dict__, "seed": seed})
    up = FaultSettings(**{**fault.__dict__, "seed": seed + 1000})
    with tempfile.TemporaryDirectory() as folder, ExitStack() as stack:
        if delay_s is not None:
            sides = [can.Bus(interface="virtual", channel=bus.channel) for bus in (gateway_bus, vehicle_bus)]
            stack.enter_context(DelayRelay(sides[0], sides[1], delay_s))
        vehicle_link = CanLink(vehicle_bus, faults=up)
        # No drive and no telemetry: the figures are the transfer's alone, and no earlier plan's drive (seconds of
        # CPU in a thread) slows the next delivery.
        node = VehicleNode(vehicle_link, VEHICLE, KEY, Path(folder) / "state.json", transfer_only=True)
        thread = threading.Thread(target=node.run, daemon=True)
        thread.start()
        node.wait_claimed()  # the clock starts once the vehicle's address claim has settled
        manifest, body = build_manifest(plan_id, plan_id, payload, KEY)
        with CanLink(gateway_bus, faults=down) as gateway:
            start = time.perf_counter()
            sender = deliver(gateway, PlanSender(manifest, body, GATEWAY_ADDRESS, VEHICLE))
            elapsed_s = time.perf_counter() - start
            bits = gateway.bits_sent + vehicle_link.bits_sent
        node.stop()
        thread.join(5)
        vehicle_link.close()
    return Delivery(
        state=sender.state,
        reason=sender.reason,
        intact=sender.state == "delivered" and node.delivered_body == body,  # what the vehicle assembled
        time_s=elapsed_s,
        retransmitted=sender.chunks_retransmitted / sender.packets_total,
        frames_over_minimum=sender.frames_sent / (sender.packets_total + 7),  # the body, manifest and RTS
        bus_load=bits / (elapsed_s * BITRATE_BIT_S),
        packets=sender.packets_total,
    )


def _median(runs: list[Delivery], key: str) -> float:
    values = [float(getattr(r, key)) for r in runs if r.state == "delivered"]
    return statistics.median(values) if values else float("nan")


def _summary(runs: list[Delivery]) -> str:
    intact = 100.0 * sum(r.intact for r in runs) / len(runs)
    failed = [r for r in runs if r.state == "failed" and r.reason]
    accounted = 100.0 * (sum(r.intact for r in runs) + len(failed)) / len(runs)
    return (
        f"delivered intact {intact:.0f} %, failed with a reason {len(failed)}, accounted for {accounted:.0f} % "
        f"(target 100); time {_median(runs, 'time_s'):.2f} s; "
        f"retransmitted {100 * _median(runs, 'retransmitted'):.1f} % of {runs[0].packets} packets; "
        f"frames sent {_median(runs, 'frames_over_minimum'):.2f}x the minimum; "
        f"bus load {100 * _median(runs, 'bus_load'):.0f} % of {BITRATE_BIT_S // 1000} kbit/s"
    )


def run_plans(payload: bytes, runs: int, loss_seeds: int) -> bool:
    """Print every condition's figures and the targets; True if every target is met."""
    plan_id, met = 1, True

    def next_id() -> int:
        nonlocal plan_id
        plan_id += 1
        return plan_id

    print(f"\n== plan delivery: reference cycle, {len(payload)} B at 10 Hz, {runs} seeds per condition ==")
    for name, fault in LOSS_CONDITIONS.items():
        results = [deliver_once(payload, next_id(), fault, seed) for seed in range(runs)]
        print(f"loss {name}: {_summary(results)}")
        for r in results:
            if r.state == "failed":
                print(f"    failed: {r.reason}")

    print(f"\n== a radio between two buses: one-way delay {', '.join(f'{d * 1e3:g}' for d in DELAYS_S)} ms ==")
    by_delay = {d: [deliver_once(payload, next_id(), delay_s=d) for _ in range(runs)] for d in DELAYS_S}
    baseline_s = _median(by_delay[0.0], "time_s")
    for delay_s, results in by_delay.items():
        ratio = _median(results, "time_s") / baseline_s
        print(f"delay {delay_s * 1e3:g} ms: {_summary(results)}; {ratio:.2f}x the 0 ms time")
    worst = by_delay[DELAYS_S[-1]]
    ratio = _median(worst, "time_s") / baseline_s
    retransmitted = max(r.retransmitted for r in worst)
    ok = ratio <= RADIO_TARGET_RATIO and retransmitted <= RADIO_TARGET_RETRANSMITTED and all(r.intact for r in worst)
    met &= ok
    print(
        f"target at 100 ms: {ratio:.2f}x the same run's 0 ms time {baseline_s:.2f} s (<= {RADIO_TARGET_RATIO:g}x), "
        f"at most {100 * retransmitted:.1f} % of packets sent again (<= {100 * RADIO_TARGET_RETRANSMITTED:g} %): "
        f"{'met' if ok else 'MISSED'}"
    )

    loss = [deliver_once(payload, next_id(), FaultSettings(loss=0.01), seed) for seed in range(loss_seeds)]
    times = [r.time_s for r in loss]
    spread = max(times) / min(times)
    ok = spread <= LOSS_SPREAD_TARGET and all(r.intact for r in loss)
    met &= ok
    print(
        f"\n1 % loss over {loss_seeds} seeds: {min(times):.2f}-{max(times):.2f} s "
        f"(median {statistics.median(times):.2f} s), slowest {spread:.2f}x the fastest "
        f"(<= {LOSS_SPREAD_TARGET:g}x): {'met' if ok else 'MISSED'}; "
        f"{_summary(loss)}"
    )
    return met
