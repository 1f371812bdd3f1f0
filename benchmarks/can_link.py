"""The report's link test (section 2.1.4) on python-can buses, and plan delivery under loss (issue 17).

Run: python -m benchmarks.can_link [--frames 10000] [--interval-ms 1] [--runs 5] [--trajectory FILE]

1. Link: ``--frames`` frames, one every ``--interval-ms``, paced to 250 kbit/s, over ``virtual`` (two buses
   in one process) and over ``udp_multicast`` between two processes inside a network namespace made
   with ``unshare -n`` (root; without it, the host's namespace, and the script says so). It prints the
   accuracy (every payload bit-exact and in order) and the one-way latency p50/p99, against a baseline
   measured in the same run: the p99 overshoot of the same timed 1 ms sleeps with no bus at all.
2. Plans (``benchmarks/can_link_plans.py``): the reference cycle (``scenarios/cycle_reference.json``,
   solved here unless ``--trajectory`` gives a trajectory JSON) sent at 10 Hz setpoints to a vehicle node:
   on a virtual bus with seeded faults both ways (0 %, 1 %, 5 % in Gilbert-Elliott bursts, 10 % loss),
   across a delay relay between two buses (0, 50 and 100 ms one way), ``--runs`` seeds each, and at 1 %
   loss over ``--loss-seeds`` seeds. Intact means the body the vehicle assembled is the one sent.

Targets (issues 17 and 26): 100 % accuracy without loss; p99 < 5 ms at a 1 ms interval; 100 % of plans
delivered intact, or failed with a reason, at up to 10 % loss; at 100 ms one way <= 3x the 0 ms time with
<= 10 % retransmitted; at 1 % loss the slowest of 20 seeds <= 2x the fastest. A child process that dies
ends the benchmark at once (exit 1, with its error); a missed target exits 3.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import can
import numpy as np

from benchmarks.can_link_plans import VEHICLE, run_plans
from worksite_engine import api
from worksite_engine.bridge.bus.link import CanLink, frame_bits_worst_case
from worksite_engine.bridge.bus.settings import BusSettings
from worksite_engine.bridge.frames import CanFrame
from worksite_engine.bridge.j1939 import GATEWAY_ADDRESS, frame_id
from worksite_engine.bridge.setpoints import encode_payload, resample

REPO = Path(__file__).resolve().parents[1]
SCENARIO = REPO / "scenarios" / "cycle_reference.json"
BITRATE_BIT_S = 250_000
P99_TARGET_S = 0.005
GROUP = "239.74.163.17"
LINK_ID = frame_id(6, 0xFF20, 0x10)  # a PropB test PGN outside the bridge's DBC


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
    got: list[tuple[float, bytes]] = []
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


CHILD_TIMEOUT_S = 120.0  # a link run of 10,000 frames at 1 ms takes ~12 s; ten times that is a hung child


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
        deadline_s = time.monotonic() + CHILD_TIMEOUT_S
        while not (out / "ready").exists():
            if time.monotonic() > deadline_s:
                raise SystemExit(f"the receiver was not ready after {CHILD_TIMEOUT_S:g} s")
            time.sleep(0.01)
        time.sleep(0.2)
        with CanLink(settings) as link:
            sent = send_frames(link, frames, interval_s)
        (out / "tx.json").write_text(json.dumps(sent))


def supervise(commands: dict[str, list[str]], env: dict[str, str], timeout_s: float = CHILD_TIMEOUT_S) -> None:
    """Run the children side by side; the first that fails (or the timeout) stops the others and ends this process
    with exit 1 and that child's own error, instead of leaving its partner waiting for it."""
    children = {
        name: subprocess.Popen(command, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        for name, command in commands.items()
    }
    deadline_s = time.monotonic() + timeout_s
    try:
        while any(child.poll() is None for child in children.values()):
            for name, child in children.items():
                if child.poll() not in (None, 0):
                    _, error = child.communicate()
                    raise SystemExit(f"the {name} child exited {child.returncode}: {error.strip()[-2000:]}")
            if time.monotonic() > deadline_s:
                raise SystemExit(f"the link children did not finish within {timeout_s:g} s")
            time.sleep(0.05)
        for name, child in children.items():
            if child.returncode != 0:
                raise SystemExit(
                    f"the {name} child exited {child.returncode}: {child.communicate()[1].strip()[-2000:]}"
                )
    finally:
        for child in children.values():
            if child.poll() is None:
                child.kill()
                child.wait()


def multicast_link(frames: int, interval_s: float) -> tuple[dict[str, float], str]:
    with tempfile.TemporaryDirectory() as folder:
        out = Path(folder)
        child = [sys.executable, "-m", "benchmarks.can_link", "--frames", str(frames),
                 "--interval-ms", str(interval_s * 1e3), "--out", str(out)]  # fmt: skip
        env = {**os.environ, "PYTHONPATH": str(REPO)}
        pair = [*child, "--child", "pair"]
        where = "two processes in a network namespace (unshare -n)"
        namespace = "ip link set lo up && ip route add 224.0.0.0/4 dev lo && exec " + " ".join(pair)
        done = subprocess.run(["unshare", "-n", "sh", "-c", namespace], env=env, capture_output=True, text=True)
        if done.returncode != 0 and "child exited" in done.stderr:
            raise SystemExit(done.stderr.strip())  # a child died: its error, not a fallback
        if done.returncode != 0 or not (out / "rx.json").exists():
            where = f"two processes in the host's namespace (unshare failed: {done.stderr.strip()[:120]})"
            for file in out.iterdir():
                file.unlink()
            supervise({"receiver": [*child, "--child", "rx"], "sender": [*child, "--child", "tx"]}, env)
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


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--frames", type=int, default=10_000)
    parser.add_argument("--interval-ms", type=float, default=1.0)
    parser.add_argument("--runs", type=int, default=5, help="seeds per loss condition")
    parser.add_argument("--trajectory", type=Path, default=None, help="trajectory JSON instead of solving")
    parser.add_argument("--skip-link", action="store_true")
    parser.add_argument("--loss-seeds", type=int, default=20, help="seeds of the 1 %% loss spread")
    parser.add_argument("--child", choices=("rx", "tx", "pair"), help=argparse.SUPPRESS)
    parser.add_argument("--out", type=Path, help=argparse.SUPPRESS)
    args = parser.parse_args()
    interval_s = args.interval_ms / 1e3
    if args.child == "pair":  # inside the namespace: both sides, supervised
        base = [sys.executable, "-m", "benchmarks.can_link", "--frames", str(args.frames),
                "--interval-ms", str(args.interval_ms), "--out", str(args.out)]  # fmt: skip
        supervise({"receiver": [*base, "--child", "rx"], "sender": [*base, "--child", "tx"]}, dict(os.environ))
        return
    if args.child:
        _child(args.child, args.frames, interval_s, args.out)
        return
    print(f"load average at the start: {', '.join(f'{x:.2f}' for x in os.getloadavg())} (1, 5, 15 min)")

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
    met = run_plans(payload, args.runs, args.loss_seeds)
    print(f"\nload average at the end: {', '.join(f'{x:.2f}' for x in os.getloadavg())} (1, 5, 15 min)")
    if not met:
        raise SystemExit(3)


if __name__ == "__main__":
    main()
