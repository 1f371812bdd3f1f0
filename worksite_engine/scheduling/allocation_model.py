"""The allocation's mixed-integer program: cycle counts per vehicle, candidate and block (decisions #99-#101).

Variables
    n[v, c, b]  integer cycles vehicle v runs of candidate c (its machine model's) in block b
    y[v, f, b]  binary: v stands at face f in block b (it may dig there; at most one face a block)
    s[v, f, b]  binary: v arrives at f in block b (it stood elsewhere, or nowhere, in block b - 1)
    u[g]        tonnes goal g falls short (only in the elastic variant the diagnosis solves)

A cycle's time and money in a block are the instance's figures for that block
(``PlanInstance.figures_in_block``): the face's advance there, once an earlier pass has placed it.

The objective prices work: each cycle's hours and fuel, each arrival's move reserve. Paid waiting
(a vehicle between its blocks, up to its release) is in the plan's money (``shift_money.py``) but not
here: pricing it (paid-through-block variables) weakens the relaxation so far that the generated
site of 10 loaders and 6 faces over 3 h ended 14.7 % from its bound after 8 s, not within 1 %
(decision #744).

A move is charged where the vehicle arrives, at the start of the block, for the longest travel
into that face from anywhere the vehicle could come from (``reserve_s``): the allocation does not
know the origin without pairwise transition variables, and the reserve bounds every origin, so
the sequencing's real move always fits (#100).

The same builder gives the variants the infeasibility diagnosis needs: without hours (capacities
only), without the cost limit, with shortfall slacks, with another shift length.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from worksite_engine.scheduling.instance import (
    CandidateCycle,
    PlanInputError,
    PlanInstance,
    ShiftConstraints,
    Vehicle,
    cycle_cost_of,
)
from worksite_engine.scheduling.linear_rows import LinearModel

SECONDS_PER_HOUR = 3600.0


@dataclass(frozen=True)
class ModelVariant:
    """Which program to build: the plan itself, or one of the diagnosis's relaxations."""

    constraints: ShiftConstraints
    with_hours: bool = True  # vehicle hours, stands, one loader per face; off: only capacities count
    with_cost_limit: bool = True
    elastic_goals: bool = False  # shortfall slacks u[g] on the goals
    # "cost"; "shortfall" (tonnes short only); "penalized" (tonnes short, then cost: each tonne
    # short is priced above any plan's cost per tonne, so the elastic plan does not waste time on
    # moves it need not make); "none" (feasibility only).
    objective: str = "cost"


@dataclass
class AllocationModel:
    """The built program and where each of its variables sits."""

    lp: LinearModel
    variant: ModelVariant
    n: dict[tuple[str, str, int], int] = field(default_factory=dict)
    y: dict[tuple[str, str, int], int] = field(default_factory=dict)
    s: dict[tuple[str, str, int], int] = field(default_factory=dict)
    shortfall: dict[str, int] = field(default_factory=dict)
    reserve_s: dict[tuple[str, str], float] = field(default_factory=dict)
    # (vehicle, candidate, block) -> one cycle's time s and money, at the face's advance in that block
    cycle_time_s: dict[tuple[str, str, int], float] = field(default_factory=dict)
    cycle_cost: dict[tuple[str, str, int], float] = field(default_factory=dict)
    move_cost: dict[tuple[str, str], float] = field(default_factory=dict)  # (vehicle, face) -> money per arrival

    @property
    def block_count(self) -> int:
        return self.variant.constraints.block_count


def useful_candidates(instance: PlanInstance, vehicle: Vehicle) -> tuple[CandidateCycle, ...]:
    """The vehicle's candidates that count towards some goal; any other cycle only costs money."""
    region_of = {f.face_id: f.region_id for f in instance.faces}
    serving = {(g.region_id, d) for g in instance.goals for d in g.dump_ids}
    return tuple(c for c in instance.candidates_for(vehicle) if (region_of[c.face_id], c.dump_id) in serving)


def move_reserve_s(instance: PlanInstance, vehicle: Vehicle, face_ids: list[str]) -> dict[str, float]:
    """Longest travel into each face from the vehicle's start or any other face it could stand at."""
    reserve: dict[str, float] = {}
    missing: list[str] = []
    for face_id in face_ids:
        longest = 0.0
        for origin in [vehicle.vehicle_id, *face_ids]:
            if origin == face_id:
                continue
            travel = instance.travel_time_s.get((origin, face_id))
            if travel is None:
                missing.append(f"{origin} -> {face_id}")
            elif travel < 0.0 or not math.isfinite(travel):
                raise PlanInputError(f"travel time {origin} -> {face_id} is {travel} s: give a time of zero or more")
            else:
                longest = max(longest, travel)
        reserve[face_id] = longest
    if missing:
        raise PlanInputError(
            f"vehicle {vehicle.vehicle_id} may move {', '.join(missing)}, but the plan has no travel time for "
            f"{'that move' if len(missing) == 1 else 'those moves'}: add them to travel_time_s"
        )
    return reserve


def build_allocation_model(instance: PlanInstance, variant: ModelVariant) -> AllocationModel:
    shift = variant.constraints
    model = AllocationModel(lp=LinearModel(), variant=variant)
    lp = model.lp
    priced = variant.objective in ("cost", "penalized")
    blocks = range(shift.block_count)
    face_of = {f.face_id: f for f in instance.faces}

    for vehicle in instance.vehicles:
        candidates = useful_candidates(instance, vehicle)
        faces = sorted({c.face_id for c in candidates})
        rate_per_s = (vehicle.machine_rate_per_h + vehicle.operator_rate_per_h) / SECONDS_PER_HOUR
        reserve = move_reserve_s(instance, vehicle, faces) if variant.with_hours else {}
        for b in blocks:
            block_s = shift.block_hours(b) * SECONDS_PER_HOUR
            for c in candidates:
                time_s, fuel_g = instance.figures_in_block(c, b)
                key = (vehicle.vehicle_id, c.candidate_id, b)
                model.cycle_time_s[key] = time_s
                model.cycle_cost[key] = cycle_cost_of(time_s, fuel_g, vehicle, shift)
                most = math.floor(block_s / time_s) if variant.with_hours else math.inf
                model.n[key] = lp.add_variable(0.0, most, True, model.cycle_cost[key] if priced else 0.0)
            if not variant.with_hours:
                continue
            for face_id in faces:
                model.reserve_s[vehicle.vehicle_id, face_id] = reserve[face_id]
                model.move_cost[vehicle.vehicle_id, face_id] = reserve[face_id] * rate_per_s
                model.y[vehicle.vehicle_id, face_id, b] = lp.add_variable(0.0, 1.0, True, 0.0)
                arrival_price = model.move_cost[vehicle.vehicle_id, face_id] if priced else 0.0
                model.s[vehicle.vehicle_id, face_id, b] = lp.add_variable(0.0, 1.0, True, arrival_price)

    if variant.elastic_goals:
        weights = {"shortfall": 1.0, "penalized": _shortfall_price_per_t(instance, model)}
        for goal in instance.goals:
            weight = weights.get(variant.objective, 0.0)
            model.shortfall[goal.goal_id] = lp.add_variable(0.0, math.inf, False, weight)

    _add_goal_rows(instance, model)
    _add_capacity_rows(instance, model, face_of)
    if variant.with_hours:
        _add_hours_rows(instance, model)
    if variant.with_cost_limit and shift.max_operating_cost is not None:
        spend = {model.n[k]: model.cycle_cost[k] for k in model.n}
        spend.update({model.s[k]: model.move_cost[k[0], k[1]] for k in model.s})
        lp.add_row(("cost_limit",), spend, -math.inf, shift.max_operating_cost)
    return model


def _shortfall_price_per_t(instance: PlanInstance, model: AllocationModel) -> float:
    """A price per tonne short a hundred times any cycle's cost per tonne moved, moves included."""
    by_id = {c.candidate_id: c for c in instance.candidates}
    per_t = [money / (by_id[c].payload_kg / 1000.0) for (_, c, _), money in model.cycle_cost.items()]
    most_move = max(model.move_cost.values(), default=0.0)
    return 100.0 * (max(per_t, default=1.0) + most_move) + 1.0


def _add_goal_rows(instance: PlanInstance, model: AllocationModel) -> None:
    region_of = {f.face_id: f.region_id for f in instance.faces}
    by_id = {c.candidate_id: c for c in instance.candidates}
    for goal in instance.goals:
        row: dict[int, float] = {}
        for (_, cid, _), var in model.n.items():
            c = by_id[cid]
            if region_of[c.face_id] == goal.region_id and c.dump_id in goal.dump_ids:
                row[var] = c.payload_kg / 1000.0
        if goal.goal_id in model.shortfall:
            row[model.shortfall[goal.goal_id]] = 1.0
        model.lp.add_row(("goal", goal.goal_id), row, goal.tonnes, math.inf)


def _add_capacity_rows(instance: PlanInstance, model: AllocationModel, face_of: dict) -> None:
    by_id = {c.candidate_id: c for c in instance.candidates}
    material: dict[str, dict[int, float]] = {f.face_id: {} for f in instance.faces}
    fill: dict[str, dict[int, float]] = {d.dump_id: {} for d in instance.dumps if d.kind == "fill"}
    truck: dict[tuple[str, int], dict[int, float]] = {}
    for (_, cid, b), var in model.n.items():
        c = by_id[cid]
        material[c.face_id][var] = c.bank_m3_per_cycle
        if c.dump_id in fill:
            fill[c.dump_id][var] = c.bank_m3_per_cycle
        else:
            truck.setdefault((c.dump_id, b), {})[var] = c.payload_kg / 1000.0
    for face_id, row in material.items():
        if row:
            model.lp.add_row(("face_material", face_id), row, -math.inf, face_of[face_id].bank_volume_m3)
    for dump_id, row in fill.items():
        if row:
            capacity = instance.dump(dump_id).capacity_bank_m3
            assert capacity is not None  # plan_checks refuses a fill zone without one
            model.lp.add_row(("fill_capacity", dump_id), row, -math.inf, capacity)
    for (dump_id, b), row in truck.items():
        rate = instance.dump(dump_id).haul_rate_t_per_h
        assert rate is not None  # plan_checks refuses a truck stand without one
        model.lp.add_row(("truck_haul", dump_id, b), row, -math.inf, rate * model.variant.constraints.block_hours(b))


def _add_hours_rows(instance: PlanInstance, model: AllocationModel) -> None:
    shift = model.variant.constraints
    by_id = {c.candidate_id: c for c in instance.candidates}
    lp = model.lp
    stands: dict[tuple[str, int], list[str]] = {}
    for v, f, b in model.y:
        stands.setdefault((v, b), []).append(f)
    # Each (vehicle, block)'s cycle variables, found once: scanning every n per (vehicle, block) made
    # the build grow with the square of vehicles x blocks (57 s at 240 blocks of 10 loaders).
    cycles_of: dict[tuple[str, int], list[tuple[str, int]]] = {}
    for (nv, cid, nb), var in model.n.items():
        cycles_of.setdefault((nv, nb), []).append((cid, var))
    for (v, b), faces in stands.items():
        block_s = shift.block_hours(b) * SECONDS_PER_HOUR
        # Cycles and the arrival's move share the block.
        hours: dict[int, float] = {model.s[v, f, b]: model.reserve_s[v, f] for f in faces}
        at_face: dict[str, dict[int, float]] = {f: {model.y[v, f, b]: -block_s} for f in faces}
        for cid, var in cycles_of.get((v, b), []):
            time_s = model.cycle_time_s[v, cid, b]
            hours[var] = time_s
            at_face[by_id[cid].face_id][var] = time_s
        lp.add_row(("vehicle_hours", v, b), hours, -math.inf, block_s)
        for f, row in at_face.items():
            lp.add_row(("stand", v, f, b), row, -math.inf, 0.0)  # cycles only at the face it stands at
            previous = {model.y[v, f, b - 1]: 1.0} if b > 0 else {}
            lp.add_row(("arrival", v, f, b), {model.s[v, f, b]: 1.0, model.y[v, f, b]: -1.0, **previous}, 0.0, math.inf)
        lp.add_row(("one_face", v, b), {model.y[v, f, b]: 1.0 for f in faces}, -math.inf, 1.0)
    occupancy: dict[tuple[str, int], dict[int, float]] = {}
    for (_, f, b), var in model.y.items():
        occupancy.setdefault((f, b), {})[var] = 1.0
    for (f, b), row in occupancy.items():
        if len(row) > 1:
            lp.add_row(("face_occupancy", f, b), row, -math.inf, 1.0)
