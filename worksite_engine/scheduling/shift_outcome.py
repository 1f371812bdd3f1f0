"""What a simulated shift produced and what it cost: the event log and the summaries read from it.

The simulation (``shift_simulation.py``) writes :class:`SimEvent` records as it runs; everything
here is a pure function of that log, the instance and the options, so a result can be recomputed
or checked from its own events (the tests check face exclusivity and idle spells this way).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from worksite_engine.scheduling.instance import DIESEL_CO2_KG_PER_L, DIESEL_DENSITY_KG_PER_L, PlanInstance, Vehicle
from worksite_engine.scheduling.shift_money import shift_money
from worksite_engine.units import G_PER_KG

# Idle-spell classes (decision #111). Under 2 min is the queueing that belongs to a working rhythm
# (a truck swapping under the bucket, a loader waiting its turn at the face); 2-15 min is an
# operating delay a dispatcher would notice and act on; over 15 min is standby, which time-usage
# models (e.g. the GMG Time Usage Model) book apart from operating delays. The split mirrors the
# delay categories of fleet-management tools; the minute values themselves are judgement.
IDLE_SHORT_MAX_S = 120.0
IDLE_MEDIUM_MAX_S = 900.0

# Event kinds of the simulated log. A ``wait_*`` event is idle time, named by what it waited for.
SIM_EVENT_KINDS = ("cycle", "move", "wait_face", "wait_truck", "wait_plan")
WAIT_KINDS = ("wait_face", "wait_truck", "wait_plan")

SECONDS_PER_HOUR = 3600.0
KG_PER_TONNE = 1000.0


@dataclass(frozen=True)
class SimEvent:
    """One thing a vehicle did in the simulated shift, seconds from the shift's start."""

    vehicle_id: str
    kind: str
    start_s: float
    end_s: float
    candidate_id: str | None = None
    face_id: str | None = None  # cycle and wait_face: the face; move: the face it goes to
    dump_id: str | None = None  # cycle and wait_truck: the dump point
    from_id: str | None = None  # move: the face or vehicle start it leaves
    goal_id: str | None = None  # cycle: the goal its tonnes were credited to (None: serves no goal)
    tonnes: float = 0.0  # cycle: delivered at the dump (0 when the bucket never found a truck)
    fuel_g: float = 0.0

    def __post_init__(self) -> None:
        if self.kind not in SIM_EVENT_KINDS:
            raise ValueError(f"event kind {self.kind!r} is not one of {SIM_EVENT_KINDS}")

    @property
    def duration_s(self) -> float:
        return self.end_s - self.start_s


@dataclass(frozen=True)
class IdleSummary:
    """Idle spells (back-to-back waits merged) counted and summed by length class."""

    short_count: int
    short_s: float
    medium_count: int
    medium_s: float
    long_count: int
    long_s: float

    @property
    def total_s(self) -> float:
        return self.short_s + self.medium_s + self.long_s


@dataclass(frozen=True)
class VehicleOutcome:
    """One vehicle's simulated shift: work, waiting, fuel, emissions and money."""

    vehicle_id: str
    cycles_run: int
    cycles_skipped: int  # planned (or dispatched) cycles it could not run: face empty, fill full, shift over
    tonnes: float
    cycle_s: float
    move_s: float
    wait_face_s: float
    wait_truck_s: float
    wait_plan_s: float
    idle: IdleSummary
    active_h: float  # shift start to release (its last event's end): the hours that are paid
    fuel_g: float
    fuel_l: float
    co2_kg: float
    fuel_cost: float
    hours_cost: float
    max_start_lateness_s: float  # the plan only: latest cycle start against its planned start
    end_lateness_s: float  # the plan only: last cycle's end against its planned end

    @property
    def cost(self) -> float:
        return self.fuel_cost + self.hours_cost


@dataclass(frozen=True)
class GoalOutcome:
    goal_id: str
    goal_tonnes: float
    planned_tonnes: float | None  # what the plan's timelines credit to it; None for a dispatcher
    achieved_tonnes: float


@dataclass(frozen=True)
class TruckVisit:
    """One truck's stay at a stand: arrival, first bucket, departure (None: still there at the end)."""

    dump_id: str
    truck_index: int
    arrive_s: float
    first_load_s: float | None
    depart_s: float | None
    tonnes: float


@dataclass(frozen=True)
class TruckStandOutcome:
    dump_id: str
    truck_count: int
    truck_payload_kg: float
    away_s: float  # a truck's planned time away from the stand per load (haul, tip, return)
    loads_hauled: int
    tonnes_hauled: float
    truck_wait_s: float  # trucks standing before their first bucket, summed over trucks
    trucks_waited: int  # truck visits that stood before their first bucket
    loader_wait_s: float  # loaders standing with a full bucket and no truck, summed over loaders


@dataclass(frozen=True)
class ShiftSimulationResult:
    """A simulated shift under one policy (the plan, or a dispatcher) for one seed."""

    policy: str
    seed: int
    vehicles: tuple[VehicleOutcome, ...]
    goals: tuple[GoalOutcome, ...]
    stands: tuple[TruckStandOutcome, ...]
    events: tuple[SimEvent, ...]
    truck_visits: tuple[TruckVisit, ...]
    planned_tonnes: float | None  # the plan's timelines' total; None for a dispatcher
    # The plan's money by the same rule as ``cost`` (paid to release, moves' and idle fuel): like for
    # like with the simulated ``cost``; None for a dispatcher.
    planned_cost: float | None
    end_s: float  # when the last vehicle was released

    @property
    def achieved_tonnes(self) -> float:
        return sum(v.tonnes for v in self.vehicles)

    @property
    def fuel_g(self) -> float:
        return sum(v.fuel_g for v in self.vehicles)

    @property
    def fuel_l(self) -> float:
        return sum(v.fuel_l for v in self.vehicles)

    @property
    def co2_kg(self) -> float:
        return sum(v.co2_kg for v in self.vehicles)

    @property
    def cost(self) -> float:
        return sum(v.cost for v in self.vehicles)

    @property
    def idle_s(self) -> float:
        return sum(v.idle.total_s for v in self.vehicles)

    @property
    def truck_wait_s(self) -> float:
        return sum(s.truck_wait_s for s in self.stands)

    def goals_met(self) -> bool:
        return all(g.achieved_tonnes >= g.goal_tonnes - 1e-9 for g in self.goals)


def idle_spells_s(events: Sequence[SimEvent]) -> list[float]:
    """Lengths of one vehicle's idle spells: waits that follow each other without a gap form one spell."""
    spells: list[float] = []
    last_end: float | None = None
    for event in sorted(events, key=lambda e: e.start_s):
        if event.kind not in WAIT_KINDS or event.duration_s <= 0.0:
            last_end = None
            continue
        if spells and last_end is not None and abs(event.start_s - last_end) < 1e-6:
            spells[-1] += event.duration_s
        else:
            spells.append(event.duration_s)
        last_end = event.end_s
    return spells


def classify_idle(spells_s: Sequence[float]) -> IdleSummary:
    """Sort idle spells into short (< 2 min), medium (2-15 min) and long (> 15 min)."""
    short = [s for s in spells_s if s < IDLE_SHORT_MAX_S]
    medium = [s for s in spells_s if IDLE_SHORT_MAX_S <= s <= IDLE_MEDIUM_MAX_S]
    long = [s for s in spells_s if s > IDLE_MEDIUM_MAX_S]
    return IdleSummary(len(short), sum(short), len(medium), sum(medium), len(long), sum(long))


def fuel_litres(fuel_g: float) -> float:
    return fuel_g / G_PER_KG / DIESEL_DENSITY_KG_PER_L


def vehicle_outcome(
    vehicle: Vehicle,
    events: Sequence[SimEvent],
    instance: PlanInstance,
    *,
    cycles_skipped: int,
    max_start_lateness_s: float = 0.0,
    end_lateness_s: float = 0.0,
) -> VehicleOutcome:
    """Sum one vehicle's log. Every paid hour (cycles, moves and waits up to release) costs both rates (#112,
    ``shift_money.py``, the plan's rule too)."""

    def total(kind: str) -> float:
        return sum(e.duration_s for e in events if e.kind == kind)

    fuel_g = sum(e.fuel_g for e in events)
    litres = fuel_litres(fuel_g)
    release_s = max((e.end_s for e in events), default=0.0)
    money = shift_money(vehicle, instance, release_s, total("cycle") + total("move"), fuel_g)
    return VehicleOutcome(
        vehicle_id=vehicle.vehicle_id,
        cycles_run=sum(1 for e in events if e.kind == "cycle"),
        cycles_skipped=cycles_skipped,
        tonnes=sum(e.tonnes for e in events),
        cycle_s=total("cycle"),
        move_s=total("move"),
        wait_face_s=total("wait_face"),
        wait_truck_s=total("wait_truck"),
        wait_plan_s=total("wait_plan"),
        idle=classify_idle(idle_spells_s(events)),
        active_h=money.paid_h,
        fuel_g=fuel_g,
        fuel_l=litres,
        co2_kg=litres * DIESEL_CO2_KG_PER_L,
        fuel_cost=money.fuel_cost,
        hours_cost=money.hours_cost,
        max_start_lateness_s=max_start_lateness_s,
        end_lateness_s=end_lateness_s,
    )


def stand_outcome(
    dump_id: str,
    truck_count: int,
    truck_payload_kg: float,
    away_s: float,
    visits: Sequence[TruckVisit],
    events: Sequence[SimEvent],
    end_s: float,
) -> TruckStandOutcome:
    """A truck stand's loads and waits; a truck still standing at ``end_s`` has waited until then."""
    mine = [v for v in visits if v.dump_id == dump_id]
    waits_s = [
        max(0.0, (v.first_load_s if v.first_load_s is not None else end_s) - v.arrive_s)
        for v in mine
        if v.arrive_s <= end_s
    ]
    departed = [v for v in mine if v.depart_s is not None]
    return TruckStandOutcome(
        dump_id=dump_id,
        truck_count=truck_count,
        truck_payload_kg=truck_payload_kg,
        away_s=away_s,
        loads_hauled=len(departed),
        tonnes_hauled=sum(v.tonnes for v in departed),
        truck_wait_s=sum(waits_s),
        trucks_waited=sum(1 for w in waits_s if w > 1e-9),
        loader_wait_s=sum(e.duration_s for e in events if e.kind == "wait_truck" and e.dump_id == dump_id),
    )
