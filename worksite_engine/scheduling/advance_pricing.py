"""Allocations priced at each face's advance block by block, passed again until the schedule fits.

A cycle's time and fuel change as its face is dug (``advance_table.py``), and sequencing times each
cycle at the face's advance when it runs. The allocation is linear: it cannot price a cycle by the
volume dug before it, which its own counts decide. So it is solved in passes:

1. each candidate at its mean over the volume the goals ask of its face (the instance as built);
2. each (candidate, block) at the figures the last pass's schedule gives it there: the mean of its
   cycles in that block, or, in a block where it ran none, its figures at the face's advance when
   the block begins. Once a face's block has overrun, its prices only rise (the larger of its last
   price and the new figure), so the passes settle; elsewhere a price follows the schedule down as
   well as up, so the allocation's cost stays near its rows' (within 1.5 % on the held-out site,
   against 2.4 % when every price only rose);
3. until the schedule of a pass, timed at the advance, fits every block (``lay_out``'s overruns).

A cycle's price in a block includes the time its loader then waits for a truck (``truck_pacing.py``):
the allocation's haul row caps a block's tonnes at the stand's rate, but trucks that come and go
take buckets only as they stand there, so a block at that cap overruns unless its waits are budgeted.

The cost limit is applied once the prices have settled without it: the first pass's prices are not
what the plan pays, and a limit judged on them refuses plans that fit it (the diagnosis then names
the cost of the settled allocation).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace

from worksite_engine.scheduling.allocation import Allocation, allocate
from worksite_engine.scheduling.allocation_model import SECONDS_PER_HOUR
from worksite_engine.scheduling.instance import PlanInstance
from worksite_engine.scheduling.sequencing import dug_before_m3, lay_out
from worksite_engine.scheduling.shift_money import IDLE_FUEL_G_PER_S

# Passes after the first: the held-out test site settles in 3-5, the generated site's truck-paced
# stands (waits priced in, decision #812) in 7; ten leaves room, and each pass is one allocation
# solve (about a second on those sites).
MAX_REPRICING_PASSES = 10

Reprice = Callable[[PlanInstance, Allocation], PlanInstance]


def block_figures(
    instance: PlanInstance,
    allocation: Allocation,
    floor: PlanInstance | None = None,
    held: frozenset[tuple[str, int]] = frozenset(),
) -> dict[tuple[str, int], tuple[float, float]]:
    """Every (candidate, block)'s figures under ``allocation``'s schedule; in a (face, block) of ``held``
    at least ``floor``'s prices."""
    shift = instance.constraints
    dug = dug_before_m3(instance, allocation)
    ran: dict[tuple[str, int], list[tuple[float, float]]] = {}
    for placed in lay_out(instance, allocation).cycles:
        event = placed.event
        assert event.candidate_id is not None and event.fuel_g is not None
        # A cycle holds its loader until its bucket is in a truck: the allocation budgets and pays
        # that wait with the cycle (decision #812), at idle fuel.
        held_s = event.duration_s + placed.truck_wait_s
        fuel_g = event.fuel_g + placed.truck_wait_s * IDLE_FUEL_G_PER_S
        ran.setdefault((event.candidate_id, placed.block), []).append((held_s, fuel_g))
    out: dict[tuple[str, int], tuple[float, float]] = {}
    for c in instance.candidates:
        for b in range(shift.block_count):
            cycles = ran.get((c.candidate_id, b))
            if cycles:
                figures = (sum(t for t, _ in cycles) / len(cycles), sum(f for _, f in cycles) / len(cycles))
            else:
                figures = instance.figures_at(c, dug[c.face_id, b])
            if floor is not None and (c.face_id, b) in held and (c.candidate_id, b) in floor.block_figures:
                low = floor.block_figures[c.candidate_id, b]
                figures = (max(figures[0], low[0]), max(figures[1], low[1]))
            out[c.candidate_id, b] = figures
    return out


def allocate_along_advance(first: PlanInstance, reprice: Reprice) -> tuple[PlanInstance, Allocation, int]:
    """The allocation whose schedule fits its blocks at the faces' advance, its instance, and the passes run.

    ``reprice(instance, allocation)`` gives the next pass's instance (its candidates' own figures
    over what ``allocation`` digs); this module adds the block prices.
    """
    limit = first.constraints.max_operating_cost
    free = replace(first, constraints=replace(first.constraints, max_operating_cost=None))
    instance, allocation, passes = _settle(free, allocate(free), reprice, first_pass=True)
    if limit is None:
        return instance, allocation, passes
    limited = replace(instance, constraints=first.constraints)
    if not allocation.ok:  # short of material, dump room or hours whatever the money: that is the reason
        return limited, allocate(limited), passes + 1
    settled, result, more = _settle(limited, allocate(limited), reprice, first_pass=False)
    return settled, result, passes + 1 + more


def _settle(
    instance: PlanInstance, allocation: Allocation, reprice: Reprice, *, first_pass: bool
) -> tuple[PlanInstance, Allocation, int]:
    """Reprice and allocate again until a pass's schedule fits: that pass; else the last that fitted, else why not.

    On the first pass (whole-face prices) a fitting schedule is priced again all the same: its
    faces are priced over more volume than it digs.
    """
    fitting: tuple[PlanInstance, Allocation] | None = None
    passes = 0
    held: frozenset[tuple[str, int]] = frozenset()  # (face, block)s that have overrun: their prices only rise
    while allocation.ok:
        overruns = lay_out(instance, allocation).overruns
        if not overruns:
            fitting = (instance, allocation)
            if not first_pass:
                return instance, allocation, passes
        if passes >= MAX_REPRICING_PASSES:
            break
        held |= {(allocation.stands[o.vehicle_id, o.block], o.block) for o in overruns}
        following = replace(reprice(instance, allocation), constraints=instance.constraints)
        floor = None if first_pass else instance
        following = replace(following, block_figures=block_figures(following, allocation, floor, held))
        instance, allocation, first_pass = following, allocate(following), False
        passes += 1
    if fitting is not None:
        return fitting[0], fitting[1], passes
    if not allocation.ok:
        return instance, allocation, passes
    worst = max(lay_out(instance, allocation).overruns, key=lambda o: o.over_s)
    block_s = instance.constraints.block_hours(worst.block) * SECONDS_PER_HOUR
    message = (
        f"after {passes + 1} allocations priced along the faces' advance, {worst.vehicle_id}'s block "
        f"{worst.block + 1} still runs {worst.over_s:.0f} s past its {block_s:.0f} s: use shorter blocks or more "
        "advance points"
    )
    return instance, replace(allocation, status="failed", message=message), passes
