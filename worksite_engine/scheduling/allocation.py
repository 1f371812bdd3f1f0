"""Allocation: how many cycles of which candidate each vehicle runs in each block of the shift.

``allocate(instance)`` builds the program of ``allocation_model.py``, solves it with HiGHS to a
relative gap of 1 % at most, and returns an :class:`Allocation` that says what it is: optimal
(within the gap), infeasible (with the diagnosis's sentence, ``infeasibility.py``), or failed.
The money is ``cycle_cost`` per cycle plus the conservative move reserve per arrival (#100): the
plan's work. The plan document adds paid waiting (``shift_money.py``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from worksite_engine.scheduling.allocation_model import (
    SECONDS_PER_HOUR,
    AllocationModel,
    ModelVariant,
    build_allocation_model,
)
from worksite_engine.scheduling.binding import BindingConstraint, find_binding
from worksite_engine.scheduling.infeasibility import Infeasibility, diagnose
from worksite_engine.scheduling.instance import DIESEL_CO2_KG_PER_L, DIESEL_DENSITY_KG_PER_L, PlanInstance
from worksite_engine.scheduling.linear_rows import MilpOutcome
from worksite_engine.scheduling.plan_checks import check_plan_input

REQUIRED_GAP = 0.01  # the issue asks for a plan within 1 % of the optimum


@dataclass(frozen=True)
class AllocationOptions:
    mip_rel_gap: float = REQUIRED_GAP
    time_limit_s: float = 8.0

    def __post_init__(self) -> None:
        if not 0.0 <= self.mip_rel_gap <= REQUIRED_GAP:
            raise ValueError(
                f"mip_rel_gap {self.mip_rel_gap} is outside 0..{REQUIRED_GAP}: the plan must be within 1 %"
            )


@dataclass(frozen=True)
class Allocation:
    """The allocation's answer. ``ok`` only when the counts are a plan within the required gap."""

    status: str  # "optimal" (within the gap), "gap_not_reached", "infeasible", "failed"
    message: str
    currency: str
    # (vehicle_id, candidate_id, block) -> cycles; only counts above zero.
    cycle_counts: dict[tuple[str, str, int], int]
    # (vehicle_id, block) -> the face the vehicle stands at (where it arrives at the block's start).
    stands: dict[tuple[str, int], str]
    cost: float | None = None  # cycles and move reserves (work; paid waiting is not priced), currency
    cycle_cost: float | None = None
    move_reserve_cost: float | None = None  # an upper bound on the moves' cost (#100)
    fuel_l: float | None = None  # cycles only: a move has no fuel figure
    co2_kg: float | None = None
    cycle_hours: float | None = None
    production_t: dict[str, float] | None = None  # per goal
    binding: tuple[BindingConstraint, ...] = ()
    mip_gap: float | None = None
    dual_bound: float | None = None  # no plan costs less than this, currency
    solve_time_s: float = 0.0
    infeasibility: Infeasibility | None = None

    @property
    def ok(self) -> bool:
        return self.status == "optimal"


def allocate(instance: PlanInstance, options: AllocationOptions | None = None) -> Allocation:
    """Cheapest cycle counts meeting every goal and constraint of ``instance`` (see the module docstring)."""
    options = options or AllocationOptions()
    check_plan_input(instance)
    currency = instance.constraints.currency
    model = build_allocation_model(instance, ModelVariant(instance.constraints))
    outcome = model.lp.solve(time_limit_s=options.time_limit_s, mip_rel_gap=options.mip_rel_gap)
    if outcome.status == 2:
        found = diagnose(instance, time_limit_s=options.time_limit_s)
        return Allocation(
            "infeasible", found.sentence, currency, {}, {}, infeasibility=found, solve_time_s=outcome.solve_time_s
        )
    if outcome.x is None:
        return Allocation(
            "failed",
            f"HiGHS found no plan within {options.time_limit_s:g} s ({outcome.message}): "
            "allow more time or split the shift into fewer blocks",
            currency,
            {},
            {},
            solve_time_s=outcome.solve_time_s,
        )
    return _read_plan(instance, model, outcome.x, outcome, options)


def _read_plan(
    instance: PlanInstance, model: AllocationModel, x: np.ndarray, outcome: MilpOutcome, options: AllocationOptions
) -> Allocation:
    by_id = {c.candidate_id: c for c in instance.candidates}
    counts = {k: int(x[var]) for k, var in model.n.items() if x[var] > 0.5}
    stands = {(v, b): f for (v, f, b), var in model.y.items() if x[var] > 0.5}
    stands = _trim_stands(stands, counts)
    cycles_money = sum(model.cycle_cost[key] * k for key, k in counts.items())
    moves_money = sum(model.move_cost[v, f] for (v, f, b), var in model.s.items() if x[var] > 0.5)
    figures = {(c, b): instance.figures_in_block(by_id[c], b) for (_, c, b) in counts}
    fuel_l = sum(figures[c, b][1] / 1000.0 / DIESEL_DENSITY_KG_PER_L * k for (_, c, b), k in counts.items())
    hours = sum(figures[c, b][0] * k for (_, c, b), k in counts.items()) / SECONDS_PER_HOUR
    production = {g.goal_id: model.lp.activity(("goal", g.goal_id), x) for g in instance.goals}
    gap = outcome.mip_gap if outcome.mip_gap is not None else 0.0
    within = gap <= options.mip_rel_gap + 1e-9
    if within:
        status = "optimal"
        message = f"plan within {gap:.2%} of the cheapest (HiGHS, {outcome.solve_time_s:.2f} s)"
    else:
        status = "gap_not_reached"
        message = (
            f"after {options.time_limit_s:g} s the best plan is {gap:.1%} from the bound, more than the "
            f"{options.mip_rel_gap:.0%} required: allow more time"
        )
    return Allocation(
        status=status,
        message=message,
        currency=instance.constraints.currency,
        cycle_counts=counts,
        stands=stands,
        cost=cycles_money + moves_money,
        cycle_cost=cycles_money,
        move_reserve_cost=moves_money,
        fuel_l=fuel_l,
        co2_kg=fuel_l * DIESEL_CO2_KG_PER_L,
        cycle_hours=hours,
        production_t=production,
        binding=find_binding(instance, model, x),
        mip_gap=gap,
        dual_bound=outcome.dual_bound,
        solve_time_s=outcome.solve_time_s,
    )


def _trim_stands(
    stands: dict[tuple[str, int], str], counts: dict[tuple[str, str, int], int]
) -> dict[tuple[str, int], str]:
    """Drop stands after a vehicle's last cycle: a move there would take time and do nothing."""
    last_work: dict[str, int] = {}
    for v, _, b in counts:
        last_work[v] = max(last_work.get(v, -1), b)
    return {(v, b): f for (v, b), f in stands.items() if b <= last_work.get(v, -math.inf)}
