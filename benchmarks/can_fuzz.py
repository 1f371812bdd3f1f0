"""Fuzz the vehicle's pure protocol with random and mutated CAN frames (issue 26, item 4).

Run: python -m benchmarks.can_fuzz [--frames 100000] [--seeds 1]

Feeds :class:`~worksite_engine.bridge.vehicle_protocol.VehicleProtocol` ``--frames`` frames per seed
(:mod:`worksite_engine.bridge.fuzz`: random frames, mutated valid ones with and without their CRC
made right, and a real gateway's traffic between them) and prints what happened. Targets: 0 crashes;
0 refusals left without a result code. Exits 1 if either is missed.
"""

from __future__ import annotations

import argparse
import sys
import time

from worksite_engine.bridge.fuzz import fuzz_vehicle
from worksite_engine.bridge.transfer_codes import ResultCode


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=100_000)
    parser.add_argument("--seeds", type=int, default=1)
    args = parser.parse_args()
    failed = False
    for seed in range(1, args.seeds + 1):
        started = time.perf_counter()
        report = fuzz_vehicle(seed, args.frames)
        elapsed_s = time.perf_counter() - started
        codes = ", ".join(
            f"{ResultCode(code).name if code in {c.value for c in ResultCode} else code}: {count:,}"
            for code, count in sorted(report.results_by_code.items())
        )
        print(
            f"seed {seed}: {report.frames:,} frames ({report.random_frames:,} random, {report.mutated_frames:,} "
            f"mutated, {report.valid_frames:,} valid) in {elapsed_s:.1f} s\n"
            f"  crashes {report.crashes}, refusals without a result code {report.unanswered_refusals}\n"
            f"  answers {report.answers:,}; results by code: {codes}\n"
            f"  plans accepted {report.plans_accepted}, setpoints acted on {report.setpoints_acted:,}, "
            f"restarts {report.restarts}"
        )
        if report.crashes or report.unanswered_refusals:
            failed = True
            print(report.first_crash, file=sys.stderr)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
