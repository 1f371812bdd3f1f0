"""Baseline dispatchers: rules that pick a free loader's next cycle, to measure the plan against.

The shift simulation asks a dispatcher whenever a vehicle is free; the dispatcher sees the site
through :class:`SiteView` (what is left, who queues where, how far things are) and answers with a
candidate cycle or ``None`` (release the vehicle). Only cycles the view calls feasible are offered:
material left at the face, room at a fill, an unmet goal served, and time in the shift to finish.
So every dispatcher stops at the goals and at the shift's end (decision #110); the rules are decision #114.
"""

from __future__ import annotations

from typing import Protocol

from worksite_engine.scheduling.instance import CandidateCycle, PlanInstance, Vehicle


class SiteView(Protocol):
    """The site as a dispatcher may read it at the moment it decides."""

    @property
    def instance(self) -> PlanInstance: ...

    @property
    def now_s(self) -> float: ...

    def location(self, vehicle_id: str) -> str:
        """The face the vehicle stands at, or its own id before its first cycle."""
        ...

    def travel_s(self, from_id: str, to_id: str) -> float: ...

    def feasible(self, vehicle: Vehicle) -> tuple[CandidateCycle, ...]:
        """The vehicle's candidates it could start now and that still serve an unmet goal."""
        ...

    def face_queue(self, face_id: str) -> int:
        """Loaders digging at the face, queued for it, or on their way to it."""
        ...

    def dump_queue(self, dump_id: str) -> int:
        """Loaders in a cycle to the dump point or standing at it waiting for a truck."""
        ...


class Dispatcher(Protocol):
    name: str

    def choose(self, view: SiteView, vehicle: Vehicle) -> CandidateCycle | None: ...


class NearestFaceDispatcher:
    """Greedy: the closest face (by travel time from where the loader stands) that serves an unmet goal.

    At that face, the shortest cycle; ties go to the candidate listed first in the instance. It is
    what an operator without a dispatcher does: keep digging where you are while it pays a goal.
    """

    name = "nearest_face"

    def choose(self, view: SiteView, vehicle: Vehicle) -> CandidateCycle | None:
        here = view.location(vehicle.vehicle_id)
        options = view.feasible(vehicle)
        if not options:
            return None
        return min(options, key=lambda c: (view.travel_s(here, c.face_id), c.cycle_time_s))


class ShortestQueueDispatcher:
    """OpenMines' ``SQDispatcher`` turned round for loaders: the face with the shortest queue.

    OpenMines (a mining fleet simulator on SimPy) sends each truck to the load site with the fewest
    trucks queued there plus heading there, and to the dump with the fewest the same way. Here the
    loader is the mobile unit: the face with the fewest loaders digging, queued or heading there;
    among its cycles the dump point with the fewest loaders bound for it; then the nearer, then the
    shorter cycle.
    """

    name = "shortest_queue"

    def choose(self, view: SiteView, vehicle: Vehicle) -> CandidateCycle | None:
        here = view.location(vehicle.vehicle_id)
        options = view.feasible(vehicle)
        if not options:
            return None
        return min(
            options,
            key=lambda c: (
                view.face_queue(c.face_id),
                view.dump_queue(c.dump_id),
                view.travel_s(here, c.face_id),
                c.cycle_time_s,
            ),
        )


def fixed_assignment(instance: PlanInstance) -> dict[str, CandidateCycle]:
    """Round-robin: each vehicle in fleet order takes the goal with the fewest vehicles so far, then
    that goal's face with the fewest, then the shortest cycle from it to one of the goal's dumps.

    Goals before faces, so that a fleet at least as large as the goal list serves every goal. Ties go
    to the goal, face and candidate listed first. A vehicle whose machine model serves no goal gets none.
    """
    goal_load = {g.goal_id: 0 for g in instance.goals}
    face_load = {f.face_id: 0 for f in instance.faces}
    assignment: dict[str, CandidateCycle] = {}
    for vehicle in instance.vehicles:
        options = {g.goal_id: _serving(instance, vehicle, g.goal_id) for g in instance.goals}
        goals = [g.goal_id for g in instance.goals if options[g.goal_id]]
        if not goals:
            continue
        goal_id = min(goals, key=lambda g: goal_load[g])  # min keeps the first of equals
        face_id = min((c.face_id for c in options[goal_id]), key=lambda f: face_load[f])
        goal_load[goal_id] += 1
        face_load[face_id] += 1
        assignment[vehicle.vehicle_id] = min(
            (c for c in options[goal_id] if c.face_id == face_id), key=lambda c: c.cycle_time_s
        )
    return assignment


def _serving(instance: PlanInstance, vehicle: Vehicle, goal_id: str) -> list[CandidateCycle]:
    goal = next(g for g in instance.goals if g.goal_id == goal_id)
    return [
        c
        for c in instance.candidates_for(vehicle)
        if instance.face(c.face_id).region_id == goal.region_id and c.dump_id in goal.dump_ids
    ]


class FixedAssignmentDispatcher:
    """Each vehicle runs one candidate all shift (:func:`fixed_assignment`), until it is infeasible.

    The static allocation a site runs without a plan: a loader per goal and face, no rebalancing.
    When its face is empty, its fill is full or its goal is met, the vehicle is released.
    """

    name = "fixed_assignment"

    def choose(self, view: SiteView, vehicle: Vehicle) -> CandidateCycle | None:
        mine = fixed_assignment(view.instance).get(vehicle.vehicle_id)
        if mine is None:
            return None
        return mine if mine in view.feasible(vehicle) else None


BASELINES: tuple[Dispatcher, ...] = (NearestFaceDispatcher(), ShortestQueueDispatcher(), FixedAssignmentDispatcher())
