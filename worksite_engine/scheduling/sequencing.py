"""Sequencing: the allocation's counts as one timeline per vehicle (decision #101).

Block by block, a vehicle that stands at a new face moves there at the block's start (priced by
``instance.travel_time_s[(from, to)]``, from the face it last stood at or its own id for its
start), then runs the block's cycles, grouped by candidate so that cycles to one dump point follow
each other. Between blocks with work it waits for the next one to begin: the allocation budgets
each block on its own, so starting early would borrow time the next block's move may need. The
allocation's move reserve is the longest travel into the face, so the real move always fits; a
block that overflows all the same is an error in the allocation, and refused.
"""

from __future__ import annotations

from worksite_engine.scheduling.allocation import Allocation
from worksite_engine.scheduling.allocation_model import SECONDS_PER_HOUR
from worksite_engine.scheduling.instance import PlanInputError, PlanInstance
from worksite_engine.scheduling.timeline import TimelineEvent, VehicleTimeline

OVERRUN_TOLERANCE_S = 1e-6


class SequencingError(RuntimeError):
    """The counts do not fit their blocks: a fault in the allocation, never the user's input."""


def travel_s(instance: PlanInstance, from_id: str, to_id: str) -> float:
    travel = instance.travel_time_s.get((from_id, to_id))
    if travel is None:
        raise PlanInputError(
            f"the plan moves a loader from {from_id} to {to_id}, but travel_time_s has no time for that move: add it"
        )
    return travel


def sequence(instance: PlanInstance, allocation: Allocation) -> tuple[VehicleTimeline, ...]:
    """One :class:`VehicleTimeline` per vehicle of the fleet (empty for a vehicle with no work)."""
    if not allocation.ok:
        raise ValueError(f"the allocation is {allocation.status}, not a plan: {allocation.message}")
    shift = instance.constraints
    by_id = {c.candidate_id: c for c in instance.candidates}
    timelines = []
    for vehicle in instance.vehicles:
        v = vehicle.vehicle_id
        events: list[TimelineEvent] = []
        position = v
        work_blocks = sorted(
            {b for (vid, _, b) in allocation.cycle_counts if vid == v}
            | {b for (vid, b) in allocation.stands if vid == v}
        )
        for b in work_blocks:
            block_start_s = b * shift.block_length_h * SECONDS_PER_HOUR
            block_end_s = block_start_s + shift.block_hours(b) * SECONDS_PER_HOUR
            now = block_start_s
            if events and events[-1].end_s < block_start_s:
                events.append(TimelineEvent("wait", events[-1].end_s, block_start_s))
            face = allocation.stands.get((v, b))
            block_cycles = sorted(
                (cid, k) for (vid, cid, bb), k in allocation.cycle_counts.items() if vid == v and bb == b
            )
            faces = {by_id[cid].face_id for cid, _ in block_cycles}
            if face is None or faces - {face}:
                raise SequencingError(f"{v} runs cycles at {sorted(faces)} in block {b} but stands at {face}")
            if face != position:
                duration = travel_s(instance, position, face)
                events.append(TimelineEvent("move", now, now + duration, from_id=position, to_id=face))
                now += duration
                position = face
            for cid, count in block_cycles:
                for _ in range(count):
                    end = now + by_id[cid].cycle_time_s
                    events.append(TimelineEvent("cycle", now, end, candidate_id=cid))
                    now = end
            if now > block_end_s + OVERRUN_TOLERANCE_S:
                raise SequencingError(f"{v}'s block {b} takes {now - block_start_s:.1f} s, past its end")
        timelines.append(VehicleTimeline(v, tuple(events)))
    return tuple(timelines)
