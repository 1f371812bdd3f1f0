"""Sequencing: the allocation's counts as one timeline per vehicle (decision #101).

Block by block, a vehicle that stands at a new face moves there at the block's start (priced by
``instance.travel_time_s[(from, to)]``, from the face it last stood at or its own id for its
start), then runs the block's cycles, grouped by candidate so that cycles to one dump point follow
each other. Between blocks with work it waits for the next one to begin: the allocation budgets
each block on its own, so starting early would borrow time the next block's move may need. The
allocation's move reserve is the longest travel into the face, so the real move always fits. At a
truck stand a cycle's bucket waits for a truck under the rules the simulation plays
(``truck_pacing.py``), and the wait is a planned, paid wait on the timeline (decision #811).

Each cycle lasts its candidate's time at the face's advance when it runs (``instance.advance_tables``),
and burns its fuel there: the face's dug volume is counted block by block over every vehicle (one
loader per face and block), so the schedule, the plan's rows and its money read one figure. The
allocation prices a block at the advance an earlier pass placed there (``advance_pricing.py``); a
block that overflows all the same is reported by :func:`lay_out`, and refused by :func:`sequence`.
"""

from __future__ import annotations

from dataclasses import dataclass

from worksite_engine.scheduling.allocation import Allocation
from worksite_engine.scheduling.allocation_model import SECONDS_PER_HOUR
from worksite_engine.scheduling.instance import PlanInputError, PlanInstance
from worksite_engine.scheduling.timeline import TimelineEvent, VehicleTimeline
from worksite_engine.scheduling.truck_pacing import truck_pacers

OVERRUN_TOLERANCE_S = 1e-6


class SequencingError(RuntimeError):
    """The counts do not fit their blocks: a fault in the allocation, never the user's input."""


@dataclass(frozen=True)
class BlockOverrun:
    """A vehicle's block whose move and cycles, timed at the face's advance, end past the block."""

    vehicle_id: str
    block: int
    over_s: float


def travel_s(instance: PlanInstance, from_id: str, to_id: str) -> float:
    travel = instance.travel_time_s.get((from_id, to_id))
    if travel is None:
        raise PlanInputError(
            f"the plan moves a loader from {from_id} to {to_id}, but travel_time_s has no time for that move: add it"
        )
    return travel


@dataclass(frozen=True)
class PlacedCycle:
    """A cycle as laid out: its block, its event, and how long its loader then waited for a truck."""

    block: int
    event: TimelineEvent
    truck_wait_s: float


@dataclass(frozen=True)
class Schedule:
    """The allocation laid out: timelines, the blocks that overflow, and each cycle with its block."""

    timelines: tuple[VehicleTimeline, ...]
    overruns: tuple[BlockOverrun, ...]
    cycles: tuple[PlacedCycle, ...]  # every vehicle's, in the order their buckets were ready


def sequence(instance: PlanInstance, allocation: Allocation) -> tuple[VehicleTimeline, ...]:
    """One :class:`VehicleTimeline` per vehicle of the fleet (empty for a vehicle with no work)."""
    laid = lay_out(instance, allocation)
    if laid.overruns:
        worst = max(laid.overruns, key=lambda o: o.over_s)
        raise SequencingError(f"{worst.vehicle_id}'s block {worst.block} runs {worst.over_s:.1f} s past its end")
    return laid.timelines


def dug_before_m3(instance: PlanInstance, allocation: Allocation) -> dict[tuple[str, int], float]:
    """Bank m^3 each face has given up before each block begins, over every vehicle's counts."""
    by_id = {c.candidate_id: c for c in instance.candidates}
    per_block: dict[tuple[str, int], float] = {}
    for (_, cid, b), k in allocation.cycle_counts.items():
        c = by_id[cid]
        per_block[c.face_id, b] = per_block.get((c.face_id, b), 0.0) + k * c.bank_m3_per_cycle
    before: dict[tuple[str, int], float] = {}
    for face in instance.faces:
        dug = 0.0
        for b in range(instance.constraints.block_count):
            before[face.face_id, b] = dug
            dug += per_block.get((face.face_id, b), 0.0)
    return before


def lay_out(instance: PlanInstance, allocation: Allocation) -> Schedule:
    """The timelines at the faces' advance, and the blocks they overflow (none: the allocation is a schedule).

    Block by block, the vehicles' cycles are laid out together in the order their buckets are
    ready, so that a truck stand's trucks (``truck_pacing.py``) take them in time order: a loader
    whose bucket finds no truck waits at the dump point until one stands there.
    """
    if not allocation.ok:
        raise ValueError(f"the allocation is {allocation.status}, not a plan: {allocation.message}")
    shift = instance.constraints
    by_id = {c.candidate_id: c for c in instance.candidates}
    dug = dug_before_m3(instance, allocation)  # advanced in place as the cycles are laid out
    pacers = truck_pacers(instance)
    order = [v.vehicle_id for v in instance.vehicles]
    events: dict[str, list[TimelineEvent]] = {v: [] for v in order}
    position = {v: v for v in order}
    overruns: list[BlockOverrun] = []
    cycles: list[PlacedCycle] = []
    blocks = sorted({b for (_, _, b) in allocation.cycle_counts} | {b for (_, b) in allocation.stands})
    for b in blocks:
        block_start_s = b * shift.block_length_h * SECONDS_PER_HOUR
        block_end_s = block_start_s + shift.block_hours(b) * SECONDS_PER_HOUR
        now: dict[str, float] = {}
        pending: dict[str, list[str]] = {}
        for v in order:
            if (
                not any(vid == v and bb == b for (vid, _, bb) in allocation.cycle_counts)
                and (v, b) not in allocation.stands
            ):
                continue
            mine = events[v]
            now[v] = block_start_s
            if mine and mine[-1].end_s < block_start_s:
                mine.append(TimelineEvent("wait", mine[-1].end_s, block_start_s))
            elif mine:  # the last block overran (reported below): this one starts when it ends
                now[v] = mine[-1].end_s
            face = allocation.stands.get((v, b))
            block_cycles = sorted(
                (cid, k) for (vid, cid, bb), k in allocation.cycle_counts.items() if vid == v and bb == b
            )
            faces = {by_id[cid].face_id for cid, _ in block_cycles}
            if face is None or faces - {face}:
                raise SequencingError(f"{v} runs cycles at {sorted(faces)} in block {b} but stands at {face}")
            if face != position[v]:
                duration = travel_s(instance, position[v], face)
                mine.append(TimelineEvent("move", now[v], now[v] + duration, from_id=position[v], to_id=face))
                now[v] += duration
                position[v] = face
            pending[v] = [cid for cid, count in block_cycles for _ in range(count)]
        while any(pending.values()):
            # The bucket ready first goes first: each face has one loader a block, so its advance is its own.
            ready = {
                v: now[v] + instance.figures_at(by_id[cids[0]], dug[position[v], b])[0]
                for v, cids in pending.items()
                if cids
            }
            v = min(ready, key=lambda vid: (ready[vid], order.index(vid)))
            candidate = by_id[pending[v].pop(0)]
            face = position[v]
            removed = dug[face, b]
            time_s, fuel_g = instance.figures_at(candidate, removed)
            event = TimelineEvent(
                "cycle",
                now[v],
                now[v] + time_s,
                candidate_id=candidate.candidate_id,
                fuel_g=fuel_g,
                removed_bank_m3=removed,
            )
            events[v].append(event)
            now[v] = event.end_s
            dug[face, b] = removed + candidate.bank_m3_per_cycle
            pacer = pacers.get(candidate.dump_id)
            into_truck_s = pacer.dump_s(event.end_s, candidate.payload_kg) if pacer is not None else None
            waited_s = 0.0
            if into_truck_s is not None and into_truck_s > event.end_s + OVERRUN_TOLERANCE_S:
                events[v].append(TimelineEvent("wait", event.end_s, into_truck_s))
                waited_s = into_truck_s - event.end_s
                now[v] = into_truck_s
            cycles.append(PlacedCycle(b, event, waited_s))
        for v, end_s in now.items():
            if end_s > block_end_s + OVERRUN_TOLERANCE_S:
                overruns.append(BlockOverrun(v, b, end_s - block_end_s))
    timelines = tuple(VehicleTimeline(v, tuple(events[v])) for v in order)
    return Schedule(timelines, tuple(overruns), tuple(cycles))
