"""What a shift plan is made of: the site's faces and dump points, the goals, the fleet, the rates.

Every layer of the scheduler reads these. Candidates (one loading cycle per pairing of face, dump
point and machine model) carry the optimizer's time and fuel; the allocation decides how many of
each every vehicle runs in each time block of the shift; sequencing turns the counts into a
timeline; the shift simulation plays the timeline with queues and variation.

Units are in the names. Material is counted in tonnes moved (what a goal asks for) and in bank
cubic metres (what a face holds and a fill zone takes, before swell).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

from worksite_engine.errors import WorksiteInputError
from worksite_engine.scheduling.advance_table import AdvanceTable

# Diesel density at 15 degC: EN 590 allows 820-845 kg/m^3; 835 is the figure the issue and most
# fuel-economy tables use.
DIESEL_DENSITY_KG_PER_L = 0.835
# CO2 from burning one litre of diesel: 2.68 kg (UK DESNZ/DEFRA greenhouse-gas conversion factors,
# "diesel (average biofuel blend)" 2.66-2.70 kg CO2 per litre across 2020-2024; US EPA 2.69 kg, 10.18 kg/gal).
DIESEL_CO2_KG_PER_L = 2.68


# A 30 t-class articulated hauler, the size a mid-size loader usually loads in a handful of passes:
# rated payload 28 t for both the Volvo A30G and the Cat 730 (makers' spec sheets). A stand may say its own.
TRUCK_PAYLOAD_KG = 28_000.0


class PlanInputError(WorksiteInputError):
    """A plan's input cannot be planned as given (unknown machine, empty fleet, negative rates...).

    ``field`` (of :class:`WorksiteInputError`) is ``faces.0``, ``faces`` and the like.
    """


@dataclass(frozen=True)
class Pose:
    """A machine pose in site metres: position of the front axle centre and heading from +x."""

    x_m: float
    y_m: float
    heading_rad: float


@dataclass(frozen=True)
class DigFace:
    """A face a loader digs: its toe pose (the loader faces the pile there), material and what it holds."""

    face_id: str
    region_id: str  # the cut region it belongs to
    toe: Pose  # loader pose at the toe, heading into the face
    material_id: str
    moisture: str
    bank_volume_m3: float  # material available in the face's share of its cut region
    bank_density_kg_m3: float


@dataclass(frozen=True)
class DumpPoint:
    """Where a loader dumps: a truck stand (trucks haul the material away) or a fill zone (it stays)."""

    dump_id: str
    pose: Pose  # the truck's or the dump's pose the loader's bucket reaches over
    kind: str  # "truck" or "fill"
    # Fill zone: bank cubic metres it can take. Truck stand: None.
    capacity_bank_m3: float | None = None
    # Truck stand: trucks serving it, and what they haul away per hour, loading included (decision 122:
    # a truck's whole round, loading plus haul, tip and return, is count x payload / rate). Fill zone: None.
    truck_count: int | None = None
    haul_rate_t_per_h: float | None = None
    truck_payload_kg: float | None = None  # None: TRUCK_PAYLOAD_KG


@dataclass(frozen=True)
class ProductionGoal:
    """Move at least ``tonnes`` from one cut region to one of the listed dump points by the shift's end."""

    goal_id: str
    region_id: str
    dump_ids: tuple[str, ...]
    tonnes: float


@dataclass(frozen=True)
class Vehicle:
    """One machine of the fleet and what an hour of it costs."""

    vehicle_id: str
    machine_model: str
    start: Pose
    machine_rate_per_h: float  # ownership and maintenance, currency per engine hour
    operator_rate_per_h: float  # operator or supervision, currency per hour


@dataclass(frozen=True)
class CandidateCycle:
    """One loading cycle a vehicle of ``machine_model`` can run: dig at ``face_id``, dump at ``dump_id``.

    ``cycle_time_s`` and ``fuel_g`` come from a verified optimizer solve (``fuel_model`` says which
    model the fuel figure is from, e.g. the control model's plan or its full-order replay).
    """

    candidate_id: str
    face_id: str
    dump_id: str
    machine_model: str
    payload_kg: float
    cycle_time_s: float
    fuel_g: float
    fuel_model: str
    bank_m3_per_cycle: float


@dataclass(frozen=True)
class ShiftConstraints:
    """The shift's length, how finely the allocation splits it, and the money the plan may spend."""

    shift_length_h: float
    block_length_h: float = 1.0
    max_operating_cost: float | None = None
    fuel_price_per_l: float = 1.50
    currency: str = "EUR"

    def __post_init__(self) -> None:
        if not self.shift_length_h > 0.0:
            raise PlanInputError(f"shift_length_h is {self.shift_length_h}: give a shift longer than zero hours")
        if not 0.0 < self.block_length_h <= self.shift_length_h:
            raise PlanInputError(
                f"block_length_h is {self.block_length_h}: give a block between 0 and the shift's "
                f"{self.shift_length_h} h"
            )
        if self.fuel_price_per_l < 0.0:
            raise PlanInputError(f"fuel_price_per_l is {self.fuel_price_per_l}: a price cannot be negative")
        if self.max_operating_cost is not None and self.max_operating_cost < 0.0:
            raise PlanInputError(f"max_operating_cost is {self.max_operating_cost}: a limit cannot be negative")

    @property
    def block_count(self) -> int:
        """Blocks of the allocation; the last one is shorter when the shift is not a whole number of blocks."""
        whole = int(self.shift_length_h // self.block_length_h)
        rest = self.shift_length_h - whole * self.block_length_h
        return whole + (1 if rest > 1e-9 else 0)

    def block_hours(self, block: int) -> float:
        return min(self.block_length_h, self.shift_length_h - block * self.block_length_h)


@dataclass(frozen=True)
class PlanInstance:
    """Everything the allocation needs: the site's candidates, goals and fleet, and the shift."""

    faces: tuple[DigFace, ...]
    dumps: tuple[DumpPoint, ...]
    goals: tuple[ProductionGoal, ...]
    vehicles: tuple[Vehicle, ...]
    candidates: tuple[CandidateCycle, ...]
    constraints: ShiftConstraints
    # Travel time between faces (and from each vehicle's start), seconds, keyed by (from, to) face or
    # vehicle id; the sequencing prices moves with it. ``travel_model`` says where the figures came from.
    travel_time_s: dict[tuple[str, str], float] = field(default_factory=dict)
    travel_model: str = ""
    # Per candidate id, its time and fuel along its face's advance: sequencing times each cycle at
    # the face's advance when it runs. A candidate without a table runs at its own figures.
    advance_tables: Mapping[str, AdvanceTable] = field(default_factory=dict)
    # (candidate id, block) -> (cycle time s, fuel g) the allocation prices that block's cycles at:
    # the face's advance there, read from an earlier allocation (``advance_pricing.py``). Missing:
    # the candidate's own figures.
    block_figures: Mapping[tuple[str, int], tuple[float, float]] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if not self.vehicles:
            raise PlanInputError("the fleet is empty: add at least one loader to plan a shift")
        for vehicle in self.vehicles:
            if vehicle.machine_rate_per_h < 0.0 or vehicle.operator_rate_per_h < 0.0:
                raise PlanInputError(
                    f"vehicle {vehicle.vehicle_id} has a negative hourly rate: give rates of zero or more"
                )
        _unique("face", [f.face_id for f in self.faces])
        _unique("dump point", [d.dump_id for d in self.dumps])
        _unique("goal", [g.goal_id for g in self.goals])
        _unique("vehicle", [v.vehicle_id for v in self.vehicles])
        face_ids = {f.face_id for f in self.faces}
        dump_ids = {d.dump_id for d in self.dumps}
        regions = {f.region_id for f in self.faces}
        for goal in self.goals:
            if goal.region_id not in regions:
                raise PlanInputError(f"goal {goal.goal_id} takes from region {goal.region_id}, which has no dig face")
            unknown = [d for d in goal.dump_ids if d not in dump_ids]
            if unknown:
                raise PlanInputError(f"goal {goal.goal_id} names unknown dump point(s) {', '.join(unknown)}")
            if goal.tonnes < 0.0:
                raise PlanInputError(f"goal {goal.goal_id} asks for {goal.tonnes} t: a goal cannot be negative")
        for candidate in self.candidates:
            if candidate.face_id not in face_ids or candidate.dump_id not in dump_ids:
                raise PlanInputError(f"candidate {candidate.candidate_id} names an unknown face or dump point")

    def face(self, face_id: str) -> DigFace:
        return next(f for f in self.faces if f.face_id == face_id)

    def dump(self, dump_id: str) -> DumpPoint:
        return next(d for d in self.dumps if d.dump_id == dump_id)

    def candidates_for(self, vehicle: Vehicle) -> tuple[CandidateCycle, ...]:
        return tuple(c for c in self.candidates if c.machine_model == vehicle.machine_model)

    def figures_in_block(self, candidate: CandidateCycle, block: int) -> tuple[float, float]:
        """(cycle time s, fuel g) the allocation prices the candidate's cycles at in ``block``."""
        return self.block_figures.get((candidate.candidate_id, block), (candidate.cycle_time_s, candidate.fuel_g))

    def figures_at(self, candidate: CandidateCycle, removed_bank_m3: float) -> tuple[float, float]:
        """(cycle time s, fuel g) of one cycle when its face has given up ``removed_bank_m3``."""
        table = self.advance_tables.get(candidate.candidate_id)
        return table.at(removed_bank_m3) if table is not None else (candidate.cycle_time_s, candidate.fuel_g)


def _unique(what: str, ids: list[str]) -> None:
    seen: set[str] = set()
    for item in ids:
        if item in seen:
            raise PlanInputError(f"{what} id {item!r} is given twice: each {what} needs its own id")
        seen.add(item)


def cycle_cost(candidate: CandidateCycle, vehicle: Vehicle, constraints: ShiftConstraints) -> float:
    """Money one cycle costs: its fuel at the shift's price, and its hours at the vehicle's rates."""
    return cycle_cost_of(candidate.cycle_time_s, candidate.fuel_g, vehicle, constraints)


def cycle_cost_of(cycle_time_s: float, fuel_g: float, vehicle: Vehicle, constraints: ShiftConstraints) -> float:
    """Money of a cycle of ``cycle_time_s`` burning ``fuel_g``, at the shift's fuel price and the vehicle's rates."""
    litres = fuel_g / 1000.0 / DIESEL_DENSITY_KG_PER_L
    hours = cycle_time_s / 3600.0
    return litres * constraints.fuel_price_per_l + hours * (vehicle.machine_rate_per_h + vehicle.operator_rate_per_h)
