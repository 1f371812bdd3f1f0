"""The plan's facts as the document a site manager reads: totals, goals, vehicles, cycles, simulation.

Every cycle is the timeline's: sequencing timed and fuelled it at its face's advance when it runs
(``sequencing.py``), so a row's ``end_s - start_s`` is its ``cycle_time_s`` and its cost is priced at
those figures. A vehicle's money is the simulation's rule (``shift_money.py``): paid from the
shift's start to its release, cycles at their rows, moves and waits at the vehicle's rates with
their fuel. Totals are the sums over vehicles, split into rows, moves and paid waiting.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from api_schemas.plan_document import (
    BindingConstraintOut,
    CandidateOut,
    CycleOut,
    DumpOut,
    FaceOut,
    GoalOutcome,
    InfeasibilityOut,
    PlanDocument,
    PlanTotals,
    PolicyOutcome,
    PoseOut,
    VehicleEventOut,
    VehicleOut,
)
from api_schemas.plan_request import PlanRequest
from worksite_engine.scheduling.allocation import Allocation
from worksite_engine.scheduling.candidate_scenarios import CandidateSpec
from worksite_engine.scheduling.cycle_costs import CycleCost
from worksite_engine.scheduling.instance import (
    DIESEL_CO2_KG_PER_L,
    DIESEL_DENSITY_KG_PER_L,
    PlanInstance,
    Pose,
    Vehicle,
    cycle_cost_of,
)
from worksite_engine.scheduling.shift_money import move_fuel_rate_g_per_s, planned_fuel_g, shift_money
from worksite_engine.scheduling.shift_outcome import ShiftSimulationResult
from worksite_engine.scheduling.site_candidates import AdvanceTable, PreparedSite
from worksite_engine.scheduling.timeline import VehicleTimeline
from worksite_engine.site.cut_fill import volumes
from worksite_engine.site.earthwork_volumes import earthwork_balance
from worksite_engine.site.soil_classes import SOIL_CLASS_IDS

SECONDS_PER_HOUR = 3600.0
# What the optimizer's fuel figures leave out, stated on every plan (docs/known-limits.md).
FUEL_NOTE = (
    "Cycle fuel is the optimizer's plan on its control model. Replayed on the full-order model, the "
    "report's reference cycle burns 36 % more than planned (78.1 g against 57.3 g, worksite evaluate-cycle): "
    "lowering and levelling the bucket, the lift's boom weight and the operator's gear shifts are not priced "
    "(docs/known-limits.md). Moves are counted at the vehicle's mean cycle fuel rate and paid waiting at idle "
    "(3 L/h), not from a solve."
)


# The document's message for an infeasible plan names what stops it; the infeasibility's sentence,
# shown beside it, says by how much and what to do.
INFEASIBLE_HEADLINES = {
    "material": "its cut region holds too little material",
    "fill_capacity": "its fill zones take too little",
    "truck_haul": "its trucks haul too little",
    "dump_points": "its dump points take too little",
    "hours": "the shift is too short for the fleet",
    "cost": "the cost limit is too low",
}


@dataclass(frozen=True)
class PlanFacts:
    request: PlanRequest
    prepared: PreparedSite
    specs: list[CandidateSpec]
    costs_by_index: Mapping[int, CycleCost]
    tables: dict[str, AdvanceTable]
    left_out: dict[str, str]
    interpolation: dict[str, Any]
    instance: PlanInstance
    allocation: Allocation
    timelines: tuple[VehicleTimeline, ...]
    simulations: dict[str, ShiftSimulationResult]
    fuel_model: str
    travel_model: str
    timings_s: dict[str, float] = field(default_factory=dict)
    allocation_passes: int = 1  # allocations solved along the faces' advance (advance_pricing.py)


def build_plan_document(facts: PlanFacts) -> PlanDocument:
    request, instance, allocation = facts.request, facts.instance, facts.allocation
    cycles, vehicles = _cycles_and_vehicles(facts) if allocation.ok else ([], [])
    policies = [_policy(name, result) for name, result in facts.simulations.items()]
    planned_by_goal = _planned_by_goal(instance, cycles)
    simulated = facts.simulations.get("plan")
    goals = [
        GoalOutcome(
            goal_id=g.goal_id,
            region_id=g.region_id,
            tonnes_asked=g.tonnes,
            tonnes_planned=planned_by_goal.get(g.goal_id, 0.0),
            tonnes_simulated=_simulated_goal(simulated, g.goal_id),
        )
        for g in request.goals
    ]
    bank_per_cycle = {c.candidate_id: c.bank_m3_per_cycle for c in instance.candidates}
    totals = _totals(cycles, vehicles, bank_per_cycle) if allocation.ok else None
    status = "planned" if allocation.ok else "infeasible" if allocation.status == "infeasible" else "failed"
    infeasibility = allocation.infeasibility
    if allocation.ok and totals is not None:
        message = (
            f"{totals.cycle_count} cycles move {totals.tonnes:,.0f} t for {totals.cost:,.0f} {request.shift.currency} "
            f"({totals.fuel_l:,.0f} L of diesel, {totals.co2_kg:,.0f} kg CO2)"
        )
    elif infeasibility is not None:
        # The sentence is the document's infeasibility, shown beside the message: not repeated here.
        message = f"no plan meets every goal: {INFEASIBLE_HEADLINES.get(infeasibility.kind, 'see why below')}"
    else:
        message = f"the allocation did not reach a plan: {allocation.message}"
    return PlanDocument(
        status=status,
        message=message,
        name=request.name,
        currency=request.shift.currency,
        shift_length_h=request.shift.shift_length_h,
        fuel_model=facts.fuel_model,
        fuel_note=FUEL_NOTE,
        travel_model=facts.travel_model,
        totals=totals,
        goals=goals,
        binding_constraints=[
            BindingConstraintOut(
                kind=b.kind,
                name=b.subject + (f" block {b.block + 1}" if b.block is not None else ""),
                sentence=_binding_sentence(b),
            )
            for b in allocation.binding
        ],
        infeasibility=InfeasibilityOut(
            kind=infeasibility.kind,
            sentence=infeasibility.sentence,
            shortfall=infeasibility.shortfall,
            unit=infeasibility.unit,
        )
        if infeasibility is not None
        else None,
        allocation={
            "status": allocation.status,
            "message": allocation.message,
            "mip_gap": allocation.mip_gap,
            "dual_bound": allocation.dual_bound,
            "cost": allocation.cost,
            "solve_time_s": allocation.solve_time_s,
            "block_length_h": request.shift.block_length_h,
            "passes": facts.allocation_passes,
        },
        earthworks=_earthworks(facts),
        faces=_faces(facts, cycles),
        dumps=[
            DumpOut(
                dump_id=d.dump_id,
                kind=d.kind,
                pose=_pose(d.pose),
                truck_count=d.truck_count,
                haul_rate_t_per_h=d.haul_rate_t_per_h,
                capacity_bank_m3=d.capacity_bank_m3,
            )
            for d in facts.prepared.dumps
        ],
        candidates=_candidates(facts),
        interpolation_check=facts.interpolation,
        vehicles=vehicles,
        cycles=cycles,
        simulation=policies,
        timings_s=facts.timings_s,
    )


def _cycles_and_vehicles(facts: PlanFacts) -> tuple[list[CycleOut], list[VehicleOut]]:
    instance = facts.instance
    by_id = {c.candidate_id: c for c in instance.candidates}
    spec_points = _spec_points(facts)
    vehicles = {v.vehicle_id: v for v in instance.vehicles}
    face_of = {f.face_id: f for f in facts.prepared.faces}
    rows: list[CycleOut] = []
    events = sorted(
        ((e.start_s, t.vehicle_id, e) for t in facts.timelines for e in t.cycles()), key=lambda item: item[:2]
    )
    order = {t.vehicle_id: 0 for t in facts.timelines}
    for _, vehicle_id, event in events:
        candidate = by_id[event.candidate_id or ""]
        removed = event.removed_bank_m3 if event.removed_bank_m3 is not None else 0.0
        fuel_g = event.fuel_g if event.fuel_g is not None else candidate.fuel_g
        vehicle = vehicles[vehicle_id]
        order[vehicle_id] += 1
        rows.append(
            CycleOut(
                vehicle_id=vehicle_id,
                order=order[vehicle_id],
                candidate_id=candidate.candidate_id,
                face_id=candidate.face_id,
                dump_id=candidate.dump_id,
                start_s=event.start_s,
                end_s=event.end_s,
                dig_pose=_pose(face_of[candidate.face_id].toe_after(removed)),
                dump_pose=_pose(instance.dump(candidate.dump_id).pose),
                tonnes=candidate.payload_kg / 1000.0,
                cycle_time_s=event.duration_s,
                fuel_g=fuel_g,
                cost=cycle_cost_of(event.duration_s, fuel_g, vehicle, instance.constraints),
                trajectory_key=_nearest_key(spec_points[candidate.candidate_id], removed),
                removed_bank_m3=removed,
            )
        )
    return rows, [_vehicle(facts, t, vehicles[t.vehicle_id], rows) for t in facts.timelines]


def _vehicle(facts: PlanFacts, timeline: VehicleTimeline, vehicle: Vehicle, cycles: list[CycleOut]) -> VehicleOut:
    instance = facts.instance
    own = [c for c in cycles if c.vehicle_id == vehicle.vehicle_id]
    cycle_s = sum(c.cycle_time_s for c in own)
    move_s = timeline.busy_s("move")
    release_s = timeline.events[-1].end_s if timeline.events else 0.0
    fuel_g = planned_fuel_g(instance, vehicle, release_s, [(c.cycle_time_s, c.fuel_g) for c in own], move_s)
    money = shift_money(vehicle, instance, release_s, cycle_s + move_s, fuel_g)
    price_per_g = instance.constraints.fuel_price_per_l / 1000.0 / DIESEL_DENSITY_KG_PER_L
    rates_per_s = (vehicle.machine_rate_per_h + vehicle.operator_rate_per_h) / SECONDS_PER_HOUR
    row_cost = sum(c.cost for c in own)
    move_cost = move_s * (rates_per_s + move_fuel_rate_g_per_s(instance, vehicle) * price_per_g)
    return VehicleOut(
        vehicle_id=vehicle.vehicle_id,
        machine_model=vehicle.machine_model,
        cycle_count=len(own),
        tonnes=sum(c.tonnes for c in own),
        cycle_hours=cycle_s / SECONDS_PER_HOUR,
        move_hours=move_s / SECONDS_PER_HOUR,
        wait_hours=money.waited_h,
        fuel_l=money.fuel_g / 1000.0 / DIESEL_DENSITY_KG_PER_L,
        cost=money.cost,
        machine_cost=money.paid_h * vehicle.machine_rate_per_h,
        operator_cost=money.paid_h * vehicle.operator_rate_per_h,
        fuel_cost=money.fuel_cost,
        paid_hours=money.paid_h,
        cycle_cost=row_cost,
        move_cost=move_cost,
        wait_cost=money.cost - row_cost - move_cost,
        events=[
            VehicleEventOut(
                kind=e.kind,
                start_s=e.start_s,
                end_s=e.end_s,
                candidate_id=e.candidate_id,
                from_id=e.from_id,
                to_id=e.to_id,
            )
            for e in timeline.events
        ],
    )


def _totals(cycles: list[CycleOut], vehicles: list[VehicleOut], bank_per_cycle: dict[str, float]) -> PlanTotals:
    fuel_l = sum(v.fuel_l for v in vehicles)
    return PlanTotals(
        tonnes=sum(c.tonnes for c in cycles),
        bank_m3=sum(bank_per_cycle[c.candidate_id] for c in cycles),
        cycle_count=len(cycles),
        cost=sum(v.cost for v in vehicles),
        cycle_cost=sum(c.cost for c in cycles),
        move_cost=sum(v.move_cost or 0.0 for v in vehicles),
        wait_cost=sum(v.wait_cost or 0.0 for v in vehicles),
        fuel_l=fuel_l,
        cycle_fuel_l=sum(c.fuel_g for c in cycles) / 1000.0 / DIESEL_DENSITY_KG_PER_L,
        co2_kg=fuel_l * DIESEL_CO2_KG_PER_L,
        machine_hours=sum(v.cycle_hours + v.move_hours for v in vehicles),
        paid_hours=sum(v.paid_hours or 0.0 for v in vehicles),
    )


def _planned_by_goal(instance: PlanInstance, cycles: list[CycleOut]) -> dict[str, float]:
    """Tonnes credited to each goal: a cycle counts for the first goal, in request order, it can serve."""
    face_region = {f.face_id: f.region_id for f in instance.faces}
    left = {g.goal_id: g.tonnes for g in instance.goals}
    out = {g.goal_id: 0.0 for g in instance.goals}
    for cycle in cycles:
        for goal in instance.goals:
            if (
                face_region[cycle.face_id] == goal.region_id
                and cycle.dump_id in goal.dump_ids
                and left[goal.goal_id] > 0
            ):
                out[goal.goal_id] += cycle.tonnes
                left[goal.goal_id] -= cycle.tonnes
                break
    return out


def _simulated_goal(result: ShiftSimulationResult | None, goal_id: str) -> float | None:
    if result is None:
        return None
    return next((g.achieved_tonnes for g in result.goals if g.goal_id == goal_id), None)


def _spec_points(facts: PlanFacts) -> dict[str, list[tuple[float, str]]]:
    points: dict[str, list[tuple[float, str]]] = {}
    for index, spec in enumerate(facts.specs):
        cost = facts.costs_by_index[index]
        if cost.ok:
            points.setdefault(spec.candidate_id, []).append((spec.removed_bank_m3, cost.key))
    return points


def _nearest_key(points: list[tuple[float, str]], removed_m3: float) -> str:
    return min(points, key=lambda p: abs(p[0] - removed_m3))[1]


def _candidates(facts: PlanFacts) -> list[CandidateOut]:
    grouped: dict[str, list[tuple[CandidateSpec, CycleCost]]] = {}
    for index, spec in enumerate(facts.specs):
        grouped.setdefault(spec.candidate_id, []).append((spec, facts.costs_by_index[index]))
    out = []
    for candidate_id, rows in grouped.items():
        spec = rows[0][0]
        table = facts.tables.get(candidate_id)
        out.append(
            CandidateOut(
                candidate_id=candidate_id,
                face_id=spec.face.face_id,
                dump_id=spec.dump.dump_id,
                machine_model=spec.machine_model,
                payload_kg=spec.payload_kg,
                status="priced" if table is not None else "left_out",
                reason=facts.left_out.get(candidate_id),
                removed_bank_m3=list(table.removed_bank_m3) if table else [],
                cycle_time_s=list(table.cycle_time_s) if table else [],
                fuel_g=list(table.fuel_g) if table else [],
                cost_keys=[cost.key for _, cost in rows],
            )
        )
    return out


def _faces(facts: PlanFacts, cycles: list[CycleOut]) -> list[FaceOut]:
    dug: dict[str, float] = {}
    bank_per_cycle = {c.candidate_id: c.bank_m3_per_cycle for c in facts.instance.candidates}
    for cycle in cycles:
        dug[cycle.face_id] = dug.get(cycle.face_id, 0.0) + bank_per_cycle[cycle.candidate_id]
    out = []
    for face, dig in zip(facts.prepared.faces, facts.prepared.dig_faces, strict=True):
        out.append(
            FaceOut(
                face_id=face.face_id,
                region_id=face.region_id,
                toe=_pose(face.toe),
                material=dig.material_id,
                moisture=dig.moisture,
                bank_volume_m3=dig.bank_volume_m3,
                width_m=face.width_m,
                height_m=face.height_m,
                section_distances_m=list(face.section_distances_m),
                section_heights_m=list(face.section_heights_m),
                planned_bank_m3=dug.get(face.face_id, 0.0),
            )
        )
    return out


def _earthworks(facts: PlanFacts) -> dict[str, Any]:
    cut_fill = facts.prepared.cut_fill
    return {
        "volumes": volumes(cut_fill).as_dict(),
        "regions": [r.as_dict() for r in facts.prepared.regions],
        "balance": earthwork_balance(cut_fill, facts.prepared.materials, _moisture_by_class(facts.request)).as_dict(),
    }


def _policy(name: str, result: ShiftSimulationResult) -> PolicyOutcome:
    idle = [v.idle for v in result.vehicles]
    return PolicyOutcome(
        policy=name,
        tonnes=result.achieved_tonnes,
        tonnes_by_goal={g.goal_id: g.achieved_tonnes for g in result.goals},
        cost=result.cost,
        fuel_l=result.fuel_l,
        co2_kg=result.co2_kg,
        idle_hours_short=sum(i.short_s for i in idle) / SECONDS_PER_HOUR,
        idle_hours_medium=sum(i.medium_s for i in idle) / SECONDS_PER_HOUR,
        idle_hours_long=sum(i.long_s for i in idle) / SECONDS_PER_HOUR,
        truck_wait_hours=result.truck_wait_s / SECONDS_PER_HOUR,
        goals_met=result.goals_met(),
        paid_hours=sum(v.active_h for v in result.vehicles),
        hours_cost=sum(v.hours_cost for v in result.vehicles),
        fuel_cost=sum(v.fuel_cost for v in result.vehicles),
        planned_cost=result.planned_cost,
    )


def _binding_sentence(binding: Any) -> str:
    where = f" in block {binding.block + 1}" if binding.block is not None else ""
    what = binding.kind.replace("_", " ")
    return f"{what} {binding.subject}{where} is at its limit (slack {binding.slack:.3g} {binding.unit})"


def _pose(pose: Pose) -> PoseOut:
    return PoseOut(x_m=pose.x_m, y_m=pose.y_m, heading_rad=pose.heading_rad)


def _moisture_by_class(request: PlanRequest) -> dict[str, str]:
    weather = request.weather
    return {c: weather.moisture_by_class.get(c, weather.moisture) for c in SOIL_CLASS_IDS}
