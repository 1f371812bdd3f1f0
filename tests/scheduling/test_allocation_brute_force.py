"""The MILP's optimum against brute-force enumeration of every integer plan of a tiny instance.

The enumeration is written from the formulation's meaning, not its matrix: per vehicle and block
a stand (no face, or one face) and a cycle count there; a vehicle arriving at a face pays the
longest travel into it (decision #100) in time and money; one loader per face per block; material,
truck haul per block, the goal and the cost limit.
"""

from __future__ import annotations

import itertools
import math

import pytest

from tests.scheduling.problems import tiny_instance
from worksite_engine.scheduling.allocation import AllocationOptions, allocate
from worksite_engine.scheduling.instance import PlanInstance, cycle_cost


def vehicle_plans(instance: PlanInstance, vehicle_index: int) -> list[tuple[tuple[str | None, int], ...]]:
    """Every (stand, cycles) sequence over the blocks that fits the vehicle's hours."""
    vehicle = instance.vehicles[vehicle_index]
    shift = instance.constraints
    by_face = {c.face_id: c for c in instance.candidates_for(vehicle)}  # one dump point: one candidate a face
    options: list[tuple[str | None, int]] = [(None, 0)]
    longest = max(c.cycle_time_s for c in by_face.values())
    for face in by_face:
        options += [(face, k) for k in range(int(shift.block_length_h * 3600 // (0.5 * longest)) + 1)]
    plans = []
    for plan in itertools.product(options, repeat=shift.block_count):
        previous = None
        fits = True
        for b, (face, k) in enumerate(plan):
            if face is None and k:
                fits = False
            used = 0.0 if face is None else k * by_face[face].cycle_time_s
            if face is not None and face != previous:
                used += reserve_s(instance, vehicle.vehicle_id, face)
            if used > shift.block_hours(b) * 3600 + 1e-9:
                fits = False
            previous = face
        if fits:
            plans.append(plan)
    return plans


def reserve_s(instance: PlanInstance, vehicle_id: str, face: str) -> float:
    origins = [vehicle_id] + [f.face_id for f in instance.faces if f.face_id != face]
    return max(instance.travel_time_s[o, face] for o in origins)


def brute_force_cost(instance: PlanInstance) -> float:
    shift = instance.constraints
    goal = instance.goals[0]
    haul = instance.dumps[0].haul_rate_t_per_h
    best = math.inf
    per_vehicle = [vehicle_plans(instance, i) for i in range(len(instance.vehicles))]
    for plans in itertools.product(*per_vehicle):
        tonnes = 0.0
        money = 0.0
        bank = dict.fromkeys((f.face_id for f in instance.faces), 0.0)
        feasible = True
        for b in range(shift.block_count):
            stands = [plan[b][0] for plan in plans if plan[b][0] is not None]
            if len(stands) != len(set(stands)):
                feasible = False
            block_t = 0.0
            for vehicle, plan in zip(instance.vehicles, plans, strict=True):
                face, k = plan[b]
                if face is None:
                    continue
                c = next(c for c in instance.candidates_for(vehicle) if c.face_id == face)
                block_t += k * c.payload_kg / 1000.0
                bank[face] += k * c.bank_m3_per_cycle
                money += k * cycle_cost(c, vehicle, shift)
                previous = plan[b - 1][0] if b > 0 else None
                if face != previous:
                    rate = vehicle.machine_rate_per_h + vehicle.operator_rate_per_h
                    money += reserve_s(instance, vehicle.vehicle_id, face) * rate / 3600.0
            tonnes += block_t
            if haul is not None and block_t > haul * shift.block_hours(b) + 1e-9:
                feasible = False
        if any(bank[f.face_id] > f.bank_volume_m3 + 1e-9 for f in instance.faces):
            feasible = False
        if tonnes < goal.tonnes - 1e-9:
            feasible = False
        if shift.max_operating_cost is not None and money > shift.max_operating_cost + 1e-9:
            feasible = False
        if feasible:
            best = min(best, money)
    return best


CASES = {
    "easy goal": {"goal_t": 20.0},
    "goal near the shift's limit": {"goal_t": 45.0},
    "trucks bind": {"goal_t": 38.0, "haul_rate_t_per_h": 40.0},
    "one face nearly empty": {"goal_t": 40.0, "bank_m3": (4.0, 100.0)},
    "cost limit just above the optimum": {"goal_t": 30.0, "max_cost": 117.5},
}


@pytest.mark.parametrize("case", CASES)
def test_milp_optimum_matches_enumeration(case: str) -> None:
    instance = tiny_instance(**CASES[case])
    expected = brute_force_cost(instance)
    allocation = allocate(instance, AllocationOptions(mip_rel_gap=0.0))
    if math.isinf(expected):
        assert allocation.status == "infeasible"
        return
    assert allocation.ok, allocation.message
    assert allocation.cost == pytest.approx(expected, rel=1e-9)
    assert allocation.mip_gap is not None and allocation.mip_gap <= 1e-9
    assert allocation.production_t is not None and allocation.production_t["G1"] >= CASES[case]["goal_t"] - 1e-9


def test_default_gap_is_within_one_percent_of_enumeration() -> None:
    instance = tiny_instance(goal_t=45.0)
    allocation = allocate(instance)
    assert allocation.ok and allocation.cost is not None
    assert allocation.cost <= brute_force_cost(instance) * 1.01


@pytest.mark.parametrize(
    ("case", "kind"),
    [
        ("trucks bind", "truck_haul"),
        ("one face nearly empty", "face_material"),
        ("cost limit just above the optimum", "cost_limit"),
    ],
)
def test_binding_constraints_are_named(case: str, kind: str) -> None:
    allocation = allocate(tiny_instance(**CASES[case]), AllocationOptions(mip_rel_gap=0.0))
    assert allocation.ok, allocation.message
    kinds = {b.kind for b in allocation.binding}
    assert kind in kinds and "goal" in kinds
