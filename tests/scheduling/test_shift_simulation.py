"""The shift simulation playing the plan: exactness, face exclusivity, trucks, seeds, fuel and money."""

from __future__ import annotations

import dataclasses
import math
from collections import defaultdict

import pytest

from tests.scheduling.shift_factories import CYCLE_S, EXACT, FUEL_G, PAYLOAD_KG, site, timeline
from worksite_engine.scheduling.instance import DIESEL_CO2_KG_PER_L, DIESEL_DENSITY_KG_PER_L, PlanInputError
from worksite_engine.scheduling.shift_outcome import (
    IDLE_MEDIUM_MAX_S,
    IDLE_SHORT_MAX_S,
    SimEvent,
    classify_idle,
    idle_spells_s,
)
from worksite_engine.scheduling.shift_simulation import SimulationOptions, simulate_plan
from worksite_engine.scheduling.timeline import TimelineEvent, VehicleTimeline
from worksite_engine.scheduling.variation import sample_time_s


def overlaps_at_faces(events: tuple[SimEvent, ...]) -> list[tuple[SimEvent, SimEvent]]:
    by_face: dict[str, list[SimEvent]] = defaultdict(list)
    for event in events:
        if event.kind == "cycle" and event.face_id is not None:
            by_face[event.face_id].append(event)
    clashes = []
    for cycles in by_face.values():
        cycles.sort(key=lambda e: e.start_s)
        clashes += [(a, b) for a, b in zip(cycles, cycles[1:], strict=False) if b.start_s < a.end_s - 1e-9]
    return clashes


def test_zero_variation_ample_trucks_reproduces_the_plan_exactly() -> None:
    instance = site()
    plans = (timeline(instance, "L1", [("F1-T", 30)]), timeline(instance, "L2", [("F3-Z", 20)]))
    result = simulate_plan(instance, plans, seed=3, options=EXACT)
    assert result.planned_tonnes == 50 * PAYLOAD_KG / 1000.0
    assert result.achieved_tonnes == result.planned_tonnes
    for goal in result.goals:
        assert goal.achieved_tonnes == goal.planned_tonnes
    planned = sorted((e.start_s, e.end_s) for t in plans for e in t.events)
    simulated = sorted((e.start_s, e.end_s) for e in result.events)
    assert simulated == planned  # no waits, every event on the plan's clock
    assert all(v.max_start_lateness_s == 0.0 and v.end_lateness_s == 0.0 for v in result.vehicles)
    assert result.idle_s == 0.0


def test_a_face_serves_one_loader_at_a_time() -> None:
    instance = site()
    # Both loaders planned on F1 at once: the plan is infeasible, so the second one must queue.
    plans = (timeline(instance, "L1", [("F1-T", 20)]), timeline(instance, "L2", [("F1-T", 20)]))
    for seed in range(3):
        result = simulate_plan(instance, plans, seed=seed, options=SimulationOptions())
        assert not overlaps_at_faces(result.events)
        assert sum(v.wait_face_s for v in result.vehicles) > 0.0
        assert result.achieved_tonnes == result.planned_tonnes  # the shift is long enough for both
        assert max(v.max_start_lateness_s for v in result.vehicles) > 10 * CYCLE_S


def test_too_few_trucks_make_loaders_wait_and_production_drop() -> None:
    plans_for = lambda inst: (timeline(inst, "L1", [("F1-T", 170)]),)  # noqa: E731 - 170 x 40 s fills 2 h
    ample = site(vehicles=1, goal_t=1000.0)
    short = site(vehicles=1, goal_t=1000.0, truck_count=1, haul_rate_t_per_h=50.0)
    rich = simulate_plan(ample, plans_for(ample), options=EXACT)
    poor = simulate_plan(short, plans_for(short), options=EXACT)
    assert rich.achieved_tonnes == rich.planned_tonnes == 680.0
    assert rich.vehicles[0].wait_truck_s == 0.0
    # One 28 t truck takes 7 buckets, then is away 28 t / 50 t/h = 2016 s. The loader digs its next
    # bucket while the truck is away and waits with it full, so after the first load (at 20 + 7 x 40 s)
    # a load leaves every 2016 + 6 x 40 s.
    stand = poor.stands[0]
    assert stand.away_s == pytest.approx(2016.0)
    loads = 1 + math.floor((7200.0 - 300.0) / 2256.0)
    assert stand.loads_hauled == loads == 4
    assert poor.achieved_tonnes == pytest.approx(loads * 28.0)
    assert poor.vehicles[0].wait_truck_s > 0.5 * 7200.0
    assert poor.achieved_tonnes < 0.25 * rich.achieved_tonnes
    assert poor.stands[0].loader_wait_s == poor.vehicles[0].wait_truck_s
    waited_s = poor.vehicles[0].wait_truck_s
    print(f"trucks: ample {rich.achieved_tonnes:.0f} t, 1 truck {poor.achieved_tonnes:.0f} t, waits {waited_s:.0f} s")


def test_trucks_wait_when_the_loaders_are_slow() -> None:
    instance = site(vehicles=1, truck_count=5, haul_rate_t_per_h=2000.0)
    result = simulate_plan(instance, (timeline(instance, "L1", [("F1-T", 100)]),), options=EXACT)
    assert result.truck_wait_s > 0.0
    assert result.stands[0].trucks_waited > 0
    assert result.vehicles[0].wait_truck_s == 0.0
    loads = result.stands[0].loads_hauled
    assert loads == 100 // 7  # full trucks left; the last part-loaded one is still standing


def test_the_seed_reproduces_a_run_and_another_seed_does_not() -> None:
    instance = site(truck_count=2, haul_rate_t_per_h=150.0)
    plans = (timeline(instance, "L1", [("F1-T", 40), ("F2-T", 40)]), timeline(instance, "L2", [("F2-T", 40)]))
    a = simulate_plan(instance, plans, seed=11)
    b = simulate_plan(instance, plans, seed=11)
    c = simulate_plan(instance, plans, seed=12)
    assert a == b
    assert a.events != c.events


def test_variation_keeps_the_mean_and_the_spread() -> None:
    import numpy as np

    rng = np.random.default_rng(0)
    draws = [sample_time_s(rng, 40.0, 0.1) for _ in range(20_000)]
    assert np.mean(draws) == pytest.approx(40.0, rel=0.005)
    assert np.std(draws) / np.mean(draws) == pytest.approx(0.1, rel=0.03)
    assert sample_time_s(rng, 40.0, 0.0) == 40.0


def test_an_empty_face_cannot_be_dug_and_a_full_fill_takes_no_more() -> None:
    # F3 holds 9 m3 = 4.5 buckets; Z would take more. Ten planned cycles: 4 full, 1 half, 5 skipped.
    instance = site(face_bank_m3=9.0, vehicles=1)
    result = simulate_plan(instance, (timeline(instance, "L1", [("F3-Z", 10)]),), options=EXACT)
    assert result.achieved_tonnes == pytest.approx(4.5 * PAYLOAD_KG / 1000.0)
    assert result.vehicles[0].cycles_skipped == 5
    filled = site(fill_m3=5.0, vehicles=1)
    result = simulate_plan(filled, (timeline(filled, "L1", [("F3-Z", 10)]),), options=EXACT)
    assert result.achieved_tonnes == pytest.approx(2.5 * PAYLOAD_KG / 1000.0)


def test_no_cycle_starts_that_cannot_end_in_the_shift() -> None:
    instance = site(vehicles=1, shift_h=0.5)  # 1800 s: the 20 s move and 44 cycles of 40 s
    result = simulate_plan(instance, (timeline(instance, "L1", [("F1-T", 60)]),), options=EXACT)
    assert result.vehicles[0].cycles_run == 44
    assert result.vehicles[0].cycles_skipped == 16
    assert result.end_s <= 1800.0


def test_fuel_emissions_and_money_follow_the_stated_rules() -> None:
    instance = site(vehicles=1)
    plans = (timeline(instance, "L1", [("F1-T", 10)]),)
    result = simulate_plan(instance, plans, options=EXACT)
    v = result.vehicles[0]
    move_fuel_g = 20.0 * (3 * FUEL_G) / (40.0 + 45.0 + 50.0)  # the mean rate over the model's candidates
    assert v.fuel_g == pytest.approx(10 * FUEL_G + move_fuel_g)
    assert v.fuel_l == pytest.approx(v.fuel_g / 1000.0 / DIESEL_DENSITY_KG_PER_L)
    assert v.co2_kg == pytest.approx(v.fuel_l * DIESEL_CO2_KG_PER_L)
    assert v.active_h == pytest.approx((20.0 + 400.0) / 3600.0)
    assert v.cost == pytest.approx(v.fuel_l * 1.5 + v.active_h * 120.0)
    cycle_cost = FUEL_G / 1000.0 / DIESEL_DENSITY_KG_PER_L * 1.5 + CYCLE_S / 3600 * 120
    move_cost = move_fuel_g / 1000.0 / DIESEL_DENSITY_KG_PER_L * 1.5 + 20.0 / 3600 * 120
    # The plan's money by the simulation's rule: replayed exactly, the two are the same money.
    assert result.planned_cost == pytest.approx(10 * cycle_cost + move_cost)
    assert result.planned_cost == pytest.approx(v.cost)


def test_idle_burns_idle_fuel_and_is_paid() -> None:
    instance = site(vehicles=1)
    late_start = VehicleTimeline(
        "L1",
        (
            TimelineEvent("wait", 0.0, 600.0),
            TimelineEvent("move", 600.0, 620.0, from_id="L1", to_id="F1"),
            TimelineEvent("cycle", 620.0, 660.0, candidate_id="F1-T"),
        ),
    )
    asap = simulate_plan(instance, (late_start,), options=SimulationOptions(0.0, 0.0, 0.0, hold_to_plan=False))
    held = simulate_plan(instance, (late_start,), options=EXACT)  # the plan's own clock, the default
    assert asap.policy == "plan_early_start" and held.policy == "plan"
    assert asap.vehicles[0].idle.total_s == 0.0 and asap.end_s == 60.0
    assert held.vehicles[0].wait_plan_s == 600.0 and held.vehicles[0].idle.medium_count == 1
    assert held.fuel_g - asap.fuel_g == pytest.approx(600.0 * 3.0 * 0.835 / 3.6)
    assert held.cost > asap.cost


def test_bad_timelines_are_refused() -> None:
    instance = site()
    with pytest.raises(PlanInputError, match="not in the fleet"):
        simulate_plan(instance, (VehicleTimeline("X9", ()),))
    with pytest.raises(PlanInputError, match="two timelines"):
        simulate_plan(instance, (timeline(instance, "L1", [("F1-T", 1)]), timeline(instance, "L1", [("F1-T", 1)])))
    assert math.isfinite(simulate_plan(instance, ()).end_s)
    no_road = dataclasses.replace(instance, travel_time_s={})
    with pytest.raises(PlanInputError, match="no travel time from L1 to F1"):
        # A cycle away from where the vehicle stands, with no planned move: the table must say how far.
        simulate_plan(no_road, (VehicleTimeline("L1", (TimelineEvent("cycle", 0.0, 40.0, candidate_id="F1-T"),)),))


def test_idle_spells_are_merged_and_classified_at_the_stated_thresholds() -> None:
    def wait(kind: str, start_s: float, end_s: float) -> SimEvent:
        return SimEvent("L1", kind, start_s, end_s)

    events = [
        wait("wait_face", 0.0, 60.0),
        wait("wait_truck", 60.0, 130.0),  # back to back with the face wait: one 130 s spell
        SimEvent("L1", "cycle", 130.0, 170.0),
        wait("wait_truck", 170.0, 289.0),  # 119 s
        SimEvent("L1", "move", 289.0, 300.0),
        wait("wait_plan", 300.0, 1200.0),  # exactly 15 min: still medium
        SimEvent("L1", "cycle", 1200.0, 1240.0),
        wait("wait_face", 1240.0, 2141.0),  # 901 s
    ]
    spells = idle_spells_s(events)
    assert spells == [130.0, 119.0, 900.0, 901.0]
    idle = classify_idle(spells)
    assert (idle.short_count, idle.medium_count, idle.long_count) == (1, 2, 1)
    assert (idle.short_s, idle.medium_s, idle.long_s) == (119.0, 1030.0, 901.0)
    assert idle.total_s == sum(spells)
    assert (IDLE_SHORT_MAX_S, IDLE_MEDIUM_MAX_S) == (120.0, 900.0)


def test_queueing_at_a_shared_face_is_short_idle() -> None:
    instance = site()
    plans = (timeline(instance, "L1", [("F1-T", 20)]), timeline(instance, "L2", [("F1-T", 20)]))
    result = simulate_plan(instance, plans, options=EXACT)
    l2 = result.vehicles[1]
    # L2 arrives 10 s after L1 and then waits a cycle (40 s) for every one of its own: short spells only.
    assert l2.idle.short_count > 10 and l2.idle.medium_count == l2.idle.long_count == 0
    assert l2.idle.total_s == l2.wait_face_s


def test_a_stand_without_trucks_takes_nothing() -> None:
    instance = site(vehicles=1, truck_count=0)
    result = simulate_plan(instance, (timeline(instance, "L1", [("F1-T", 5)]),), options=EXACT)
    assert result.achieved_tonnes == 0.0
    assert result.vehicles[0].idle.long_count == 1  # one bucket held until the shift's end


def test_nobody_queues_past_the_shift_end() -> None:
    instance = site(shift_h=1.0)
    # Two loaders planned on one face for 80 cycles each: twice what the hour holds.
    plans = (timeline(instance, "L1", [("F1-T", 80)]), timeline(instance, "L2", [("F1-T", 80)]))
    result = simulate_plan(instance, plans, options=EXACT)
    assert max(e.end_s for e in result.events) <= 3600.0
    assert sum(v.cycles_run for v in result.vehicles) == (3600 - 20) // 40
    assert all(v.active_h <= 1.0 for v in result.vehicles)
