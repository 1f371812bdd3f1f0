"""The baseline dispatchers: each meets the goals of an easy site and stops there, and each rule shows."""

from __future__ import annotations

import pytest

from tests.scheduling.shift_factories import EXACT, PAYLOAD_KG, site, timeline
from tests.scheduling.test_shift_simulation import overlaps_at_faces
from worksite_engine.scheduling.dispatchers import (
    BASELINES,
    FixedAssignmentDispatcher,
    NearestFaceDispatcher,
    ShortestQueueDispatcher,
    fixed_assignment,
)
from worksite_engine.scheduling.shift_outcome import ShiftSimulationResult
from worksite_engine.scheduling.shift_simulation import SimulationOptions, simulate_dispatcher, simulate_policies


def first_faces(result: ShiftSimulationResult) -> dict[str, str | None]:
    firsts: dict[str, str | None] = {}
    for event in result.events:
        if event.kind == "cycle":
            firsts.setdefault(event.vehicle_id, event.face_id)
    return firsts


@pytest.mark.parametrize("dispatcher", BASELINES, ids=lambda d: d.name)
@pytest.mark.parametrize("options", [EXACT, SimulationOptions()], ids=["exact", "varied"])
def test_baselines_meet_easy_goals_and_stop_there(dispatcher, options) -> None:
    instance = site(goal_t=60.0)
    result = simulate_dispatcher(instance, dispatcher, seed=5, options=options)
    assert result.goals_met()
    for goal in result.goals:
        # Cycles underway count against the goal, so at most one bucket is in flight past it.
        assert goal.achieved_tonnes < goal.goal_tonnes + PAYLOAD_KG / 1000.0
        assert goal.planned_tonnes is None
    assert result.end_s < 0.5 * 7200.0  # released long before the shift's end
    assert not overlaps_at_faces(result.events)


@pytest.mark.parametrize("dispatcher", BASELINES, ids=lambda d: d.name)
def test_baselines_stop_at_the_shift_end(dispatcher) -> None:
    instance = site(goal_t=10_000.0, shift_h=1.0)
    result = simulate_dispatcher(instance, dispatcher, seed=1)
    assert not result.goals_met()
    assert result.end_s <= 3600.0 * 1.05  # a cycle started in time may run a little over on a slow draw
    assert all(e.start_s + 50.0 <= 3600.0 + 1e-9 for e in result.events if e.kind == "cycle")


def test_nearest_face_keeps_both_loaders_on_the_near_face() -> None:
    result = simulate_dispatcher(site(goal_t=60.0), NearestFaceDispatcher(), options=EXACT)
    assert first_faces(result) == {"L1": "F1", "L2": "F1"}
    assert result.vehicles[1].wait_face_s > 0.0


def test_shortest_queue_sends_the_second_loader_where_nobody_is_bound() -> None:
    # L1 takes F1 (all queues empty, nearest). For L2, F1 has L1 heading there; F2 and F3 are empty,
    # but L1 is bound for the truck stand T that F2 also feeds, so F3 (to the fill) wins.
    result = simulate_dispatcher(site(goal_t=60.0), ShortestQueueDispatcher(), options=EXACT)
    assert first_faces(result) == {"L1": "F1", "L2": "F3"}
    first_l2 = next(e for e in result.events if e.vehicle_id == "L2" and e.kind == "cycle")
    assert first_l2.start_s == 130.0  # straight there, no queue


def test_fixed_assignment_is_round_robin_over_goals_then_faces() -> None:
    instance = site(vehicles=4)
    chosen = {v: c.candidate_id for v, c in fixed_assignment(instance).items()}
    assert chosen == {"L1": "F1-T", "L2": "F3-Z", "L3": "F2-T", "L4": "F3-Z"}
    result = simulate_dispatcher(site(goal_t=60.0), FixedAssignmentDispatcher(), options=EXACT)
    assert {e.candidate_id for e in result.events if e.kind == "cycle" and e.vehicle_id == "L1"} == {"F1-T"}


def test_baselines_reproduce_for_a_seed() -> None:
    instance = site(goal_t=150.0, truck_count=2, haul_rate_t_per_h=200.0)
    for dispatcher in BASELINES:
        assert simulate_dispatcher(instance, dispatcher, seed=9) == simulate_dispatcher(instance, dispatcher, seed=9)


def test_the_plan_and_the_baselines_on_one_site() -> None:
    instance = site(goal_t=60.0)
    plans = (timeline(instance, "L1", [("F1-T", 15)]), timeline(instance, "L2", [("F3-Z", 15)]))
    results = simulate_policies(instance, plans, seed=2, options=EXACT)
    assert set(results) == {"plan", "plan_early_start", "nearest_face", "shortest_queue", "fixed_assignment"}
    assert results["plan"].goals_met()
    for name, result in results.items():
        summary = f"{result.achieved_tonnes:.0f} t, {result.fuel_l:.2f} L, {result.cost:.2f} EUR"
        print(f"{name}: {summary}, end {result.end_s:.0f} s")
