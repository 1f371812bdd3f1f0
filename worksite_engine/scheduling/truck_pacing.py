"""How a truck stand's trucks take buckets: one set of rules for the plan's timeline and the simulation.

A stand's ``truck_count`` trucks share ``haul_rate_t_per_h``: the tonnes per hour they carry away
when the loaders keep them full without waiting, loading included (decision #107). So a truck's
whole round (first bucket to its return) is ``count x load / rate``; it leaves once another bucket
like the last would not fit, and the trucks start spread over one round, as a haul already running
at the shift's start would be. ``trucks.py`` plays these rules in SimPy with varied trip times;
:class:`TruckPacer` plays them exactly, in time order, so that sequencing holds a loader at its
dump point until a truck stands there (decision #811), as the plan-clock simulation will.
"""

from __future__ import annotations

from dataclasses import dataclass

from worksite_engine.scheduling.instance import TRUCK_PAYLOAD_KG, DumpPoint, PlanInstance
from worksite_engine.scheduling.shift_outcome import KG_PER_TONNE, SECONDS_PER_HOUR
from worksite_engine.scheduling.variation import TRUCK_TRIP_CV

# The shortest time a truck can be away: haul, tip and return take at least a minute on any site (judgement).
MIN_AWAY_S = 60.0
FULL_TOLERANCE_KG = 1e-6
# The plan books a truck's return this many standard deviations of its trip late (decision #813). On
# the plan's clock a loader never starts early, so a truck back early gains nothing and one back late
# holds the loader: planned at its mean, a truck-bound plan pays ~5 % less than its replay at the
# default trip CV. One SD leaves an expected lateness of 0.08 SD a round (normal tails), well inside
# the plan's 2 % money tolerance, for 16 % more planned truck waiting.
PLANNED_TRIP_MARGIN_SD = 1.0


def is_paced(dump: DumpPoint) -> bool:
    """A truck stand whose trucks are modelled; one without a truck count or haul rate is served without waiting."""
    return dump.kind == "truck" and dump.truck_count is not None and dump.haul_rate_t_per_h is not None


def trucks_running(dump: DumpPoint) -> int:
    """The trucks that come and go: none when the stand hauls nothing (nothing would ever leave)."""
    assert dump.truck_count is not None and dump.haul_rate_t_per_h is not None
    return dump.truck_count if dump.haul_rate_t_per_h > 0.0 else 0


def round_s(dump: DumpPoint, load_kg: float) -> float:
    """A truck's whole round with ``load_kg`` on board, loading included: count x load / rate."""
    assert dump.truck_count is not None and dump.haul_rate_t_per_h is not None
    return dump.truck_count * load_kg / KG_PER_TONNE / dump.haul_rate_t_per_h * SECONDS_PER_HOUR


def first_arrival_s(dump: DumpPoint, payload_kg: float, index: int) -> float:
    """When truck ``index`` first stands at the stand: the trucks spread over one full round."""
    count = trucks_running(dump)
    return index * round_s(dump, payload_kg) / count if count else 0.0


def away_after_load_s(dump: DumpPoint, load_kg: float, loading_s: float) -> float:
    """Time away after a load that took ``loading_s`` (first bucket to departure) to put in."""
    return max(round_s(dump, load_kg) - loading_s, MIN_AWAY_S)


def leaves_full(payload_kg: float, load_kg: float, bucket_kg: float) -> bool:
    """A truck leaves once another bucket like the last would not fit."""
    return payload_kg - load_kg < bucket_kg - FULL_TOLERANCE_KG


def stand_payload_kg(dump: DumpPoint, default_kg: float = TRUCK_PAYLOAD_KG) -> float:
    return dump.truck_payload_kg or default_kg


@dataclass
class _PacedTruck:
    at_stand_s: float  # when it (next) stands under the bucket
    load_kg: float = 0.0
    first_load_s: float | None = None


class TruckPacer:
    """One stand's trucks played exactly: when each bucket, asked for in time order, finds a truck.

    As in the simulation, a part-loaded truck is topped up first; else the truck that has stood
    longest (or comes soonest) takes the bucket.
    """

    def __init__(self, dump: DumpPoint, payload_kg: float, trip_cv: float = 0.0) -> None:
        self.dump = dump
        self.payload_kg = payload_kg
        self.away_factor = 1.0 + PLANNED_TRIP_MARGIN_SD * trip_cv
        self.trucks = [_PacedTruck(first_arrival_s(dump, payload_kg, k)) for k in range(trucks_running(dump))]

    def dump_s(self, ready_s: float, bucket_kg: float) -> float | None:
        """When a bucket ready at ``ready_s`` goes into a truck (``ready_s`` or later); None: no trucks."""
        if not self.trucks:
            return None
        loading = [t for t in self.trucks if t.first_load_s is not None]
        truck = loading[0] if loading else min(self.trucks, key=lambda t: t.at_stand_s)
        at_s = max(ready_s, truck.at_stand_s)
        if truck.first_load_s is None:
            truck.first_load_s = at_s
        truck.load_kg += bucket_kg
        if leaves_full(self.payload_kg, truck.load_kg, bucket_kg):
            away_s = away_after_load_s(self.dump, truck.load_kg, at_s - truck.first_load_s)
            truck.at_stand_s = at_s + away_s * self.away_factor
            truck.load_kg, truck.first_load_s = 0.0, None
        return at_s


def truck_pacers(instance: PlanInstance, trip_cv: float = TRUCK_TRIP_CV) -> dict[str, TruckPacer]:
    """A pacer for every stand whose trucks are modelled, at the trucks' payload, trips booked with the margin."""
    return {d.dump_id: TruckPacer(d, stand_payload_kg(d), trip_cv) for d in instance.dumps if is_paced(d)}
