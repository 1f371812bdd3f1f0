"""Why the goals cannot be met, in a sentence a site manager can act on (decision #103).

The diagnosis relaxes the plan step by step and looks at what the relaxation cannot do:

1. Capacities only (no hours, no cost limit), with a shortfall slack on every goal: a shortfall
   left is material (a cut region holds too little) or a dump point (a fill zone's capacity, a
   truck stand's haul rate over the shift), told apart by which of them the best relaxed plan
   exhausts.
2. With the shift's hours, no cost limit: if that is infeasible the fleet's time is short. The
   elastic plan's shortfall (tonnes short priced above any cost), at the best productivity of the
   loaders that could serve the goal, gives the loader-hours missing; a bisection of the linear
   relaxation on the shift length, then whole plans tried upward from it, the shift that would do.
   Whether to add a loader or open a face: once the loaders can fill every face, another loader
   has nowhere to dig.
3. Otherwise the cost limit: the cheapest plan without it, whose dual bound no plan beats. The
   instance is the one the plan was last priced on (each face's advance block by block,
   ``advance_pricing.py``), so the figure is the final allocation's, not the first pass's.

Every figure in a sentence is finite.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from worksite_engine.scheduling.allocation_model import (
    SECONDS_PER_HOUR,
    AllocationModel,
    ModelVariant,
    build_allocation_model,
    useful_candidates,
)
from worksite_engine.scheduling.instance import PlanInstance, ProductionGoal, ShiftConstraints

SHORTFALL_TOLERANCE_T = 1e-6
SHIFT_RESOLUTION_H = 0.1
LONGEST_SHIFT_FACTOR = 4.0  # the bisection looks for a sufficient shift up to 4x the given one
# Each whole-plan try of a longer shift; see _sufficient_shift_h.
PROBE_TIME_LIMIT_S = 4.0


@dataclass(frozen=True)
class Infeasibility:
    """The constraint that stops the goals, and by how much."""

    kind: str  # "material", "fill_capacity", "truck_haul", "dump_points" (both), "hours", "cost", "unknown"
    sentence: str
    shortfall: float  # in ``unit``: tonnes, loader-hours or currency missing
    unit: str
    shortfall_t_by_goal: dict[str, float]
    sufficient_shift_h: float | None = None
    minimum_cost: float | None = None


def diagnose(instance: PlanInstance, *, time_limit_s: float) -> Infeasibility:
    shift = instance.constraints
    capacities = build_allocation_model(
        instance,
        ModelVariant(shift, with_hours=False, with_cost_limit=False, elastic_goals=True, objective="shortfall"),
    )
    outcome = capacities.lp.solve(time_limit_s=time_limit_s, mip_rel_gap=1e-6)
    if outcome.x is not None:
        short = _shortfalls(capacities, outcome.x)
        if sum(short.values()) > SHORTFALL_TOLERANCE_T:
            return _capacity_diagnosis(instance, capacities, outcome.x, short)

    if not _feasible(instance, shift, time_limit_s=time_limit_s):
        return _hours_diagnosis(instance, time_limit_s=time_limit_s)

    cheapest = build_allocation_model(instance, ModelVariant(shift, with_cost_limit=False))
    outcome = cheapest.lp.solve(time_limit_s=time_limit_s, mip_rel_gap=1e-4)
    limit = shift.max_operating_cost
    if outcome.x is not None and limit is not None:
        assert outcome.objective is not None
        bound = max(outcome.dual_bound if outcome.dual_bound is not None else limit, limit)
        return Infeasibility(
            "cost",
            f"the cycles and moves that meet the goals cost at least {bound:,.0f} {shift.currency} (the cheapest "
            f"plan found: {outcome.objective:,.0f} {shift.currency}); the limit is {limit:,.0f} {shift.currency}: "
            "raise the limit or lower the goals",
            shortfall=bound - limit,
            unit=shift.currency,
            shortfall_t_by_goal={},
            minimum_cost=bound,
        )
    return Infeasibility(
        "unknown",
        "the goals cannot all be met, and neither material, dump capacity, the shift's hours nor the cost limit "
        "alone explains it: lower the goals",
        shortfall=math.nan,
        unit="",
        shortfall_t_by_goal={},
    )


def _shortfalls(model: AllocationModel, x: np.ndarray) -> dict[str, float]:
    return {g: float(x[var]) for g, var in model.shortfall.items()}


def _feasible(instance: PlanInstance, shift: ShiftConstraints, *, time_limit_s: float, relaxed: bool = False) -> bool:
    """Whether the goals fit ``shift`` without the cost limit; a search that times out counts as no.

    ``relaxed``: whether the linear relaxation fits (when it does not, no plan does).
    """
    model = build_allocation_model(instance, ModelVariant(shift, with_cost_limit=False, objective="none"))
    integer = model.lp.integer
    model.lp.integer = [0] * len(integer)
    if model.lp.solve(time_limit_s=time_limit_s, mip_rel_gap=1.0).x is None:
        return False
    if relaxed:
        return True
    model.lp.integer = integer
    return model.lp.solve(time_limit_s=time_limit_s, mip_rel_gap=1.0).x is not None


def _exhausted(model: AllocationModel, x: np.ndarray, key: tuple) -> bool:
    """No further cycle fits the row (less slack than its smallest step)."""
    row = model.lp.rows.get(key)
    if row is None:
        return False
    return row.upper - model.lp.activity(key, x) < min(abs(c) for c in row.coefficients.values()) - 1e-9


def _region_density_kg_m3(instance: PlanInstance, region_id: str) -> float:
    faces = [f for f in instance.faces if f.region_id == region_id]
    volume = sum(f.bank_volume_m3 for f in faces)
    if volume <= 0.0:
        return sum(f.bank_density_kg_m3 for f in faces) / len(faces)
    return sum(f.bank_volume_m3 * f.bank_density_kg_m3 for f in faces) / volume


def _worst(instance: PlanInstance, short: dict[str, float]) -> tuple[ProductionGoal, str]:
    """The goal furthest short (as a share of itself), and a clause naming the others short."""
    goal_id = max(short, key=lambda g: short[g] / max(_goal(instance, g).tonnes, 1e-9))
    others = [g for g, t in short.items() if g != goal_id and t > SHORTFALL_TOLERANCE_T]
    if not others:
        return _goal(instance, goal_id), ""
    plural = len(others) > 1
    return _goal(
        instance, goal_id
    ), f"; goal{'s' if plural else ''} {', '.join(others)} also fall{'' if plural else 's'} short"


def _goal(instance: PlanInstance, goal_id: str) -> ProductionGoal:
    return next(g for g in instance.goals if g.goal_id == goal_id)


def _capacity_diagnosis(
    instance: PlanInstance, model: AllocationModel, x: np.ndarray, short: dict[str, float]
) -> Infeasibility:
    goal, also = _worst(instance, short)
    missing_t = short[goal.goal_id]
    faces = [f for f in instance.faces if f.region_id == goal.region_id]
    region_goals = [g for g in instance.goals if g.region_id == goal.region_id]
    density = _region_density_kg_m3(instance, goal.region_id)
    bank_m3 = sum(f.bank_volume_m3 for f in faces)
    asked_t = sum(g.tonnes for g in region_goals)
    region_empty = all(
        _exhausted(model, x, ("face_material", f.face_id)) or ("face_material", f.face_id) not in model.lp.rows
        for f in faces
    )
    fills = [d for d in goal.dump_ids if instance.dump(d).kind == "fill"]
    trucks = [d for d in goal.dump_ids if instance.dump(d).kind == "truck"]
    blocks = range(model.block_count)
    dumps_full = all(_exhausted(model, x, ("fill_capacity", d)) for d in fills) and all(
        all(_exhausted(model, x, ("truck_haul", d, b)) or ("truck_haul", d, b) not in model.lp.rows for b in blocks)
        for d in trucks
    )
    by_goal = dict(short)
    if region_empty or not dumps_full:
        return Infeasibility(
            "material",
            f"cut region {goal.region_id} holds {bank_m3:,.0f} m³ bank ({bank_m3 * density / 1000.0:,.0f} t); "
            f"the goals ask {asked_t * 1000.0 / density:,.0f} m³ ({asked_t:,.0f} t), and goal {goal.goal_id} "
            f"falls {missing_t:,.0f} t short{also}: lower the goal or open more of the region",
            shortfall=missing_t,
            unit="t",
            shortfall_t_by_goal=by_goal,
        )
    hours = instance.constraints.shift_length_h
    if fills and not trucks:
        capacity = sum(instance.dump(d).capacity_bank_m3 or 0.0 for d in fills)
        return Infeasibility(
            "fill_capacity",
            f"fill zone{'s' if len(fills) > 1 else ''} {', '.join(fills)} take{'' if len(fills) > 1 else 's'} "
            f"{capacity:,.0f} m³ bank; goal {goal.goal_id} needs {goal.tonnes * 1000.0 / density:,.0f} m³ there "
            f"and falls {missing_t:,.0f} t short{also}: lower the goal or add a dump point to it",
            shortfall=missing_t,
            unit="t",
            shortfall_t_by_goal=by_goal,
        )
    rate = sum(instance.dump(d).haul_rate_t_per_h or 0.0 for d in trucks)
    if fills:
        capacity = sum(instance.dump(d).capacity_bank_m3 or 0.0 for d in fills)
        return Infeasibility(
            "dump_points",
            f"goal {goal.goal_id}'s dump points are full: fill zone{'s' if len(fills) > 1 else ''} "
            f"{', '.join(fills)} take{'' if len(fills) > 1 else 's'} {capacity:,.0f} m³ bank and the trucks at "
            f"{', '.join(trucks)} haul {rate:,.0f} t/h ({rate * hours:,.0f} t over the {hours:g} h shift); the goal "
            f"needs {goal.tonnes:,.0f} t and falls {missing_t:,.0f} t short{also}: add trucks or a dump point, or "
            "lower the goal",
            shortfall=missing_t,
            unit="t",
            shortfall_t_by_goal=by_goal,
        )
    # The trucks must also haul the tonnes short over the shift: finite even when this goal got no
    # haul at all in the relaxation (another goal took it, or the stands have no trucks).
    needed_rate = rate + missing_t / hours
    # More trucks help only up to what the loaders can load: past that, name the loaders' limit too (#814).
    loaders_t = loaders_limit_t(instance, goal, hours)
    action = f"add trucks (about {needed_rate:,.0f} t/h would do) or lower the goal"
    if loaders_t < goal.tonnes - SHORTFALL_TOLERANCE_T:
        action = (
            f"the loaders could load at most about {loaders_t:,.0f} t in the {hours:g} h shift even with trucks "
            f"enough, so add trucks (about {needed_rate:,.0f} t/h) and a loader or a longer shift, or lower the goal"
        )
    return Infeasibility(
        "truck_haul",
        f"the trucks at {', '.join(goal.dump_ids)} haul {rate:,.0f} t/h, {rate * hours:,.0f} t over the {hours:g} h "
        f"shift; goal {goal.goal_id} needs {goal.tonnes:,.0f} t and falls {missing_t:,.0f} t short{also}: {action}",
        shortfall=missing_t,
        unit="t",
        shortfall_t_by_goal=by_goal,
    )


def _vehicle_rates_t_per_h(instance: PlanInstance, goal: ProductionGoal, *, fastest: bool) -> list[float]:
    """Each loader's best rate into the goal's dump points, high first: at its candidates' figures, or with
    ``fastest`` at each candidate's quickest cycle along its face's advance (an upper bound)."""
    region_of = {f.face_id: f.region_id for f in instance.faces}
    rates = []
    for v in instance.vehicles:
        own = []
        for c in useful_candidates(instance, v):
            if region_of[c.face_id] != goal.region_id or c.dump_id not in goal.dump_ids:
                continue
            table = instance.advance_tables.get(c.candidate_id)
            time_s = min((c.cycle_time_s, *table.cycle_time_s)) if fastest and table else c.cycle_time_s
            if time_s > 0.0:
                own.append(c.payload_kg / 1000.0 / (time_s / SECONDS_PER_HOUR))
        if own:
            rates.append(max(own))
    return sorted(rates, reverse=True)


def _best_rate_t_per_h(instance: PlanInstance, goal: ProductionGoal) -> float:
    return max(_vehicle_rates_t_per_h(instance, goal, fastest=False), default=0.0)


def loaders_limit_t(instance: PlanInstance, goal: ProductionGoal, hours: float) -> float:
    """The most the loaders could load into the goal's dump points in ``hours``, trucks never short: each
    at its quickest cycle without a pause, one loader per face of the goal's region (an upper bound)."""
    faces = sum(1 for f in instance.faces if f.region_id == goal.region_id)
    return hours * sum(_vehicle_rates_t_per_h(instance, goal, fastest=True)[:faces])


def _hours_diagnosis(instance: PlanInstance, *, time_limit_s: float) -> Infeasibility:
    shift = instance.constraints
    elastic = build_allocation_model(
        instance, ModelVariant(shift, with_cost_limit=False, elastic_goals=True, objective="penalized")
    )
    outcome = elastic.lp.solve(time_limit_s=time_limit_s, mip_rel_gap=1e-2)
    short = _shortfalls(elastic, outcome.x) if outcome.x is not None else {}
    loader_h = sum(
        t / rate
        for g, t in short.items()
        if t > SHORTFALL_TOLERANCE_T and (rate := _best_rate_t_per_h(instance, _goal(instance, g))) > 0.0
    )
    sufficient, bound = _sufficient_shift_h(instance, time_limit_s=time_limit_s)
    if sufficient is None:
        extend = f"no shift up to {LONGEST_SHIFT_FACTOR * shift.shift_length_h:g} h would do"
    elif bound is not None and sufficient - bound > SHIFT_RESOLUTION_H + 1e-9:
        extend = f"extend the shift to {sufficient:.1f} h (no plan fits in less than {bound:.1f} h)"
    else:
        extend = f"extend the shift to {sufficient:.1f} h"
    action = "add a loader"
    also = ""
    if short and outcome.x is not None:
        goal, also = _worst(instance, short)
        # One loader per face: once there are as many loaders as faces they can dig, another
        # loader has nowhere to dig, whatever the plan.
        working = [v for v in instance.vehicles if useful_candidates(instance, v)]
        faces = {c.face_id for v in working for c in useful_candidates(instance, v)}
        faces_full = len(working) >= len(faces)
        trucks_full = all(
            _exhausted(elastic, outcome.x, ("truck_haul", d, b))
            for d in goal.dump_ids
            if instance.dump(d).kind == "truck"
            for b in range(shift.block_count)
        ) and any(instance.dump(d).kind == "truck" for d in goal.dump_ids)
        if trucks_full:
            action = f"add trucks at {', '.join(goal.dump_ids)}"
        elif faces_full:
            action = (
                f"open another face in cut region {goal.region_id} (each face takes one loader at a time, and "
                f"the {len(working)} loaders can already fill all {len(faces)} faces)"
            )
        also = f" (goal {goal.goal_id} falls {short[goal.goal_id]:,.0f} t short{also})"
    return Infeasibility(
        "hours",
        f"the goals need about {loader_h:,.{1 if loader_h >= 1.0 else 2}f} loader-hours beyond the "
        f"{shift.shift_length_h:g} h shift{also}: "
        f"{action}, or {extend}",
        shortfall=loader_h,
        unit="loader-h",
        shortfall_t_by_goal=short,
        sufficient_shift_h=sufficient,
    )


def _sufficient_shift_h(instance: PlanInstance, *, time_limit_s: float) -> tuple[float | None, float | None]:
    """A shift (to 0.1 h, blocks as long as the plan's) in which the goals fit without the cost limit,
    and the shortest in which even the linear relaxation fits (no plan fits in less).

    The relaxation is bisected first: it is quick, and a lower bound. Whole plans are then tried
    upward from it, 0.1 h at a time and then doubling the step. Near the bound a search for a
    whole plan can time out; that counts as "does not fit", so the shift named is always one a
    plan was found for, if perhaps a little longer than the shortest.
    """
    base = instance.constraints
    longest = LONGEST_SHIFT_FACTOR * base.shift_length_h

    def relaxed_fits(hours: float) -> bool:
        return _feasible(instance, replace(base, shift_length_h=hours), time_limit_s=time_limit_s, relaxed=True)

    low, high = base.shift_length_h, min(base.shift_length_h * 2.0, longest)
    while not relaxed_fits(high):
        if high >= longest - 1e-9:
            return None, None
        low, high = high, min(high * 2.0, longest)
    while high - low > SHIFT_RESOLUTION_H / 2.0:
        middle = 0.5 * (low + high)
        if relaxed_fits(middle):
            high = middle
        else:
            low = middle
    bound = high
    first = math.ceil(bound / SHIFT_RESOLUTION_H - 1e-9) * SHIFT_RESOLUTION_H
    steps = [0.1, 0.2, 0.3, 0.4, 0.5]
    while steps[-1] < longest:
        steps.append(steps[-1] * 2.0)
    limit_s = min(time_limit_s, PROBE_TIME_LIMIT_S)
    for hours in [first, *(round(first + step, 1) for step in steps)]:
        if hours > longest + 1e-9:
            break
        if _feasible(instance, replace(base, shift_length_h=hours), time_limit_s=limit_s):
            return hours, bound
    return None, bound
