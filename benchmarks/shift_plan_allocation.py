"""Speed and quality of the shift plan's allocation (MILP) and sequencing on a generated site.

Run: python -m benchmarks.shift_plan_allocation [--runs 3] [--seed 15]

The site is ``benchmarks/generated_site.py``'s: 6 faces on 3 cut regions, 3 dump points (two
truck stands, a fill zone), 10 loaders of 2 models, a 10 h shift in 1 h blocks, goals totalling
80 % of what the fleet can move on that site. Its candidate figures (cycle times 25-40 s, fuel
50-90 g, payloads 3-5 t), rates and travel times are SYNTHETIC, not optimizer solves.

Prints medians over the runs and ratios against a baseline measured in the same run, so a noisy,
shared machine shows up in the baseline too:

* plan: ``allocate`` (the program's construction and HiGHS to a 1 % gap) plus ``sequence``;
* baseline: the same program's linear relaxation solved by HiGHS, a fixed amount of work.

Targets (issue 15): plan <= 10 s, MILP gap <= 1 %.
"""

from __future__ import annotations

import argparse
import statistics
import time
from dataclasses import replace

from benchmarks.generated_site import fleet_capacity_t, generated_site
from worksite_engine.scheduling.allocation import REQUIRED_GAP, allocate
from worksite_engine.scheduling.allocation_model import ModelVariant, build_allocation_model
from worksite_engine.scheduling.binding import describe_binding
from worksite_engine.scheduling.instance import PlanInstance
from worksite_engine.scheduling.sequencing import lay_out

PLAN_TARGET_S = 10.0


def baseline_s(instance: PlanInstance) -> float:
    model = build_allocation_model(instance, ModelVariant(instance.constraints))
    model.lp.integer = [0] * len(model.lp.integer)
    started = time.perf_counter()
    outcome = model.lp.solve(time_limit_s=60.0, mip_rel_gap=REQUIRED_GAP)
    assert outcome.status == 0, outcome.message
    return time.perf_counter() - started


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=3)
    parser.add_argument("--seed", type=int, default=15)
    args = parser.parse_args()
    instance = generated_site(seed=args.seed)
    print("site: SYNTHETIC figures (benchmarks/generated_site.py)")
    print(
        f"   {len(instance.faces)} faces, {len(instance.dumps)} dump points, {len(instance.vehicles)} loaders, "
        f"{len(instance.candidates)} candidates, {instance.constraints.shift_length_h:g} h shift in "
        f"{instance.constraints.block_count} blocks"
    )
    goals_t = sum(g.tonnes for g in instance.goals)
    print(
        f"   goals {goals_t:,.0f} t = {goals_t / fleet_capacity_t(instance):.0%} of the fleet's capacity on this site"
    )

    plan, allocation_only, sequencing_only, baselines, gaps = [], [], [], [], []
    statuses: list[str] = []
    allocation = None
    for _ in range(args.runs):
        baselines.append(baseline_s(instance))
        started = time.perf_counter()
        allocation = allocate(instance)
        allocated = time.perf_counter()
        statuses.append(allocation.status)
        gaps.append(allocation.mip_gap if allocation.mip_gap is not None else float("inf"))
        assert allocation.status in ("optimal", "gap_not_reached"), allocation.message
        # A plan stopped above 1 % by the time limit is still sequenced and timed; the gap target says it missed.
        # Laid out, not refused: one allocation is not priced for its trucks' waits (the plan's passes are).
        timelines = lay_out(instance, replace(allocation, status="optimal")).timelines
        done = time.perf_counter()
        plan.append(done - started)
        allocation_only.append(allocated - started)
        sequencing_only.append(done - allocated)
    assert allocation is not None and allocation.mip_gap is not None

    base, plan_med = statistics.median(baselines), statistics.median(plan)
    print(f"runs: {args.runs} (medians)")
    print(f"baseline (the program's LP relaxation, HiGHS): {base:.3f} s")
    print(
        f"plan (allocation + sequencing): {plan_med:.2f} s  (allocation {statistics.median(allocation_only):.2f} s, "
        f"sequencing {statistics.median(sequencing_only):.3f} s)"
    )
    print(
        f"   target {PLAN_TARGET_S:g} s: measured/target = {plan_med / PLAN_TARGET_S:.2f}; "
        f"plan/baseline = {plan_med / base:.1f}"
    )
    print(f"MILP gap: {max(gaps):.2%} at worst (target {REQUIRED_GAP:.0%}); status {', '.join(sorted(set(statuses)))}")
    currency = allocation.currency
    print(
        f"cost {allocation.cost:,.0f} {currency} (cycles {allocation.cycle_cost:,.0f}, move reserve "
        f"{allocation.move_reserve_cost:,.0f}; bound {allocation.dual_bound:,.0f}), fuel {allocation.fuel_l:,.0f} L, "
        f"CO2 {allocation.co2_kg:,.0f} kg, {allocation.cycle_hours:.1f} loader-hours of cycles"
    )
    assert allocation.production_t is not None
    for goal in instance.goals:
        print(f"   goal {goal.goal_id}: {allocation.production_t[goal.goal_id]:,.0f} t of {goal.tonnes:,.0f} t")
    moves = sum(len([e for e in t.events if e.kind == "move"]) for t in timelines)
    print(f"timelines: {sum(len(t.cycles()) for t in timelines):,} cycles, {moves} moves")
    print("binding:")
    for line in describe_binding(allocation.binding).splitlines():
        print(f"   {line}")
    ok = plan_med <= PLAN_TARGET_S and max(gaps) <= REQUIRED_GAP + 1e-12
    print("targets met" if ok else "TARGETS NOT MET")


if __name__ == "__main__":
    main()
