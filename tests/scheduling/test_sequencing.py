"""Timelines from the allocation keep to the shift, the blocks and the travel times."""

from __future__ import annotations

from dataclasses import replace

import pytest

from benchmarks.generated_site import generated_site
from tests.scheduling.problems import tiny_instance
from worksite_engine.scheduling.advance_pricing import allocate_along_advance
from worksite_engine.scheduling.allocation import Allocation, allocate
from worksite_engine.scheduling.instance import PlanInputError, PlanInstance
from worksite_engine.scheduling.sequencing import sequence
from worksite_engine.scheduling.timeline import VehicleTimeline


def check_timelines(instance: PlanInstance, allocation: Allocation, timelines: tuple[VehicleTimeline, ...]) -> None:
    shift = instance.constraints
    block_s = shift.block_length_h * 3600.0
    by_id = {c.candidate_id: c for c in instance.candidates}
    assert [t.vehicle_id for t in timelines] == [v.vehicle_id for v in instance.vehicles]
    for timeline in timelines:
        v = timeline.vehicle_id
        position = v
        faces_by_block: dict[int, list[str]] = {}
        for event in timeline.events:
            assert 0.0 <= event.start_s <= event.end_s <= shift.shift_length_h * 3600.0 + 1e-6
            if event.kind != "wait":
                # Work stays inside one block.
                block = int(event.start_s // block_s + 1e-9)
                assert event.end_s <= (block + 1) * block_s + 1e-6
            if event.kind == "move":
                assert event.from_id == position
                assert event.duration_s == pytest.approx(instance.travel_time_s[event.from_id, event.to_id])
                position = event.to_id
            if event.kind == "cycle":
                c = by_id[event.candidate_id]
                assert c.face_id == position  # digs only where it stands
                assert event.duration_s == pytest.approx(c.cycle_time_s)
                faces_by_block.setdefault(block, []).append(c.candidate_id)
        for block, cids in faces_by_block.items():
            # One face a block, and the cycles of one candidate together.
            assert len({by_id[c].face_id for c in cids}) == 1
            runs = [cid for i, cid in enumerate(cids) if i == 0 or cids[i - 1] != cid]
            assert len(runs) == len(set(runs))
            assert len(cids) == sum(k for (vv, _, b), k in allocation.cycle_counts.items() if vv == v and b == block)


def test_tiny_plan_timelines() -> None:
    instance = tiny_instance(goal_t=45.0)
    allocation = allocate(instance)
    timelines = sequence(instance, allocation)
    check_timelines(instance, allocation, timelines)
    l1 = timelines[0]
    assert l1.events[0].kind == "move" and l1.events[0].from_id == "L1"
    assert sum(len(t.cycles()) for t in timelines) == sum(allocation.cycle_counts.values())
    # A vehicle with work in both blocks waits for the second to begin.
    assert any(e.kind == "wait" and e.end_s == pytest.approx(1800.0) for e in l1.events)


def test_generated_site_timelines_with_moves() -> None:
    # Its stands are truck-paced: one allocation is not priced for the trucks' waits, the plan's passes are.
    instance, allocation, _ = allocate_along_advance(generated_site(shift_h=3.0, goal_share=0.5), lambda i, a: i)
    assert allocation.ok, allocation.message
    timelines = sequence(instance, allocation)
    check_timelines(instance, allocation, timelines)


def hand_allocation() -> Allocation:
    """L1 digs F1 in block 0 and F2 in block 1: one move F1 -> F2 at 1800 s."""
    return Allocation(
        "optimal",
        "by hand",
        "EUR",
        cycle_counts={("L1", "small-F1", 0): 4, ("L1", "small-F2", 1): 3},
        stands={("L1", 0): "F1", ("L1", 1): "F2"},
    )


def test_move_between_faces_is_priced_by_the_travel_table() -> None:
    instance = tiny_instance()
    timelines = sequence(instance, hand_allocation())
    events = timelines[0].events
    assert [e.kind for e in events] == ["move"] + ["cycle"] * 4 + ["wait", "move"] + ["cycle"] * 3
    move = events[6]
    assert (move.from_id, move.to_id, move.start_s, move.end_s) == ("F1", "F2", 1800.0, 1860.0)
    assert events[-1].end_s == pytest.approx(1860.0 + 3 * 480.0)
    assert timelines[1].events == ()


def test_missing_travel_time_is_refused_with_a_sentence() -> None:
    instance = tiny_instance()
    travel = {k: t for k, t in instance.travel_time_s.items() if k != ("F1", "F2")}
    with pytest.raises(PlanInputError, match="from F1 to F2, but travel_time_s has no time"):
        sequence(replace(instance, travel_time_s=travel), hand_allocation())
    with pytest.raises(PlanInputError, match="F1 -> F2, but the plan has no travel time"):
        allocate(replace(instance, travel_time_s=travel))


def test_an_infeasible_allocation_is_not_sequenced() -> None:
    instance = tiny_instance(goal_t=1000.0, shift_h=0.5)
    allocation = allocate(instance)
    with pytest.raises(ValueError, match="infeasible"):
        sequence(instance, allocation)
