"""Discrete-event simulation of a shift (SimPy): the plan's timelines, or a dispatcher, against queues,
trucks, finite faces and cycle-time variation (decisions #106-#114).

A face serves one loader at a time (a ``simpy.Resource``); a loader that wants a busy face queues.
A cycle takes its material from the face (and room from a fill) when it starts and delivers at its
end; at a truck stand it needs a truck under the bucket, and waits for one if none stands there.
Trucks come and go on their own: loaded until the next bucket would not fit, away for a round trip,
back in the stand's queue. Times are seconds from the shift's start.
"""

from __future__ import annotations

import math
from collections import Counter
from collections.abc import Generator, Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
import simpy

from worksite_engine.scheduling.dispatchers import BASELINES, Dispatcher
from worksite_engine.scheduling.instance import (
    TRUCK_PAYLOAD_KG,
    CandidateCycle,
    PlanInputError,
    PlanInstance,
    Vehicle,
)
from worksite_engine.scheduling.shift_money import (
    IDLE_FUEL_G_PER_S,
    move_fuel_rate_g_per_s,
    planned_fuel_g,
    shift_money,
)
from worksite_engine.scheduling.shift_outcome import (
    KG_PER_TONNE,
    SECONDS_PER_HOUR,
    GoalOutcome,
    ShiftSimulationResult,
    SimEvent,
    TruckVisit,
    stand_outcome,
    vehicle_outcome,
)
from worksite_engine.scheduling.timeline import VehicleTimeline
from worksite_engine.scheduling.truck_pacing import is_paced, stand_payload_kg
from worksite_engine.scheduling.trucks import TruckStand
from worksite_engine.scheduling.variation import CYCLE_TIME_CV, TRAVEL_TIME_CV, TRUCK_TRIP_CV, sample_time_s

Process = Generator[simpy.Event, Any, Any]

# Policy names: the plan replayed on its own clock (each event no earlier than planned), and the same
# timelines with every event started as soon as the vehicle is free, kept as a baseline.
PLAN = "plan"
PLAN_EARLY_START = "plan_early_start"


@dataclass(frozen=True)
class SimulationOptions:
    """How the shift varies and what the trucks are. Zero CVs play every figure exactly as planned."""

    cycle_time_cv: float = CYCLE_TIME_CV
    travel_time_cv: float = TRAVEL_TIME_CV
    truck_trip_cv: float = TRUCK_TRIP_CV
    truck_payload_kg: float = TRUCK_PAYLOAD_KG
    idle_fuel_g_per_s: float = IDLE_FUEL_G_PER_S
    # The plan: True (its own clock) never starts an event before its planned start; False runs
    # each next event as soon as the vehicle is free (planned waits dropped, the queues take their
    # place): the early-start baseline, PLAN_EARLY_START.
    hold_to_plan: bool = True

    def __post_init__(self) -> None:
        for name in ("cycle_time_cv", "travel_time_cv", "truck_trip_cv", "idle_fuel_g_per_s"):
            if getattr(self, name) < 0.0:
                raise PlanInputError(f"{name} is {getattr(self, name)}: give zero or more")
        if not self.truck_payload_kg > 0.0:
            raise PlanInputError(f"truck_payload_kg is {self.truck_payload_kg}: a truck must carry something")


class _Site:
    """The shared state of one run: faces, fills, stands, goals, and the log. Also the dispatchers' view."""

    def __init__(self, instance: PlanInstance, options: SimulationOptions, seed: int) -> None:
        self.env = simpy.Environment()
        self.instance = instance
        self.options = options
        self.shift_end_s = instance.constraints.shift_length_h * SECONDS_PER_HOUR
        self.faces = {f.face_id: simpy.Resource(self.env, capacity=1) for f in instance.faces}
        self.face_left_m3 = {f.face_id: f.bank_volume_m3 for f in instance.faces}
        self.fill_room_m3 = {
            d.dump_id: d.capacity_bank_m3 for d in instance.dumps if d.kind == "fill" and d.capacity_bank_m3 is not None
        }
        # Independent streams per vehicle and per stand, so one vehicle's draws do not shift another's.
        streams = np.random.SeedSequence(seed).spawn(len(instance.vehicles) + len(instance.dumps))
        self.rng = {v.vehicle_id: np.random.default_rng(s) for v, s in zip(instance.vehicles, streams, strict=False)}
        self.stands: dict[str, TruckStand] = {}
        for dump, stream in zip(instance.dumps, streams[len(instance.vehicles) :], strict=True):
            # A truck stand without a truck count or haul rate is served without waiting (trucks not modelled).
            if is_paced(dump):
                self.stands[dump.dump_id] = TruckStand(
                    self.env,
                    dump,
                    stand_payload_kg(dump, options.truck_payload_kg),
                    options.truck_trip_cv,
                    np.random.default_rng(stream),
                )
        self.goal_delivered_t = {g.goal_id: 0.0 for g in instance.goals}
        self.goal_committed_t = {g.goal_id: 0.0 for g in instance.goals}
        self.heading_to_face: Counter[str] = Counter()
        self.bound_for_dump: Counter[str] = Counter()
        self.locations = {v.vehicle_id: v.vehicle_id for v in instance.vehicles}
        self.events: list[SimEvent] = []
        self.skipped: Counter[str] = Counter()
        self.candidates = {c.candidate_id: c for c in instance.candidates}
        region = {f.face_id: f.region_id for f in instance.faces}
        self.serves = {  # the goals each candidate's tonnes can count for, in goal order
            c.candidate_id: [g for g in instance.goals if g.region_id == region[c.face_id] and c.dump_id in g.dump_ids]
            for c in instance.candidates
        }
        self.fuel_rate_g_per_s = {v.vehicle_id: move_fuel_rate_g_per_s(instance, v) for v in instance.vehicles}

    # --- the dispatchers' view -------------------------------------------------------------------
    @property
    def now_s(self) -> float:
        return float(self.env.now)

    def location(self, vehicle_id: str) -> str:
        return self.locations[vehicle_id]

    def travel_s(self, from_id: str, to_id: str) -> float:
        if from_id == to_id:
            return 0.0
        table = self.instance.travel_time_s
        if (from_id, to_id) in table:
            return table[(from_id, to_id)]
        if (to_id, from_id) in table:  # travel is taken as symmetric when only one way is given
            return table[(to_id, from_id)]
        raise PlanInputError(f"no travel time from {from_id} to {to_id}: add it to the instance's travel_time_s")

    def feasible(self, vehicle: Vehicle) -> tuple[CandidateCycle, ...]:
        here = self.locations[vehicle.vehicle_id]
        return tuple(
            c
            for c in self.instance.candidates_for(vehicle)
            if self._has_material(c)
            and self.credit_goal(c, need_unmet=True) is not None
            and self.now_s + self.travel_s(here, c.face_id) + c.cycle_time_s <= self.shift_end_s + 1e-9
        )

    def face_queue(self, face_id: str) -> int:
        face = self.faces[face_id]
        return face.count + len(face.queue) + self.heading_to_face[face_id]

    def dump_queue(self, dump_id: str) -> int:
        return self.bound_for_dump[dump_id]

    # --- material and goals ----------------------------------------------------------------------
    def _has_material(self, candidate: CandidateCycle) -> bool:
        room = self.fill_room_m3.get(candidate.dump_id, math.inf)
        return self.face_left_m3[candidate.face_id] > 1e-9 and room > 1e-9

    def credit_goal(self, candidate: CandidateCycle, *, need_unmet: bool = False) -> str | None:
        """The goal a cycle's tonnes count for: the first it serves that is not yet met (counting cycles underway)."""
        for goal in self.serves[candidate.candidate_id]:
            if self.goal_delivered_t[goal.goal_id] + self.goal_committed_t[goal.goal_id] < goal.tonnes - 1e-9:
                return goal.goal_id
        if need_unmet or not self.serves[candidate.candidate_id]:
            return None
        return self.serves[candidate.candidate_id][0].goal_id

    # --- a vehicle's acts --------------------------------------------------------------------------
    def log(self, vehicle: Vehicle, kind: str, start_s: float, **fields: Any) -> None:
        end_s = self.now_s
        if kind.startswith("wait") and end_s - start_s <= 1e-9:
            return  # no wait happened
        if kind.startswith("wait") and "fuel_g" not in fields:
            fields["fuel_g"] = (end_s - start_s) * self.options.idle_fuel_g_per_s
        self.events.append(SimEvent(vehicle.vehicle_id, kind, start_s, end_s, **fields))

    def hold_until(self, vehicle: Vehicle, until_s: float) -> Process:
        start = self.now_s
        if until_s > start:
            yield self.env.timeout(until_s - start)
            self.log(vehicle, "wait_plan", start)

    def travel(self, vehicle: Vehicle, to_id: str, planned_s: float | None = None) -> Process:
        here = self.locations[vehicle.vehicle_id]
        if here == to_id:
            return
        mean_s = planned_s if planned_s is not None else self.travel_s(here, to_id)
        start = self.now_s
        yield self.env.timeout(sample_time_s(self.rng[vehicle.vehicle_id], mean_s, self.options.travel_time_cv))
        # Travelling burns at the vehicle's mean cycle rate: its cycles are mostly driving too (#109).
        self.log(
            vehicle,
            "move",
            start,
            face_id=to_id,
            from_id=here,
            fuel_g=(self.now_s - start) * self.fuel_rate_g_per_s[vehicle.vehicle_id],
        )
        self.locations[vehicle.vehicle_id] = to_id

    def run_cycle(
        self,
        vehicle: Vehicle,
        candidate: CandidateCycle,
        planned_s: float | None = None,
        planned_fuel_g: float | None = None,
    ) -> Process:
        """Go to the face, queue for it, dig, carry, dump. Returns the cycle's start, or None if it could not run.

        ``planned_s`` and ``planned_fuel_g``: the plan's figures for this cycle (at its face's advance);
        None: the candidate's own (a dispatcher's cycle).
        """
        mean_s = candidate.cycle_time_s if planned_s is None else planned_s
        mean_fuel_g = candidate.fuel_g if planned_fuel_g is None else planned_fuel_g
        self.heading_to_face[candidate.face_id] += 1  # the shortest-queue rule counts loaders on their way
        self.bound_for_dump[candidate.dump_id] += 1
        heading = True
        # The bucket counts against its goal from the decision on, so that no other loader is sent
        # for the same last tonnes (#110); its actual tonnes are settled when it is dug.
        goal_id = self.credit_goal(candidate)
        committed_t = candidate.payload_kg / KG_PER_TONNE
        if goal_id is not None:
            self.goal_committed_t[goal_id] += committed_t
        try:
            if self.now_s + self.travel_s(self.locations[vehicle.vehicle_id], candidate.face_id) > self.shift_end_s:
                return None
            yield from self.travel(vehicle, candidate.face_id)  # a move the plan left out: from the table
            self.heading_to_face[candidate.face_id] -= 1  # arrived: from here on it is in the face's own queue
            heading = False
            asked = self.now_s
            with self.faces[candidate.face_id].request() as turn:
                # Nobody queues past the shift's end: the wait is cut there and the cycle not run.
                yield turn | self.env.timeout(max(0.0, self.shift_end_s - self.now_s))
                self.log(vehicle, "wait_face", asked, face_id=candidate.face_id)
                if not turn.triggered:
                    return None
                # A cycle is started only if it can end by the shift's end at its planned time.
                if not self._has_material(candidate) or self.now_s + mean_s > self.shift_end_s:
                    return None
                tonnes = self._take(candidate)
                if goal_id is not None:
                    self.goal_committed_t[goal_id] += tonnes - committed_t
                committed_t = tonnes
                start = self.now_s
                duration_s = sample_time_s(self.rng[vehicle.vehicle_id], mean_s, self.options.cycle_time_cv)
                yield self.env.timeout(duration_s)
            # The face is released before any truck wait: the loader stands at the truck, not in the face.
            end = self.now_s
            delivered = yield from self._dump(vehicle, candidate, tonnes)
            if goal_id is not None and delivered:
                self.goal_delivered_t[goal_id] += tonnes
            self.events.append(
                SimEvent(
                    vehicle.vehicle_id,
                    "cycle",
                    start,
                    end,
                    candidate_id=candidate.candidate_id,
                    face_id=candidate.face_id,
                    dump_id=candidate.dump_id,
                    goal_id=goal_id,
                    tonnes=tonnes if delivered else 0.0,
                    # Fuel scales with the cycle's time at the optimizer's mean rate for it (#109).
                    fuel_g=mean_fuel_g * duration_s / mean_s if mean_s > 0 else 0.0,
                )
            )
            return start
        finally:
            if goal_id is not None:
                self.goal_committed_t[goal_id] -= committed_t
            if heading:
                self.heading_to_face[candidate.face_id] -= 1
            self.bound_for_dump[candidate.dump_id] -= 1

    def _take(self, candidate: CandidateCycle) -> float:
        """Reserve the bucket's material at the face and its room at a fill; a last bucket may be partial."""
        fraction = 1.0
        if candidate.bank_m3_per_cycle > 0.0:
            room = self.fill_room_m3.get(candidate.dump_id, math.inf)
            fraction = min(1.0, self.face_left_m3[candidate.face_id] / candidate.bank_m3_per_cycle)
            fraction = min(fraction, room / candidate.bank_m3_per_cycle)
            self.face_left_m3[candidate.face_id] -= fraction * candidate.bank_m3_per_cycle
            if candidate.dump_id in self.fill_room_m3:
                self.fill_room_m3[candidate.dump_id] -= fraction * candidate.bank_m3_per_cycle
        return fraction * candidate.payload_kg / KG_PER_TONNE

    def _dump(self, vehicle: Vehicle, candidate: CandidateCycle, tonnes: float) -> Process:
        stand = self.stands.get(candidate.dump_id)
        if stand is None:
            return True
        asked = self.now_s
        truck = yield from stand.truck_for_bucket(max(0.0, self.shift_end_s - self.now_s))
        self.log(vehicle, "wait_truck", asked, dump_id=candidate.dump_id)
        if truck is None:
            return False  # the shift ended with the bucket full and no truck: not delivered
        stand.load(truck, tonnes * KG_PER_TONNE)
        return True


@dataclass
class _Lateness:
    """The plan's clock against the simulated one, per vehicle."""

    max_start_s: float = 0.0
    end_s: float = 0.0


def _follow_plan(site: _Site, vehicle: Vehicle, timeline: VehicleTimeline, late: _Lateness) -> Process:
    """Run the timeline's cycles in order, as soon as the vehicle is free (or on the plan's clock: hold_to_plan)."""
    for event in timeline.events:
        if site.now_s >= site.shift_end_s:
            site.skipped[vehicle.vehicle_id] += 1 if event.kind == "cycle" else 0
            continue
        if site.options.hold_to_plan:
            yield from site.hold_until(vehicle, min(event.start_s, site.shift_end_s))
            if site.now_s >= site.shift_end_s:
                site.skipped[vehicle.vehicle_id] += 1 if event.kind == "cycle" else 0
                continue
        if event.kind == "wait":
            continue  # as soon as possible: the face queues and truck waits stand in for planned waits
        if event.kind == "move":
            if event.to_id is not None:
                here = site.location(vehicle.vehicle_id)
                yield from site.travel(vehicle, event.to_id, event.duration_s if here == event.from_id else None)
            continue
        candidate = site.candidates[event.candidate_id or ""]
        started = yield from site.run_cycle(vehicle, candidate, event.duration_s, event.fuel_g)
        if started is None:
            site.skipped[vehicle.vehicle_id] += 1
            continue
        late.max_start_s = max(late.max_start_s, started - event.start_s)
        ended = next(e.end_s for e in reversed(site.events) if e.vehicle_id == vehicle.vehicle_id and e.kind == "cycle")
        late.end_s = ended - event.end_s


def _dispatch(site: _Site, vehicle: Vehicle, dispatcher: Dispatcher) -> Process:
    """Ask the dispatcher for a cycle whenever the vehicle is free; release it when it has none."""
    while site.now_s < site.shift_end_s:
        candidate = dispatcher.choose(site, vehicle)
        if candidate is None:
            return
        before_s = site.now_s
        started = yield from site.run_cycle(vehicle, candidate)
        if started is None:
            site.skipped[vehicle.vehicle_id] += 1
            if site.now_s <= before_s:
                return  # nothing changed, so asking again would get the same answer


def planned_goal_tonnes(instance: PlanInstance, timelines: Sequence[VehicleTimeline]) -> dict[str, float]:
    """What the plan's cycles credit to each goal, in time order, by the simulation's rule (first unmet goal)."""
    by_id = {c.candidate_id: c for c in instance.candidates}
    credited = {g.goal_id: 0.0 for g in instance.goals}
    cycles = sorted((e for t in timelines for e in t.cycles()), key=lambda e: e.start_s)
    for event in cycles:
        candidate = by_id[event.candidate_id or ""]
        region = instance.face(candidate.face_id).region_id
        serves = [g for g in instance.goals if g.region_id == region and candidate.dump_id in g.dump_ids]
        goal = next((g for g in serves if credited[g.goal_id] < g.tonnes - 1e-9), serves[0] if serves else None)
        if goal is not None:
            credited[goal.goal_id] += candidate.payload_kg / KG_PER_TONNE
    return credited


def simulate_plan(
    instance: PlanInstance,
    timelines: Sequence[VehicleTimeline],
    *,
    seed: int = 0,
    options: SimulationOptions | None = None,
) -> ShiftSimulationResult:
    """Play the plan's timelines through the shift. Deterministic for a given ``seed``."""
    options = options or SimulationOptions()
    _check_timelines(instance, timelines)
    site = _Site(instance, options, seed)
    lateness = {t.vehicle_id: _Lateness() for t in timelines}
    vehicles = {v.vehicle_id: v for v in instance.vehicles}
    procs = [site.env.process(_follow_plan(site, vehicles[t.vehicle_id], t, lateness[t.vehicle_id])) for t in timelines]
    site.env.run(until=site.env.all_of(procs))
    by_id = {c.candidate_id: c for c in instance.candidates}
    return _result(
        site,
        PLAN if options.hold_to_plan else PLAN_EARLY_START,
        seed,
        planned=planned_goal_tonnes(instance, timelines),
        planned_cost=sum(planned_money(instance, vehicles[t.vehicle_id], t) for t in timelines),
        lateness=lateness,
        planned_tonnes=sum(by_id[e.candidate_id or ""].payload_kg for t in timelines for e in t.cycles())
        / KG_PER_TONNE,
    )


def simulate_dispatcher(
    instance: PlanInstance,
    dispatcher: Dispatcher,
    *,
    seed: int = 0,
    options: SimulationOptions | None = None,
) -> ShiftSimulationResult:
    """Run the shift with a dispatcher choosing each free vehicle's next cycle. Deterministic for a ``seed``."""
    site = _Site(instance, options or SimulationOptions(), seed)
    procs = [site.env.process(_dispatch(site, v, dispatcher)) for v in instance.vehicles]
    site.env.run(until=site.env.all_of(procs))
    return _result(site, dispatcher.name, seed, planned=None, planned_cost=None, lateness={})


def planned_money(instance: PlanInstance, vehicle: Vehicle, timeline: VehicleTimeline) -> float:
    """The plan's money for one vehicle by the simulation's own rule (``shift_money.py``): like for like."""
    by_id = {c.candidate_id: c for c in instance.candidates}
    cycles = [
        (e.duration_s, e.fuel_g if e.fuel_g is not None else by_id[e.candidate_id or ""].fuel_g)
        for e in timeline.cycles()
    ]
    release_s = timeline.events[-1].end_s if timeline.events else 0.0
    move_s = timeline.busy_s("move")
    fuel_g = planned_fuel_g(instance, vehicle, release_s, cycles, move_s)
    return shift_money(vehicle, instance, release_s, sum(t for t, _ in cycles) + move_s, fuel_g).cost


def simulate_policies(
    instance: PlanInstance,
    timelines: Sequence[VehicleTimeline],
    *,
    seed: int = 0,
    options: SimulationOptions | None = None,
) -> dict[str, ShiftSimulationResult]:
    """The plan on its own clock, the plan started early, and every baseline dispatcher, keyed by policy name."""
    options = options or SimulationOptions()
    results = {
        PLAN: simulate_plan(instance, timelines, seed=seed, options=replace(options, hold_to_plan=True)),
        PLAN_EARLY_START: simulate_plan(instance, timelines, seed=seed, options=replace(options, hold_to_plan=False)),
    }
    for dispatcher in BASELINES:
        results[dispatcher.name] = simulate_dispatcher(instance, dispatcher, seed=seed, options=options)
    return results


def _result(
    site: _Site,
    policy: str,
    seed: int,
    *,
    planned: dict[str, float] | None,
    planned_cost: float | None,
    lateness: dict[str, _Lateness],
    planned_tonnes: float | None = None,
) -> ShiftSimulationResult:
    instance = site.instance
    events = tuple(sorted(site.events, key=lambda e: (e.vehicle_id, e.start_s, e.end_s)))
    end_s = max((e.end_s for e in events), default=0.0)
    outcomes = []
    for vehicle in instance.vehicles:
        late = lateness.get(vehicle.vehicle_id, _Lateness())
        outcomes.append(
            vehicle_outcome(
                vehicle,
                [e for e in events if e.vehicle_id == vehicle.vehicle_id],
                instance,
                cycles_skipped=site.skipped[vehicle.vehicle_id],
                max_start_lateness_s=late.max_start_s,
                end_lateness_s=late.end_s,
            )
        )
    achieved: dict[str, float] = {g.goal_id: 0.0 for g in instance.goals}
    for event in events:
        if event.goal_id is not None:
            achieved[event.goal_id] += event.tonnes
    goals = tuple(
        GoalOutcome(g.goal_id, g.tonnes, None if planned is None else planned[g.goal_id], achieved[g.goal_id])
        for g in instance.goals
    )
    visits: list[TruckVisit] = [v for s in site.stands.values() for v in s.all_visits()]
    stands = tuple(
        stand_outcome(s.dump_id, s.truck_count, s.payload_kg, s.away_s, visits, events, end_s)
        for s in site.stands.values()
    )
    return ShiftSimulationResult(
        policy=policy,
        seed=seed,
        vehicles=tuple(outcomes),
        goals=goals,
        stands=stands,
        events=events,
        truck_visits=tuple(visits),
        planned_tonnes=planned_tonnes,
        planned_cost=planned_cost,
        end_s=end_s,
    )


def _check_timelines(instance: PlanInstance, timelines: Sequence[VehicleTimeline]) -> None:
    vehicles = {v.vehicle_id: v for v in instance.vehicles}
    by_id = {c.candidate_id: c for c in instance.candidates}
    seen: set[str] = set()
    for timeline in timelines:
        vehicle = vehicles.get(timeline.vehicle_id)
        if vehicle is None:
            raise PlanInputError(f"a timeline is for vehicle {timeline.vehicle_id}, which is not in the fleet")
        if timeline.vehicle_id in seen:
            raise PlanInputError(f"vehicle {timeline.vehicle_id} has two timelines: give it one")
        seen.add(timeline.vehicle_id)
        for event in timeline.cycles():
            candidate = by_id.get(event.candidate_id or "")
            if candidate is None:
                raise PlanInputError(f"{timeline.vehicle_id}'s timeline runs unknown candidate {event.candidate_id}")
            if candidate.machine_model != vehicle.machine_model:
                raise PlanInputError(
                    f"{timeline.vehicle_id} is a {vehicle.machine_model} but its timeline runs "
                    f"{candidate.candidate_id}, a {candidate.machine_model} cycle"
                )
