"""Speed and robustness of the six-stage loading-cycle solve (issue 14): cold, warm, fresh process, sweep.

Run: python -m benchmarks.cycle_solve [--runs 5] [--sweep 50] [--compile]

Prints medians over the runs, and ratios against a baseline measured in the same run
(10,000 numeric evaluations of the cycle model's dynamics):

* cold: a process that has imported the engine but solved nothing yet, solving the report's scene
  (scenarios/cycle_reference.json): NLP construction (or loading the compiled library from the solver
  cache, see worksite_engine/optimal_control/compiled_solvers.py), IPOPT and the verification replay;
* fresh process: the same process's whole wall time, interpreter start and imports included, to a
  verified solution, as the CLI pays;
* warm: the pile moved 0.3 m (alternately +x and -x) and 10 % more payload, re-solved from the
  previous solution with the built problem reused;
* sweep: seeded random site geometries (benchmarks/site_geometries.py), each solved through the
  whole solve ladder in one process, as a scheduler would: the success rate, median and worst
  solve time, and cycles per minute per core (from CPU time).

``--compile`` first fills the solver cache for the reference cycle (a few minutes, once per
machine); without it the cold figure says whether the cache held the library.

Targets (issue 14): cold <= 1.0 s, warm <= 0.2 s, sweep 100 % solved.
"""

from __future__ import annotations

import argparse
import json
import os
import random
import statistics
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from api_schemas.cycle_scenario import CycleScenario
from api_schemas.scenario import load_scenario_file
from benchmarks.site_geometries import random_cycle
from worksite_engine.optimal_control import loading_cycle
from worksite_engine.optimal_control.cycle_ladder import solve_cycle
from worksite_engine.optimal_control.cycle_scene import pile_setting
from worksite_engine.vehicle.loading_cycle_model import pile_parameter_values

SCENARIO = Path(__file__).resolve().parents[1] / "scenarios" / "cycle_reference.json"
COLD_TARGET_S, WARM_TARGET_S = 1.0, 0.2
SWEEP_SEED = 14

# Run in a child: import, then one timed solve of the reference cycle; prints JSON.
COLD_CHILD = """
import json, pathlib, sys, time
from api_schemas.scenario import load_scenario_file
from worksite_engine.optimal_control import loading_cycle
from worksite_engine.optimal_control.cycle_ladder import solve_cycle
scenario = load_scenario_file(pathlib.Path(sys.argv[1]))
wall, cpu = time.perf_counter(), time.process_time()
solution = solve_cycle(scenario)
wall, cpu = time.perf_counter() - wall, time.process_time() - cpu
problem = loading_cycle.build_cycle_problem(scenario)
print(json.dumps({"wall": wall, "cpu": cpu, "verified": solution.verified, "iterations": solution.raw.iterations,
                  "construction": solution.construction_time_s, "compiled": problem.compiled,
                  "cycle_s": solution.cycle_time_s, "message": solution.message}))
"""


def baseline_s(scenario: CycleScenario) -> float:
    built, _ = loading_cycle.cycle_problem(scenario)
    model = built.model
    x = np.zeros(model.state_count)
    x[0], x[1] = 150.0, 20.0
    machine = model.machine
    values = {"payload_kg": 0.0, "gear_direction": 1.0, "lift_pumping": 0.0, "digging": 1.0, "vehicle_moving": 1.0}
    values["linkage_coupled"] = 1.0  # as the cycle's digging stages (decision #76)
    values["gear_ratio"] = machine.driveline.turbine_to_final_drive_ratio
    values.update(pile_parameter_values(pile_setting(scenario, machine)))
    u, p = np.zeros(model.control_count), np.array([values[name] for name in model.parameter_names])
    u[0] = 50.0
    started = time.perf_counter()
    for _ in range(10_000):
        model.dynamics(x, u, p)
    return time.perf_counter() - started


def cold_in_child(env: dict[str, str]) -> tuple[dict[str, object], float]:
    """One cold solve in a fresh interpreter: its own figures, and the process's whole wall time."""
    started = time.perf_counter()
    done = subprocess.run(
        [sys.executable, "-c", COLD_CHILD, str(SCENARIO)], capture_output=True, text=True, env=env, check=True
    )
    total = time.perf_counter() - started
    return json.loads(done.stdout.strip().splitlines()[-1]), total


def timed(run: object) -> tuple[object, float, float]:
    wall, cpu = time.perf_counter(), time.process_time()
    result = run()  # type: ignore[operator]
    return result, time.perf_counter() - wall, time.process_time() - cpu


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=5)
    parser.add_argument("--sweep", type=int, default=50, help="random geometries to solve (0: none)")
    parser.add_argument("--compile", action="store_true", help="fill the solver cache for the reference first")
    args = parser.parse_args()
    scenario = load_scenario_file(SCENARIO)
    assert isinstance(scenario, CycleScenario)
    env = {**os.environ, "PYTHONPATH": str(Path(__file__).resolve().parents[1])}
    if args.compile:
        print("compiling the reference cycle's NLP into the solver cache ...", flush=True)
        cold_in_child({**env, "WORKSITE_SOLVER_CACHE": "compile"})

    baselines, cold, totals = [], [], []
    for _ in range(args.runs):
        baselines.append(baseline_s(scenario))
        figures, total = cold_in_child(env)
        assert figures["verified"], figures["message"]
        cold.append(figures)
        totals.append(total)

    solve_cycle(scenario)  # this process's own first build stays out of the warm figures
    previous, current, warm = solve_cycle(scenario), scenario, []
    for k in range(args.runs):
        shift = 0.3 if k % 2 == 0 else -0.3
        moved = current.model_copy(
            update={
                "pile": current.pile.model_copy(update={"x_m": current.pile.x_m + shift}),
                "payload_kg": scenario.payload_kg * (1.1 if k % 2 == 0 else 1.0),
            }
        )
        solution, wall, cpu = timed(lambda: solve_cycle(moved, warm_start=previous))  # noqa: B023
        assert solution.verified, solution.message  # type: ignore[attr-defined]
        warm.append((wall, cpu, solution.raw.iterations))  # type: ignore[attr-defined]
        previous, current = solution, moved

    base = statistics.median(baselines)
    cold_wall = statistics.median(float(c["wall"]) for c in cold)  # type: ignore[arg-type]
    cold_cpu = statistics.median(float(c["cpu"]) for c in cold)  # type: ignore[arg-type]
    warm_wall = statistics.median(w[0] for w in warm)
    print(f"runs: {args.runs} (medians); planned cycle {float(cold[0]['cycle_s']):.2f} s")  # type: ignore[arg-type]
    print(f"baseline (10k dynamics evaluations): {base:.3f} s")
    print(
        f"cold solve (fresh process, nothing solved yet): wall {cold_wall:.2f} s, CPU {cold_cpu:.2f} s; construction "
        f"{statistics.median(float(c['construction']) for c in cold):.2f} s, "  # type: ignore[arg-type]
        f"{statistics.median(int(c['iterations']) for c in cold):.0f} iterations, "  # type: ignore[call-overload]
        f"compiled library from the solver cache: {'yes' if cold[0]['compiled'] else 'no'}"
    )
    print(
        f"   target {COLD_TARGET_S} s: wall/target = {cold_wall / COLD_TARGET_S:.2f}; "
        f"cold/baseline = {cold_wall / base:.1f}"
    )
    print(f"fresh process to a verified solution, interpreter and imports included: {statistics.median(totals):.2f} s")
    print(
        f"warm re-solve (pile moved 0.3 m, +10 % payload): wall {warm_wall:.3f} s, CPU "
        f"{statistics.median(w[1] for w in warm):.3f} s ({statistics.median(w[2] for w in warm):.0f} iterations)"
    )
    print(
        f"   target {WARM_TARGET_S} s: wall/target = {warm_wall / WARM_TARGET_S:.2f}; "
        f"warm/cold = {warm_wall / cold_wall:.2f}"
    )
    ok = cold_wall <= COLD_TARGET_S and warm_wall <= WARM_TARGET_S
    if args.sweep:
        ok = sweep(args.sweep, base) and ok
    print("targets met" if ok else "TARGETS NOT MET")


def sweep(count: int, base: float) -> bool:
    """Solve ``count`` seeded random geometries through the ladder; print what it took."""
    rng = random.Random(SWEEP_SEED)
    walls, cpus, failures = [], [], []
    for index in range(count):
        scenario = random_cycle(rng, index)
        solution, wall, cpu = timed(lambda: solve_cycle(scenario))  # noqa: B023
        walls.append(wall)
        cpus.append(cpu)
        verified = solution.verified  # type: ignore[attr-defined]
        print(
            f"  #{index:02d} {scenario.material:11s} {scenario.pile.profile:8s} {scenario.payload_kg:5.0f} kg: "
            f"{'verified' if verified else 'FAILED'} in {wall:5.2f} s",
            flush=True,
        )
        if not verified:
            failures.append(f"#{index}: {solution.message}")  # type: ignore[attr-defined]
    solved = count - len(failures)
    per_minute = 60.0 / statistics.mean(cpus)
    print(
        f"sweep of {count} random geometries: {solved}/{count} verified ({100.0 * solved / count:.0f} %); solve wall "
        f"median {statistics.median(walls):.2f} s, worst {max(walls):.2f} s; {per_minute:.1f} cycles per minute per "
        f"core (CPU); median/baseline = {statistics.median(walls) / base:.1f}"
    )
    for failure in failures:
        print(f"  {failure}")
    return not failures


if __name__ == "__main__":
    main()
