"""The report's link test (section 2.1.4) on python-can buses, and plan delivery under loss (issue 17).

Run: python -m benchmarks.can_link [--frames 10000] [--interval-ms 1] [--runs 5] [--trajectory FILE]

1. Link: ``--frames`` frames, one every ``--interval-ms``, paced to 250 kbit/s, over ``virtual`` (two buses
   in one process) and over ``udp_multicast`` between two processes inside a network namespace made
   with ``unshare -n`` (root; without it, the host's namespace, and the script says so). It prints the
   accuracy (every payload bit-exact and in order) and the one-way latency p50/p99, against a baseline
   measured in the same run: the p99 overshoot of the same timed 1 ms sleeps with no bus at all.
2. Plans: the reference cycle (``scenarios/cycle_reference.json``, solved here unless ``--trajectory``
   gives a trajectory JSON) sent at 10 Hz setpoints to a vehicle node on a virtual bus with seeded faults
   both ways: 0 %, 1 %, 5 % in Gilbert-Elliott bursts, and 10 % loss, ``--runs`` seeds each. It prints
   the share delivered intact (every other run must end failed with a reason), the median time to
   deliver, the retransmission overhead and the bus load against 250 kbit/s.

Targets (issue 17): 100 % accuracy without loss; p99 < 5 ms at a 1 ms interval; 100 % of plans delivered
intact, or failed with a reason, at up to 10 % loss.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import can
import numpy as np

from worksite_engine import api
from worksite_engine.bridge.bus.delivery import deliver
from worksite_engine.bridge.bus.link import CanLink, frame_bits_worst_case
from worksite_engine.bridge.bus.settings import BusSettings
from worksite_engine.bridge.bus.vehicle_process import VehicleNode
from worksite_engine.bridge.faults import FaultSettings
from worksite_engine.bridge.frames import CanFrame
from worksite_engine.bridge.j1939 import GATEWAY_ADDRESS, frame_id
from worksite_engine.bridge.manifest import build_manifest
from worksite_engine.bridge.setpoints import encode_payload, resample
from worksite_engine.bridge.transfer_sender import PlanSender

REPO = Path(__file__).resolve().parents[1]
SCENARIO = REPO / "scenarios" / "cycle_reference.json"
BITRATE_BIT_S = 250_000
P99_TARGET_S = 0.005
VEHICLE = 0x05
KEY = bytes(range(32))
GROUP = "239.74.163.17"
LINK_ID = frame_id(6, 0xFF20, 0x10)  # a PropB test PGN outside the bridge's DBC
CONDITIONS = {
    "0 %": FaultSettings(),
    "1 %": FaultSettings(loss=0.01),
    "5 % bursty": FaultSettings(burst_loss=0.05, mean_burst_frames=8),
    "10 %": FaultSettings(loss=0.10),
}


def _payload(k: int) -> bytes:
    """Frame k's 8 bytes: its index and a pattern that changes every bit position over the run."""
    return k.to_bytes(4, "little") + ((k * 2654435761) & 0xFFFFFFFF).to_bytes(4, "little")


def _sleep_until(t_s: float) -> None:
    remaining = t_s - time.perf_counter()
    if remaining > 0.0003:
        time.sleep(remaining - 0.0002)
    while time.perf_counter() < t_s:
        pass


def send_frames(link: CanLink, frames: int, interval_s: float) -> list[float]:
    start = time.perf_counter() + 0.05
    sent = []
    for k in range(frames):
        _sleep_until(start + k * interval_s)
        sent.append(time.perf_counter())
        link.send(CanFrame(LINK_ID, _payload(k)))
    return sent


def receive_frames(bus: can.BusABC, frames: int, quiet_s: float = 2.0) -> list[tuple[float, bytes]]:
    got = []
    while len(got) < frames:
        message = bus.recv(quiet_s)
        if message is None:
            break
        if message.arbitration_id == LINK_ID:
            got.append((time.perf_counter(), bytes(message.data)))
    return got


def link_figures(sent: list[float], got: list[tuple[float, bytes]], frames: int) -> dict[str, float]:
    exact = len(got) == frames and all(data == _payload(k) for k, (_, data) in enumerate(got))
    indices = [int.from_bytes(data[:4], "little") for _, data in got]
    latencies = np.array([t - sent[i] for (t, _), i in zip(got, indices, strict=True) if i < len(sent)])
    return {
        "received": len(got),
        "accuracy_percent": 100.0 * sum(1 for k, (_, d) in enumerate(got) if d == _payload(k)) / frames,
        "bit_exact_in_order": float(exact),
        "p50_ms": float(np.percentile(latencies, 50) * 1e3) if latencies.size else float("nan"),
        "p99_ms": float(np.percentile(latencies, 99) * 1e3) if latencies.size else float("nan"),
        "max_ms": float(latencies.max() * 1e3) if latencies.size else float("nan"),
    }


def sleep_baseline_p99_ms(frames: int, interval_s: float) -> float:
    """The p99 lateness of the same timed sends with no bus: what the host's scheduler alone costs."""
    start = time.perf_counter() + 0.01
    late = []
    for k in range(frames):
        _sleep_until(start + k * interval_s)
        late.append(time.perf_counter() - (start + k * interval_s))
    return float(np.percentile(late, 99) * 1e3)


def virtual_link(frames: int, interval_s: float) -> dict[str, float]:
    settings = BusSettings("virtual", "benchmark-link", BITRATE_BIT_S)
    receiver = can.Bus(interface="virtual", channel=settings.channel)
    got: list[tuple[float, bytes]] = []
    thread = threading.Thread(target=lambda: got.extend(receive_frames(receiver, frames)))
    thread.start()
    with CanLink(settings) as link:
        sent = send_frames(link, frames, interval_s)
    thread.join()
    receiver.shutdown()
    return link_figures(sent, got, frames)


def _child(role: str, frames: int, interval_s: float, out: Path) -> None:
    """One side of the udp_multicast run; times are CLOCK_MONOTONIC, shared by processes on one host."""
    settings = BusSettings("udp_multicast", GROUP, BITRATE_BIT_S)
    if role == "rx":
        bus = can.Bus(interface="udp_multicast", channel=GROUP, hop_limit=1)
        (out / "ready").write_text("1")
        got = receive_frames(bus, frames, quiet_s=5.0)
        bus.shutdown()
        (out / "rx.json").write_text(json.dumps([(t, d.hex()) for t, d in got]))
    else:
        while not (out / "ready").exists():
            time.sleep(0.01)
        time.sleep(0.2)
        with CanLink(settings) as link:
            sent = send_frames(link, frames, interval_s)
        (out / "tx.json").write_text(json.dumps(sent))


def multicast_link(frames: int, interval_s: float) -> tuple[dict[str, float], str]:
    with tempfile.TemporaryDirectory() as folder:
        out = Path(folder)
        child = [sys.executable, "-m", "benchmarks.can_link", "--child", "{}", "--frames", str(frames),
                 "--interval-ms", str(interval_s * 1e3), "--out", str(out)]  # fmt: skip
        rx, tx = (" ".join(child).replace("{}", role) for role in ("rx", "tx"))
        script = f"ip link set lo up && ip route add 224.0.0.0/4 dev lo && ({rx} & {tx}; wait)"
        where = "two processes in a network namespace (unshare -n)"
        env = {**os.environ, "PYTHONPATH": str(REPO)}
        done = subprocess.run(["unshare", "-n", "sh", "-c", script], env=env, capture_output=True, text=True)
        if done.returncode != 0 or not (out / "rx.json").exists():
            where = f"two processes in the host's namespace (unshare failed: {done.stderr.strip()[:120]})"
            for file in out.iterdir():
                file.unlink()
            subprocess.run(["sh", "-c", f"{rx} & {tx}; wait"], env=env, check=True)
        sent = json.loads((out / "tx.json").read_text())
        got = [(t, bytes.fromhex(d)) for t, d in json.loads((out / "rx.json").read_text())]
    return link_figures(sent, got, frames), where


def reference_trajectory(path: Path | None) -> dict[str, list[float]]:
    if path is not None:
        return json.loads(path.read_text())
    solution = api.optimize(api.load_scenario(SCENARIO))
    if solution.status != "optimal" or solution.trajectory is None:
        raise SystemExit(f"the reference cycle did not solve: {solution.message}")
    return solution.trajectory  # type: ignore[return-value]


def deliver_once(body_payload: bytes, fault: FaultSettings, seed: int, plan_id: int) -> dict[str, float | str]:
    settings = BusSettings("virtual", f"benchmark-plan-{plan_id}", BITRATE_BIT_S)
    down = FaultSettings(**{**fault.__dict__, "seed": seed})
    up = FaultSettings(**{**fault.__dict__, "seed": seed + 1000})
    with tempfile.TemporaryDirectory() as folder:
        vehicle_link = CanLink(settings, faults=up)
        node = VehicleNode(vehicle_link, VEHICLE, KEY, Path(folder) / "state.json")
        node._next_telemetry_s = float("inf")  # telemetry off: the figures are the transfer's alone
        thread = threading.Thread(target=node.run, daemon=True)
        thread.start()
        manifest, body = build_manifest(plan_id, plan_id, body_payload, KEY)
        with CanLink(settings, faults=down) as gateway:
            start = time.perf_counter()
            sender = deliver(gateway, PlanSender(manifest, body, GATEWAY_ADDRESS, VEHICLE))
            elapsed_s = time.perf_counter() - start
            bits = gateway.bits_sent + vehicle_link.bits_sent
        node.stop()
        thread.join(5)
        vehicle_link.close()
    intact = (
        sender.state == "delivered" and node.plan is not None and node.plan[0].payload_crc32 == manifest.payload_crc32
    )
    return {
        "state": sender.state,
        "reason": sender.reason,
        "intact": float(intact),
        "time_s": elapsed_s,
        "retransmitted": sender.chunks_retransmitted / manifest.chunk_count,
        "frames_over_minimum": sender.frames_sent / (manifest.chunk_count + 4),
        "bus_load": bits / (elapsed_s * BITRATE_BIT_S),
        "chunks": manifest.chunk_count,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--frames", type=int, default=10_000)
    parser.add_argument("--interval-ms", type=float, default=1.0)
    parser.add_argument("--runs", type=int, default=5, help="seeds per loss condition")
    parser.add_argument("--trajectory", type=Path, default=None, help="trajectory JSON instead of solving")
    parser.add_argument("--skip-link", action="store_true")
    parser.add_argument("--child", choices=("rx", "tx"), help=argparse.SUPPRESS)
    parser.add_argument("--out", type=Path, help=argparse.SUPPRESS)
    args = parser.parse_args()
    interval_s = args.interval_ms / 1e3
    if args.child:
        _child(args.child, args.frames, interval_s, args.out)
        return

    if not args.skip_link:
        print(f"== link: {args.frames} frames every {args.interval_ms:g} ms, paced to {BITRATE_BIT_S} bit/s ==")
        load = frame_bits_worst_case(8) / (interval_s * BITRATE_BIT_S)
        print(f"offered load {100 * load:.0f} % of the bus at worst-case stuffing (131-160 bits a frame)")
        baseline = sleep_baseline_p99_ms(args.frames, interval_s)
        print(f"baseline: p99 lateness of the timed sends alone {baseline:.3f} ms")
        results = [("virtual (one process)", virtual_link(args.frames, interval_s))]
        multicast, where = multicast_link(args.frames, interval_s)
        results.append((f"udp_multicast, {where}", multicast))
        for name, r in results:
            print(
                f"{name}: received {r['received']}/{args.frames}, accuracy {r['accuracy_percent']:.2f} %, "
                f"bit-exact in order {'yes' if r['bit_exact_in_order'] else 'NO'}; latency p50 {r['p50_ms']:.3f} ms, "
                f"p99 {r['p99_ms']:.3f} ms (target < {P99_TARGET_S * 1e3:g}: ratio {r['p99_ms'] / 5.0:.3f}; "
                f"{r['p99_ms'] / max(baseline, 1e-6):.1f}x the baseline), max {r['max_ms']:.3f} ms"
            )

    trajectory = reference_trajectory(args.trajectory)
    payload = encode_payload(resample(trajectory, 10), 10, GATEWAY_ADDRESS, VEHICLE)
    print(f"\n== plan delivery: reference cycle, {len(payload)} B at 10 Hz, {args.runs} seeds per condition ==")
    plan_id = 1
    for name, fault in CONDITIONS.items():
        runs = []
        for seed in range(args.runs):
            runs.append(deliver_once(payload, fault, seed, plan_id))
            plan_id += 1
        delivered = [r for r in runs if r["state"] == "delivered"]
        failed_with_reason = [r for r in runs if r["state"] == "failed" and r["reason"]]
        accounted = 100.0 * (sum(float(r["intact"]) for r in runs) + len(failed_with_reason)) / len(runs)

        def median(key: str, rows: list[dict[str, float | str]] = delivered) -> float:
            return statistics.median(float(r[key]) for r in rows) if rows else float("nan")

        print(
            f"loss {name}: delivered intact {100.0 * sum(float(r['intact']) for r in runs) / len(runs):.0f} %, "
            f"failed with a reason {len(failed_with_reason)}, accounted for {accounted:.0f} % (target 100); "
            f"time {median('time_s'):.2f} s; retransmitted {100 * median('retransmitted'):.1f} % of "
            f"{runs[0]['chunks']} chunks; frames sent {median('frames_over_minimum'):.2f}x the minimum; "
            f"bus load {100 * median('bus_load'):.0f} % of {BITRATE_BIT_S // 1000} kbit/s"
        )
        for r in runs:
            if r["state"] == "failed":
                print(f"    failed: {r['reason']}")


if __name__ == "__main__":
    main()
