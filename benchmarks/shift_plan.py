"""The whole shift plan on a generated site, every cycle from real optimizer solves (issue 15).

Run: python -m benchmarks.shift_plan [--runs 3] [--workers 2]

The site (benchmarks/planning_site.py): 3 spoil mounds (3 cut regions) with 2 faces each, 3 truck
stands, 10 loaders of 2 models, a 10 h shift, goals totalling 80 % of what the fleet can move there
(one loader per face at a time, each face's best loader at its best solved rate). Prints:

* the candidate-cost build: every candidate solved from an empty store (parallel on ``--workers``);
* allocation plus sequencing with the costs built: the median over ``--runs`` (target <= 10 s);
* the MILP's optimality gap (target <= 1 %);
* simulated production against planned (target >= 97 %);
* the plan's cost and fuel as ratios to each baseline dispatcher in the same simulation (target < 1).

Same-run baseline: 10,000 evaluations of the cycle model's dynamics (as the cycle benchmark), so the
times can be compared across machines and loads.
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

from api_schemas.scenario import load_scenario_file
from benchmarks.cycle_solve import SCENARIO as REFERENCE_CYCLE
from benchmarks.cycle_solve import baseline_s as cycle_baseline_s
from benchmarks.planning_site import SHIFT_H, planning_request, planning_site, with_goals_at
from worksite_engine import api
from worksite_engine.scheduling.cycle_costs import DirectoryCycleCostStore

ALLOCATION_TARGET_S, GAP_TARGET, PRODUCTION_TARGET = 10.0, 0.01, 0.97


def baseline_s() -> float:
    """10,000 numeric evaluations of the reference cycle model's dynamics (the cycle benchmark's baseline)."""
    return cycle_baseline_s(load_scenario_file(REFERENCE_CYCLE))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=3)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--cache", type=Path, default=None, help="keep the solved cycles here (default: a temp folder)")
    args = parser.parse_args()
    site = planning_site()
    terrain, design = site.terrain(), site.design()
    base = baseline_s()
    with tempfile.TemporaryDirectory() as folder:
        store = DirectoryCycleCostStore(args.cache or Path(folder))
        started = time.perf_counter()
        with ProcessPoolExecutor(max_workers=args.workers) as executor:
            first = api.plan(planning_request(goal_t=1.0), terrain, design, None, store, executor=executor)
        build_s = time.perf_counter() - started
        request = with_goals_at(first, 0.8)
        runs = [api.plan(request, terrain, design, None, store) for _ in range(args.runs)]
    plan = runs[-1]
    left_out = [c for c in first.candidates if c.status == "left_out"]
    solves = sum(len(c.cost_keys) for c in first.candidates) + len(first.interpolation_check["points"])
    print(
        f"site: 3 cut regions, {len(first.faces)} faces, {len(first.dumps)} truck stands, "
        f"10 loaders (2 models), {SHIFT_H:g} h shift"
    )
    print(f"baseline (10,000 cycle-model dynamics evaluations): {base:.3f} s")
    print(
        f"candidate costs: {build_s:.1f} s for {len(first.candidates)} candidates ({solves} verified solves, "
        f"{args.workers} workers; {len(left_out)} left out), {build_s / base:.0f} x baseline"
    )
    for candidate in left_out:
        print(f"  left out {candidate.candidate_id}: {candidate.reason}")
    check = first.interpolation_check
    print(
        f"interpolation along the face advance vs direct solves at {len(check['points'])} held-out points: "
        f"max time error {100 * (check['max_time_error'] or 0):.2f} %, max fuel error "
        f"{100 * (check['max_fuel_error'] or 0):.2f} % (limit 3 %)"
    )
    worst = sorted(check["points"], key=lambda r: -max(r["time_error"], r["fuel_error"]))[:3]
    for row in worst:
        print(
            f"  {row['candidate_id']} at {row['removed_bank_m3']:,.0f} m3: time {row['direct_cycle_time_s']:.2f} s "
            f"direct, {row['interpolated_cycle_time_s']:.2f} s interpolated; fuel {row['direct_fuel_g']:.1f} g "
            f"direct, {row['interpolated_fuel_g']:.1f} g interpolated"
        )
    plan_times = [r.timings_s.get("allocation_s", 0.0) + r.timings_s.get("sequencing_s", 0.0) for r in runs]
    median = statistics.median(plan_times)
    verdict = "met" if median <= ALLOCATION_TARGET_S else "MISSED"
    print(
        f"allocation + sequencing (costs built): median {median:.2f} s over {len(runs)} runs, "
        f"{median / base:.0f} x baseline, target {ALLOCATION_TARGET_S:g} s: {verdict}"
    )
    print(f"plan: {plan.status}: {plan.message}")
    gap = plan.allocation.get("mip_gap")
    print(f"MILP gap: {100 * (gap or 0):.2f} % (target {100 * GAP_TARGET:g} %)")
    simulated = {p.policy: p for p in plan.simulation}
    if plan.totals is None or "plan" not in simulated:
        return
    ratio = simulated["plan"].tonnes / plan.totals.tonnes
    print(
        f"simulated production: {simulated['plan'].tonnes:,.0f} t of {plan.totals.tonnes:,.0f} t planned "
        f"({100 * ratio:.1f} %, target {100 * PRODUCTION_TARGET:g} %)"
    )
    ours = simulated["plan"]
    print(f"{'policy':<18}{'tonnes':>10}{'cost':>10}{'fuel L':>9}{'cost ratio':>12}{'fuel ratio':>12}")
    for name, outcome in simulated.items():
        print(
            f"{name:<18}{outcome.tonnes:>10,.0f}{outcome.cost:>10,.0f}{outcome.fuel_l:>9,.0f}"
            f"{ours.cost / outcome.cost:>12.3f}{ours.fuel_l / outcome.fuel_l:>12.3f}"
        )


if __name__ == "__main__":
    main()
