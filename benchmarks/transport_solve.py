"""Speed of the V-shape transport solve: cold (construction included) and warm re-solve.

Run: python -m benchmarks.transport_solve [--runs 7] [--compile]

Prints medians over the runs and ratios against baselines measured in the same
run, so a noisy, shared machine shows up in the baseline too:

* cold: a fresh process-level problem (cache cleared), NLP construction, IPOPT
  solve and the independent verification replay, on the report's scenario;
* warm: the end point moved by 0.5 m (alternately +x and -x), re-solved from
  the previous solution with the built problem reused;
* baseline: 10,000 numeric evaluations of the model's dynamics function, a
  fixed amount of work that tracks the machine's current speed.

``--compile`` first compiles the reference problem into the solver cache
(worksite_engine/optimal_control/compiled_solvers.py), which a cold build then loads.

Targets (issue 14): cold <= 0.3 s, warm <= 0.05 s.
"""

from __future__ import annotations

import argparse
import os
import statistics
import time
from pathlib import Path

import numpy as np

from api_schemas.scenario import TransportScenario, load_scenario_file
from worksite_engine import api
from worksite_engine.optimal_control.transport import build_transport_problem, transport_problem
from worksite_engine.vehicle.control_models import transport_model
from worksite_engine.vehicle.params import load_machine

SCENARIO = Path(__file__).resolve().parents[1] / "scenarios" / "transport_reference.json"
COLD_TARGET_S, WARM_TARGET_S = 0.3, 0.05


def baseline_s() -> float:
    machine = load_machine("reference-midsize")
    model = transport_model(machine)
    x = np.array([150.0, 50.0, 0.0, 0.0, 0.0, 0.1, 0.3, 0.1])
    values = {"payload_kg": 5000.0, "gear_direction": 1.0, "lift_pumping": 1.0}
    values["gear_ratio"] = machine.driveline.turbine_to_final_drive_ratio
    u, p = np.array([50.0, 0.0, 0.0, 0.0]), np.array([values[name] for name in model.parameter_names])
    started = time.perf_counter()
    for _ in range(10_000):
        model.dynamics(x, u, p)
    return time.perf_counter() - started


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=7)
    parser.add_argument("--compile", action="store_true", help="fill the solver cache for the reference first")
    args = parser.parse_args()
    scenario = load_scenario_file(SCENARIO)
    assert isinstance(scenario, TransportScenario)
    if args.compile:
        os.environ["WORKSITE_SOLVER_CACHE"] = "compile"
        api.build_problem(scenario)
        os.environ["WORKSITE_SOLVER_CACHE"] = "use"
        transport_problem.cache_clear()
    api.solve(scenario)  # import and first-call costs (IPOPT library load) stay out of the figures
    print(f"compiled library from the solver cache: {'yes' if build_transport_problem(scenario).compiled else 'no'}")

    cold, cold_parts, warm, warm_iterations, baselines = [], [], [], [], []
    for _ in range(args.runs):
        baselines.append(baseline_s())
        transport_problem.cache_clear()
        started = time.perf_counter()
        solution = api.solve(scenario)
        cold.append(time.perf_counter() - started)
        cold_parts.append((solution.construction_time_s, solution.raw.solve_time_s))
        assert solution.ok, solution.message

    previous = api.solve(scenario)
    for k in range(args.runs):
        shift = 0.5 if k % 2 == 0 else -0.5
        end = scenario.end.model_copy(update={"x_m": scenario.end.x_m + shift})
        moved = scenario.model_copy(update={"end": end})
        started = time.perf_counter()
        solution = api.solve(moved, warm_start=previous)
        warm.append(time.perf_counter() - started)
        warm_iterations.append(solution.raw.iterations)
        assert solution.ok, solution.message
        previous = solution
        scenario = moved

    base = statistics.median(baselines)
    cold_med, warm_med = statistics.median(cold), statistics.median(warm)
    construction = statistics.median(c for c, _ in cold_parts)
    ipopt = statistics.median(s for _, s in cold_parts)
    print(f"runs: {args.runs} (medians)")
    print(f"baseline (10k dynamics evaluations): {base:.3f} s")
    print(
        f"cold solve, construction included: {cold_med:.3f} s  (construction {construction:.3f} s, IPOPT {ipopt:.3f} s)"
    )
    print(
        f"   target {COLD_TARGET_S} s: measured/target = {cold_med / COLD_TARGET_S:.2f}; "
        f"cold/baseline = {cold_med / base:.1f}"
    )
    print(f"warm re-solve (end moved 0.5 m): {warm_med:.3f} s  ({statistics.median(warm_iterations):.0f} iterations)")
    print(
        f"   target {WARM_TARGET_S} s: measured/target = {warm_med / WARM_TARGET_S:.2f}; "
        f"warm/cold = {warm_med / cold_med:.2f}"
    )
    ok = cold_med <= COLD_TARGET_S and warm_med <= WARM_TARGET_S
    print("targets met" if ok else "TARGETS NOT MET")


if __name__ == "__main__":
    main()
