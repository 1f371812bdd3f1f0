"""A shift plan from a site and a request: candidates, priced cycles, allocation, sequencing, simulation.

The pipeline (report sec. 2.1.3), each step measured:

1. the site's cut/fill, regions, faces and dump points (:mod:`.site_candidates`);
2. the candidates' cycles, solved once each at every face-advance point and kept by key
   (:mod:`.cycle_costs`), plus direct solves half-way between advance points that check the
   interpolation;
3. the allocation (:mod:`.allocation`), priced first at each face's mean figures over the volume
   the goals ask of it, then block by block at the face's advance the last pass's schedule puts there, until
   the schedule fits its blocks (:mod:`.advance_pricing`);
4. the timelines (:mod:`.sequencing`), every cycle timed and fuelled at its face's advance then;
5. the shift simulation of the plan and of the baseline dispatchers (:mod:`.shift_simulation`).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from concurrent.futures import Executor
from dataclasses import replace

from api_schemas.plan_document import PlanDocument
from api_schemas.plan_request import PlanRequest
from worksite_engine.errors import SolverTimeoutError
from worksite_engine.scheduling.advance_pricing import allocate_along_advance
from worksite_engine.scheduling.allocation import Allocation
from worksite_engine.scheduling.candidate_scenarios import CandidateSpec, cycle_scenario
from worksite_engine.scheduling.cycle_costs import (
    FUEL_MODEL,
    CycleCost,
    CycleCostStore,
    GroupSolver,
    cycle_key,
    solve_cycle_costs,
)
from worksite_engine.scheduling.instance import (
    CandidateCycle,
    PlanInputError,
    PlanInstance,
    ProductionGoal,
    ShiftConstraints,
    Vehicle,
)
from worksite_engine.scheduling.plan_document_builder import PlanFacts, build_plan_document
from worksite_engine.scheduling.sequencing import sequence
from worksite_engine.scheduling.shift_outcome import ShiftSimulationResult
from worksite_engine.scheduling.shift_simulation import SimulationOptions, simulate_policies
from worksite_engine.scheduling.site_candidates import (
    AdvanceTable,
    PreparedSite,
    advance_tables,
    candidate_specs,
    prepare_site,
)
from worksite_engine.scheduling.timeline import VehicleTimeline
from worksite_engine.site.material_map import MaterialMap
from worksite_engine.site.terrain_surface import TerrainSurface

# Loaders moving between faces: 10 km/h over the straight distance times 1.3 for the haul road's turns.
# A loader's top gear is 35-40 km/h, but on a site it repositions in second gear among traffic and
# spoil; 8-12 km/h is the speed fleet tools assume for short relocations (judgement inside that range).
RELOCATION_SPEED_M_S = 10.0 / 3.6
ROUTE_DETOUR_FACTOR = 1.3
TRAVEL_MODEL = (
    f"straight-line distance x {ROUTE_DETOUR_FACTOR} at {RELOCATION_SPEED_M_S * 3.6:.0f} km/h; "
    "moves are paid at the vehicle's hourly rates and burn its mean cycle fuel rate (no transport solve)"
)
# Progress shares: the solves dominate a plan's time.
SOLVE_SHARE = 0.8
# Cycle solves one plan may need (candidates at every advance point, and the held-out checks): the
# demo's 22 solves took 5 minutes on a fresh 2-core machine, so 200 fit the default hour of
# WORKSITE_PLAN_JOB_WALL_CLOCK_S with room for a loaded machine (decision #627).
MAX_CANDIDATE_SOLVES = 200
# The allocation's variables (cycle counts, stands and arrivals per vehicle and block): 220,000 for
# 100 loaders over 100 blocks of the benchmark site, built in 2.4 s and 250 MB (decision #627).
MAX_ALLOCATION_VARIABLES = 250_000

PlanProgress = Callable[[float, str], bool]  # (fraction, message); True asks to stop


class PlanCancelledError(Exception):
    """The caller asked the plan to stop."""


def plan_shift(
    request: PlanRequest,
    terrain: TerrainSurface,
    design: TerrainSurface,
    materials: MaterialMap | None,
    store: CycleCostStore,
    solve_group: GroupSolver,
    *,
    executor: Executor | None = None,
    progress: PlanProgress | None = None,
    solve_safety_s: float | None = None,
) -> PlanDocument:
    """The whole plan; an infeasible goal gives a document with status ``infeasible`` and its sentence.

    ``solve_safety_s`` replaces the optimizer's wall-clock safety net per IPOPT call. A candidate solve it
    stops raises :class:`SolverTimeoutError` once every solve has run: a plan priced without it would
    depend on the machine's load, and the missing candidate is the solver's failure, not the request's.
    """
    timings: dict[str, float] = {}
    started = time.perf_counter()

    last: list[tuple[float, str]] = [(0.0, "")]  # the latest report, repeated when the solves ask to stop

    def report(fraction: float, message: str) -> None:
        last[0] = (fraction, message)
        if progress is not None and progress(fraction, message):
            raise PlanCancelledError(message)

    def should_stop() -> bool:
        return progress is not None and progress(*last[0])

    report(0.0, "reading the site: cut/fill, regions and faces")
    prepared = prepare_site(request, terrain, design, materials)
    specs = candidate_specs(request, prepared)
    check_plan_size(request, specs)
    checks = held_out_specs(specs)
    timings["site_s"] = time.perf_counter() - started

    started = time.perf_counter()
    points = specs + checks
    scenarios = [cycle_scenario(s, safety_wall_time_s=solve_safety_s) for s in points]
    keys = [cycle_key(s) for s in scenarios]
    # Solved along each candidate's advance, held-out points in their places: each solve warm-starts
    # from its neighbour on the face, so one candidate's points follow one branch of local optima
    # (continuation) and the table interpolates that branch, not a jump between two optima.
    along_advance = sorted(range(len(points)), key=lambda i: (points[i].candidate_id, points[i].removed_bank_m3))

    def on_solved(done: int, total: int) -> None:
        report(SOLVE_SHARE * done / max(total, 1), f"candidate cycles solved: {done} of {total}")

    costs = solve_cycle_costs(
        [scenarios[i] for i in along_advance], store, solve_group, executor, on_solved, should_stop
    )
    timings["candidate_costs_s"] = time.perf_counter() - started
    report(*last[0])  # asked to stop while solving: stop here, before reading the costs it did not solve
    check_no_safety_stop(points, [costs[k] for k in keys])
    by_index = {i: costs[keys[i]] for i in range(len(specs))}
    tables, left_out = advance_tables(specs, by_index)
    interpolation = interpolation_check(checks, [costs[k] for k in keys[len(specs) :]], tables)

    report(SOLVE_SHARE, "allocating cycles to vehicles")
    started = time.perf_counter()
    vehicles = fleet_vehicles(request, prepared)
    constraints = ShiftConstraints(
        shift_length_h=request.shift.shift_length_h,
        block_length_h=request.shift.block_length_h,
        max_operating_cost=request.shift.max_operating_cost,
        fuel_price_per_l=request.shift.fuel_price_per_l,
        currency=request.shift.currency,
    )
    spec_of = {s.candidate_id: s for s in specs}
    first = _instance(request, prepared, vehicles, constraints, tables, spec_of, asked_volumes_m3(request, prepared))

    def reprice(previous: PlanInstance, allocation: Allocation) -> PlanInstance:
        report(0.85, "allocating again, priced at each face's advance block by block")
        planned = planned_volumes_m3(previous, allocation)
        return _instance(request, prepared, vehicles, constraints, tables, spec_of, planned)

    instance, allocation, passes = allocate_along_advance(first, reprice)
    timings["allocation_s"] = time.perf_counter() - started

    timelines: tuple[VehicleTimeline, ...] = ()
    simulations: dict[str, ShiftSimulationResult] = {}
    if allocation.ok:
        started = time.perf_counter()
        timelines = sequence(instance, allocation)
        timings["sequencing_s"] = time.perf_counter() - started
        report(0.9, "simulating the shift: the plan and three baseline dispatchers")
        started = time.perf_counter()
        options = SimulationOptions(cycle_time_cv=request.options.cycle_time_cv)
        simulations = simulate_policies(instance, timelines, seed=request.options.seed, options=options)
        timings["simulation_s"] = time.perf_counter() - started
    facts = PlanFacts(
        request=request,
        prepared=prepared,
        specs=specs,
        costs_by_index=by_index,
        tables=tables,
        left_out=left_out,
        interpolation=interpolation,
        instance=instance,
        allocation=allocation,
        timelines=timelines,
        simulations=simulations,
        fuel_model=FUEL_MODEL,
        travel_model=TRAVEL_MODEL,
        timings_s=timings,
        allocation_passes=passes + 1,
    )
    document = build_plan_document(facts)
    report(1.0, document.message)
    return document


def check_no_safety_stop(points: list[CandidateSpec], costs: list[CycleCost]) -> None:
    """Raise :class:`SolverTimeoutError` if the wall-clock safety net stopped any candidate's solve."""
    stopped = sorted(
        {f"{s.candidate_id}@{s.removed_bank_m3:.0f}m3" for s, c in zip(points, costs, strict=True) if c.transient}
    )
    if not stopped:
        return
    raise SolverTimeoutError(
        f"the optimizer was stopped by its wall-clock safety limit on {len(stopped)} of {len(costs)} candidate "
        f"cycle solves ({', '.join(stopped)}), twice each: the machine was too busy for them to finish. None "
        "of them was stored, so running the plan again solves them afresh; on a busy machine, run it when "
        "fewer jobs share it, or raise the safety limit"
    )


def check_plan_size(request: PlanRequest, specs: list[CandidateSpec]) -> None:
    """Refuse, with a sentence, a plan with nothing to solve, or whose solves or allocation would be larger
    than one job may run."""
    if not specs:
        raise PlanInputError("no goal pairs a face with a dump point: each goal needs a region with a face and a dump")
    solves = len(specs) + len(held_out_specs(specs))
    if solves > MAX_CANDIDATE_SOLVES:
        raise PlanInputError(
            f"this plan needs {solves} cycle solves ({len({s.candidate_id for s in specs})} pairings of face, dump "
            f"point and machine model at {request.options.advance_points} advance points, and the checks), more "
            f"than the {MAX_CANDIDATE_SOLVES} one plan may run: give goals fewer dump points, place fewer faces, "
            "or lower options.advance_points"
        )
    shift = request.shift
    blocks = ShiftConstraints(shift.shift_length_h, shift.block_length_h).block_count
    variables = 0
    for entry in request.fleet:
        mine = {(s.candidate_id, s.face.face_id) for s in specs if s.machine_model == entry.machine_model}
        faces = {face_id for _, face_id in mine}
        variables += entry.count * blocks * (len(mine) + 2 * len(faces))
    if variables > MAX_ALLOCATION_VARIABLES:
        raise PlanInputError(
            f"this plan's allocation would have {variables:,} variables ({blocks} blocks of the shift for "
            f"{sum(e.count for e in request.fleet)} loaders), more than the {MAX_ALLOCATION_VARIABLES:,} one plan "
            "may have: use longer blocks, fewer loaders, or fewer dump points per goal"
        )


def held_out_specs(specs: list[CandidateSpec]) -> list[CandidateSpec]:
    """Direct solves half-way between advance points, for the first candidate of each face (the check)."""
    first_of_face: dict[str, str] = {}
    for spec in specs:
        first_of_face.setdefault(spec.face.face_id, spec.candidate_id)
    checks = []
    for candidate_id in first_of_face.values():
        points = sorted((s for s in specs if s.candidate_id == candidate_id), key=lambda s: s.removed_bank_m3)
        for low, high in zip(points, points[1:], strict=False):
            checks.append(replace(low, removed_bank_m3=0.5 * (low.removed_bank_m3 + high.removed_bank_m3)))
    return checks


def interpolation_check(
    checks: list[CandidateSpec], direct: list[CycleCost], tables: dict[str, AdvanceTable]
) -> dict[str, object]:
    """The interpolated figures against direct solves at the held-out points: relative errors."""
    rows: list[dict[str, object]] = []
    time_errors: list[float] = []
    fuel_errors: list[float] = []
    for spec, cost in zip(checks, direct, strict=True):
        table = tables.get(spec.candidate_id)
        if table is None or not cost.ok or cost.cycle_time_s is None or cost.fuel_g is None:
            continue
        time_s, fuel_g = table.at(spec.removed_bank_m3)
        time_errors.append(abs(time_s - cost.cycle_time_s) / cost.cycle_time_s)
        fuel_errors.append(abs(fuel_g - cost.fuel_g) / cost.fuel_g)
        rows.append(
            {
                "candidate_id": spec.candidate_id,
                "removed_bank_m3": spec.removed_bank_m3,
                "direct_cycle_time_s": cost.cycle_time_s,
                "interpolated_cycle_time_s": time_s,
                "direct_fuel_g": cost.fuel_g,
                "interpolated_fuel_g": fuel_g,
                "time_error": time_errors[-1],
                "fuel_error": fuel_errors[-1],
            }
        )
    return {
        "points": rows,
        "max_time_error": max(time_errors, default=None),
        "max_fuel_error": max(fuel_errors, default=None),
        "limit": 0.03,
    }


def fleet_vehicles(request: PlanRequest, prepared: PreparedSite) -> tuple[Vehicle, ...]:
    first_toe = prepared.faces[0].toe
    vehicles = []
    for entry in request.fleet:
        for k in range(entry.count):
            start = first_toe
            if entry.start_x_m is not None and entry.start_y_m is not None:
                start = replace(first_toe, x_m=entry.start_x_m, y_m=entry.start_y_m)
            vehicles.append(
                Vehicle(
                    vehicle_id=f"{entry.machine_model}-{k + 1}",
                    machine_model=entry.machine_model,
                    start=start,
                    machine_rate_per_h=entry.machine_rate_per_h,
                    operator_rate_per_h=entry.operator_rate_per_h,
                )
            )
    ids = [v.vehicle_id for v in vehicles]
    if len(set(ids)) != len(ids):
        raise PlanInputError("the fleet lists one machine model twice: give each model once, with its count")
    return tuple(vehicles)


def travel_times_s(prepared: PreparedSite, vehicles: tuple[Vehicle, ...]) -> dict[tuple[str, str], float]:
    """Relocation times between faces, and from each vehicle's start to each face (the stated travel model)."""
    places = {f.face_id: (f.toe.x_m, f.toe.y_m) for f in prepared.faces}
    places.update({v.vehicle_id: (v.start.x_m, v.start.y_m) for v in vehicles})
    out = {}
    for a, (ax, ay) in places.items():
        for b in (f.face_id for f in prepared.faces):
            bx, by = places[b]
            out[(a, b)] = ROUTE_DETOUR_FACTOR * math.hypot(bx - ax, by - ay) / RELOCATION_SPEED_M_S
    return out


def asked_volumes_m3(request: PlanRequest, prepared: PreparedSite) -> dict[str, float]:
    """Bank m^3 the goals ask of each face: its region's goals shared equally by the region's faces.

    The first allocation is priced over this much of each face: no plan digs less, and one that
    digs a face out is rare, so it starts nearer the advance the plan reaches than the whole face.
    """
    faces = {f.face_id: f for f in prepared.dig_faces}
    sharing = {r: sum(1 for f in faces.values() if f.region_id == r) for r in {f.region_id for f in faces.values()}}
    out = {}
    for face_id, face in faces.items():
        asked_t = sum(g.tonnes for g in request.goals if g.region_id == face.region_id)
        share_m3 = asked_t * 1000.0 / face.bank_density_kg_m3 / sharing[face.region_id]
        out[face_id] = min(share_m3, face.bank_volume_m3)
    return out


def planned_volumes_m3(instance: PlanInstance, allocation: Allocation) -> dict[str, float]:
    """Bank m^3 the allocation takes from each face."""
    by_id = {c.candidate_id: c for c in instance.candidates}
    taken = {f.face_id: 0.0 for f in instance.faces}
    for (_, candidate_id, _), count in allocation.cycle_counts.items():
        candidate = by_id[candidate_id]
        taken[candidate.face_id] += count * candidate.bank_m3_per_cycle
    return taken


def _instance(
    request: PlanRequest,
    prepared: PreparedSite,
    vehicles: tuple[Vehicle, ...],
    constraints: ShiftConstraints,
    tables: dict[str, AdvanceTable],
    spec_of: dict[str, CandidateSpec],
    priced_over_m3: dict[str, float],
) -> PlanInstance:
    """The allocation's instance, each candidate priced at its mean over the first ``priced_over_m3`` of its face."""
    density = {f.face_id: f.bank_density_kg_m3 for f in prepared.dig_faces}
    candidates = []
    for candidate_id, table in tables.items():
        spec = spec_of[candidate_id]
        face_id = spec.face.face_id
        time_s, fuel_g = table.mean_over(0.0, priced_over_m3[face_id])
        candidates.append(
            CandidateCycle(
                candidate_id=candidate_id,
                face_id=face_id,
                dump_id=spec.dump.dump_id,
                machine_model=spec.machine_model,
                payload_kg=spec.payload_kg,
                cycle_time_s=time_s,
                fuel_g=fuel_g,
                fuel_model=FUEL_MODEL,
                bank_m3_per_cycle=spec.payload_kg / density[face_id],
            )
        )
    goals = tuple(ProductionGoal(g.goal_id, g.region_id, tuple(g.dump_ids), g.tonnes) for g in request.goals)
    return PlanInstance(
        faces=prepared.dig_faces,
        dumps=prepared.dumps,
        goals=goals,
        vehicles=vehicles,
        candidates=tuple(candidates),
        constraints=constraints,
        travel_time_s=travel_times_s(prepared, vehicles),
        travel_model=TRAVEL_MODEL,
        advance_tables=tables,
    )
