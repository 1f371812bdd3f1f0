"""Speed of the combined six-stage loading-cycle solve: cold and warm, with real-time factors.

Run: python benchmarks/cycle_solve.py [--runs 5]

Prints medians over the runs, wall-clock and this process's CPU time (the machine is shared:
CPU time is what the solve itself costs, wall time what a caller waits), and ratios against a
baseline measured in the same run:

* cold: the problem cache cleared, so NLP construction, IPOPT and the verification replay all
  count, on the report's scene (scenarios/cycle_reference.json);
* warm: the pile moved 0.3 m (alternately +x and -x) and 10 % more payload, re-solved from the
  previous solution with the built problem reused;
* real-time factor: solve time over the planned cycle's own duration (the report: 21 s for a
  29.6 s cycle, 0.71);
* baseline: 10,000 numeric evaluations of the cycle model's dynamics.

Targets (issue 5): cold <= 3 s, warm <= 1 s.
"""

from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

import numpy as np

from api_schemas.cycle_scenario import CycleScenario
from api_schemas.scenario import load_scenario_file
from worksite_engine.optimal_control import loading_cycle
from worksite_engine.optimal_control.loading_cycle import solve_cycle

SCENARIO = Path(__file__).resolve().parents[1] / "scenarios" / "cycle_reference.json"
COLD_TARGET_S, WARM_TARGET_S = 3.0, 1.0
REPORT_SOLVE_S, REPORT_CYCLE_S = 21.0, 29.6


def baseline_s(scenario: CycleScenario) -> float:
    problem, model = loading_cycle._cycle_problem(loading_cycle._problem_key(scenario))
    x = np.zeros(model.state_count)
    x[0], x[1] = 150.0, 20.0
    machine = model.machine
    values = {"payload_kg": 0.0, "gear_direction": 1.0, "lift_pumping": 0.0, "digging": 1.0, "vehicle_moving": 1.0}
    values["linkage_coupled"] = 1.0  # as the cycle's digging stages (decision #76)
    values["gear_ratio"] = machine.driveline.turbine_to_final_drive_ratio
    u, p = np.zeros(model.control_count), np.array([values[name] for name in model.parameter_names])
    u[0] = 50.0
    started = time.perf_counter()
    for _ in range(10_000):
        model.dynamics(x, u, p)
    return time.perf_counter() - started


def timed(run: object) -> tuple[object, float, float]:
    wall, cpu = time.perf_counter(), time.process_time()
    result = run()  # type: ignore[operator]
    return result, time.perf_counter() - wall, time.process_time() - cpu


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=5)
    args = parser.parse_args()
    scenario = load_scenario_file(SCENARIO)
    assert isinstance(scenario, CycleScenario)
    solve_cycle(scenario)  # library loading and first-call costs stay out of the figures

    cold, warm, baselines = [], [], []
    for _ in range(args.runs):
        baselines.append(baseline_s(scenario))
        loading_cycle._cycle_problem.cache_clear()
        loading_cycle._phase_problem.cache_clear()
        solution, wall, cpu = timed(lambda: solve_cycle(scenario))
        assert solution.ok, solution.message  # type: ignore[attr-defined]
        cold.append((wall, cpu, solution.construction_time_s, solution.raw.iterations, solution.cycle_time_s))  # type: ignore[attr-defined]

    previous = solve_cycle(scenario)
    current = scenario
    for k in range(args.runs):
        shift = 0.3 if k % 2 == 0 else -0.3
        moved = current.model_copy(
            update={
                "pile": current.pile.model_copy(update={"x_m": current.pile.x_m + shift}),
                "payload_kg": scenario.payload_kg * (1.1 if k % 2 == 0 else 1.0),
            }
        )
        solution, wall, cpu = timed(lambda: solve_cycle(moved, warm_start=previous))  # noqa: B023
        assert solution.ok, solution.message  # type: ignore[attr-defined]
        warm.append((wall, cpu, solution.raw.iterations, solution.cycle_time_s))  # type: ignore[attr-defined]
        previous, current = solution, moved

    def med(rows: list[tuple], column: int) -> float:
        return statistics.median(row[column] for row in rows)

    base = statistics.median(baselines)
    cold_wall, cold_cpu, warm_wall, warm_cpu = med(cold, 0), med(cold, 1), med(warm, 0), med(warm, 1)
    cycle_s = med(cold, 4)
    print(f"runs: {args.runs} (medians); planned cycle {cycle_s:.2f} s")
    print(f"baseline (10k dynamics evaluations): {base:.3f} s")
    print(
        f"cold solve: wall {cold_wall:.2f} s, CPU {cold_cpu:.2f} s (construction {med(cold, 2):.2f} s wall, "
        f"{med(cold, 3):.0f} iterations); real-time factor {cold_wall / cycle_s:.2f} wall, "
        f"{cold_cpu / cycle_s:.2f} CPU (report {REPORT_SOLVE_S / REPORT_CYCLE_S:.2f})"
    )
    print(
        f"   target {COLD_TARGET_S} s: wall/target = {cold_wall / COLD_TARGET_S:.2f}, CPU/target = "
        f"{cold_cpu / COLD_TARGET_S:.2f}; cold wall/baseline = {cold_wall / base:.0f}"
    )
    print(
        f"warm re-solve (pile moved 0.3 m, +10 % payload): wall {warm_wall:.2f} s, CPU {warm_cpu:.2f} s "
        f"({med(warm, 2):.0f} iterations); real-time factor {warm_wall / cycle_s:.2f} wall"
    )
    print(
        f"   target {WARM_TARGET_S} s: wall/target = {warm_wall / WARM_TARGET_S:.2f}, CPU/target = "
        f"{warm_cpu / WARM_TARGET_S:.2f}; warm/cold = {warm_wall / cold_wall:.2f}"
    )
    ok = cold_wall <= COLD_TARGET_S and warm_wall <= WARM_TARGET_S
    print("targets met" if ok else "TARGETS NOT MET")


if __name__ == "__main__":
    main()
