"""Trucks at a stand in SimPy: they queue to be loaded, leave when full, and come back after a round trip
(decision #107). The rules (round, first arrivals, when a truck is full) are ``truck_pacing.py``'s,
which the plan's sequencing plays too; here trip times vary.
"""

from __future__ import annotations

from collections.abc import Generator
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import simpy

from worksite_engine.scheduling.instance import DumpPoint, PlanInputError
from worksite_engine.scheduling.shift_outcome import KG_PER_TONNE, TruckVisit
from worksite_engine.scheduling.truck_pacing import (
    away_after_load_s,
    first_arrival_s,
    leaves_full,
    round_s,
    trucks_running,
)
from worksite_engine.scheduling.variation import sample_time_s


@dataclass
class Truck:
    index: int
    arrive_s: float = 0.0
    first_load_s: float | None = None
    load_kg: float = 0.0
    departed: simpy.Event | None = None  # succeeds when it leaves full
    visits: list[TruckVisit] = field(default_factory=list)


class TruckStand:
    """One truck stand's trucks: those waiting to be loaded (FIFO) and those part-loaded."""

    def __init__(
        self, env: simpy.Environment, dump: DumpPoint, payload_kg: float, trip_cv: float, rng: np.random.Generator
    ) -> None:
        assert dump.truck_count is not None and dump.haul_rate_t_per_h is not None
        self.env = env
        self.dump = dump
        self.dump_id = dump.dump_id
        self.truck_count = dump.truck_count
        if dump.truck_count < 0:
            raise PlanInputError(f"truck stand {dump.dump_id} has {dump.truck_count} trucks: give zero or more")
        self.payload_kg = payload_kg
        self.haul_rate_t_per_h = dump.haul_rate_t_per_h
        count = trucks_running(dump)
        self.away_s = round_s(dump, payload_kg) if count else 0.0
        self.trip_cv = trip_cv
        self.rng = rng
        self.waiting: simpy.Store = simpy.Store(env)
        # Trucks that have had a bucket and have room: the next loader tops them up before an empty one.
        self.part_loaded: list[Truck] = []
        self.trucks = [Truck(k) for k in range(count)]
        for truck in self.trucks:
            # Spread over one round trip, as a haul already running at the shift's start would be.
            env.process(self._run(truck, first_arrival_s(dump, payload_kg, truck.index)))

    def _run(self, truck: Truck, first_arrival_s: float) -> Generator[simpy.Event, Any, None]:
        yield self.env.timeout(first_arrival_s)
        while True:
            truck.arrive_s = float(self.env.now)
            truck.first_load_s = None
            truck.load_kg = 0.0
            truck.departed = self.env.event()
            yield self.waiting.put(truck)
            yield truck.departed
            yield self.env.timeout(sample_time_s(self.rng, self.trip_away_s(truck), self.trip_cv))

    def trip_away_s(self, truck: Truck) -> float:
        """Time away after this load: the haul rate counts loading (first bucket to departure) in the trip.

        A stand's ``haul_rate_t_per_h`` is what its trucks take away per hour when they are loaded without
        waiting, loading included, so a truck's whole round (loading plus away) is count x load / rate.
        """
        assert truck.first_load_s is not None and truck.visits
        return away_after_load_s(self.dump, truck.load_kg, float(self.env.now) - truck.first_load_s)

    def truck_for_bucket(self, patience_s: float) -> Generator[simpy.Event, Any, Truck | None]:
        """The truck a loader dumps into: a part-loaded one, else the first waiting; None after ``patience_s``."""
        if self.part_loaded:
            return self.part_loaded.pop(0)
        get = self.waiting.get()
        give_up = self.env.timeout(patience_s)
        yield get | give_up
        if get.triggered:
            truck = get.value
            assert isinstance(truck, Truck)
            return truck
        get.cancel()
        return None

    def load(self, truck: Truck, bucket_kg: float) -> None:
        """Put one bucket in; the truck leaves once another bucket like it would not fit."""
        if truck.first_load_s is None:
            truck.first_load_s = float(self.env.now)
        truck.load_kg += bucket_kg
        if leaves_full(self.payload_kg, truck.load_kg, bucket_kg):
            truck.visits.append(self._visit(truck, float(self.env.now)))
            assert truck.departed is not None
            truck.departed.succeed()
        else:
            self.part_loaded.append(truck)

    def open_visits(self) -> list[TruckVisit]:
        """Trucks still at the stand when the run ends (waiting or part-loaded)."""
        at_stand = [t for t in self.waiting.items] + self.part_loaded
        return [self._visit(t, None) for t in at_stand]

    def all_visits(self) -> list[TruckVisit]:
        return [v for t in self.trucks for v in t.visits] + self.open_visits()

    def _visit(self, truck: Truck, depart_s: float | None) -> TruckVisit:
        return TruckVisit(
            self.dump_id, truck.index, truck.arrive_s, truck.first_load_s, depart_s, truck.load_kg / KG_PER_TONNE
        )
