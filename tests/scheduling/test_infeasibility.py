"""Goals that cannot be met give an ``infeasible`` allocation whose sentence names the binding constraint."""

from __future__ import annotations

from dataclasses import replace

import pytest

from tests.scheduling.problems import tiny_instance
from worksite_engine.scheduling.allocation import allocate
from worksite_engine.scheduling.instance import DumpPoint, Pose, ProductionGoal


def test_material_short_names_the_region_and_its_volume() -> None:
    allocation = allocate(tiny_instance(goal_t=45.0, bank_m3=(10.0, 10.0)))
    assert allocation.status == "infeasible" and not allocation.ok
    found = allocation.infeasibility
    assert found is not None and found.kind == "material"
    assert "cut region A holds 20 m³ bank" in found.sentence
    assert "45 t" in found.sentence
    # 20 m3 at 2 t/m3 is 40 t, in whole cycles of 3 and 5 t: 40 t, so 5 t short.
    assert found.shortfall == pytest.approx(5.0)
    assert allocation.message == found.sentence


def test_hours_short_gives_the_loader_hours_and_a_shift_that_suffices() -> None:
    instance = tiny_instance(goal_t=80.0)
    allocation = allocate(instance)
    found = allocation.infeasibility
    assert found is not None and found.kind == "hours", allocation.message
    assert "loader-hours beyond the 1 h shift" in found.sentence
    assert found.shortfall > 0.0
    assert found.sufficient_shift_h is not None
    assert f"extend the shift to {found.sufficient_shift_h:.1f} h" in found.sentence
    # The shift named is enough, and 0.1 h less is not.
    longer = replace(instance, constraints=replace(instance.constraints, shift_length_h=found.sufficient_shift_h))
    assert allocate(longer).ok
    shorter = replace(
        instance, constraints=replace(instance.constraints, shift_length_h=found.sufficient_shift_h - 0.1)
    )
    assert allocate(shorter).status == "infeasible"


def test_hours_short_with_every_face_busy_asks_for_another_face() -> None:
    allocation = allocate(tiny_instance(goal_t=60.0))
    assert allocation.infeasibility is not None and allocation.infeasibility.kind == "hours"
    assert "open another face in cut region A" in allocation.message


def test_cost_limit_gives_the_least_the_goals_cost() -> None:
    cheapest = allocate(tiny_instance(goal_t=45.0))
    assert cheapest.ok and cheapest.cost is not None
    allocation = allocate(tiny_instance(goal_t=45.0, max_cost=150.0))
    found = allocation.infeasibility
    assert found is not None and found.kind == "cost"
    assert found.minimum_cost == pytest.approx(cheapest.cost, rel=1e-3)
    assert f"meet the goals cost at least {found.minimum_cost:,.0f} EUR" in found.sentence
    assert "the limit is 150 EUR" in found.sentence


def test_fill_zone_capacity_short() -> None:
    allocation = allocate(tiny_instance(goal_t=45.0, dump_kind="fill", fill_capacity_m3=20.0))
    found = allocation.infeasibility
    assert found is not None and found.kind == "fill_capacity"
    assert "fill zone D1 takes 20 m³ bank" in found.sentence


def test_truck_haul_short() -> None:
    allocation = allocate(tiny_instance(goal_t=45.0, haul_rate_t_per_h=30.0))
    found = allocation.infeasibility
    assert found is not None and found.kind == "truck_haul"
    assert "the trucks at D1 haul 30 t/h, 30 t over the 1 h shift" in found.sentence
    assert "add trucks" in found.sentence


def test_truck_haul_short_of_a_goal_the_loaders_could_not_load_either_names_the_loaders_limit() -> None:
    # The loaders at their fastest cycle (tiny_instance's figures): 3 t in 420 s and 5 t in 440 s, 1 h.
    loaders_t = 3.0 * 3600.0 / 420.0 + 5.0 * 3600.0 / 440.0  # 66.6 t
    allocation = allocate(tiny_instance(goal_t=80.0, haul_rate_t_per_h=30.0))
    found = allocation.infeasibility
    assert found is not None and found.kind == "truck_haul", allocation.message
    assert "add trucks (about" in found.sentence
    assert f"the loaders could load at most about {loaders_t:,.0f} t in the 1 h shift" in found.sentence
    assert "a loader or a longer shift" in found.sentence
    # Trucks alone would do for 45 t: the sentence asks for trucks only.
    enough = allocate(tiny_instance(goal_t=45.0, haul_rate_t_per_h=30.0)).infeasibility
    assert enough is not None and enough.kind == "truck_haul"
    assert "loaders could load" not in enough.sentence and "add trucks (about" in enough.sentence


def test_truck_stand_and_fill_zone_both_full() -> None:
    instance = tiny_instance(goal_t=45.0, haul_rate_t_per_h=30.0)
    fill = DumpPoint("D2", Pose(0.0, 30.0, 0.0), "fill", capacity_bank_m3=5.0)
    to_fill = tuple(
        replace(c, candidate_id=f"{c.candidate_id}-fill", dump_id="D2", cycle_time_s=c.cycle_time_s + 20.0)
        for c in instance.candidates
    )
    both = replace(
        instance,
        dumps=(*instance.dumps, fill),
        candidates=instance.candidates + to_fill,
        goals=(ProductionGoal("G1", "A", ("D1", "D2"), 45.0),),
    )
    allocation = allocate(both)
    found = allocation.infeasibility
    assert found is not None and found.kind == "dump_points", allocation.message
    assert "fill zone D2 takes 5 m³ bank and the trucks at D1 haul 30 t/h" in found.sentence
    # 30 t by truck and 5 m3 (10 t) to fill: 40 t of 45.
    assert found.shortfall == pytest.approx(5.0)
