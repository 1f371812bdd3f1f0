"""A finished shift plan, as the API serves it and ``worksite plan`` writes it.

Money is in the request's currency; fuel in litres at diesel's 0.835 kg/L; CO2 at 2.68 kg per litre.
Every cycle's time and fuel come from a verified optimizer solve; ``fuel_model`` says which model.
"""

from __future__ import annotations

from typing import Any, Literal

from pydantic import BaseModel


class PoseOut(BaseModel):
    x_m: float
    y_m: float
    heading_rad: float


class PlanTotals(BaseModel):
    """The plan's money by the simulation's own rule: paid from the shift's start to each vehicle's release.

    ``cost`` = ``cycle_cost`` (the rows) + ``move_cost`` (moves' hours and fuel) + ``wait_cost``
    (paid hours between, and their idle fuel). Fields that default to None are absent from plans made
    before they existed.
    """

    tonnes: float
    bank_m3: float
    cycle_count: int
    cost: float
    cycle_cost: float
    move_cost: float
    wait_cost: float | None = None
    fuel_l: float  # cycles, moves and idle
    cycle_fuel_l: float | None = None  # the cycles' alone (the optimizer's figures)
    co2_kg: float
    machine_hours: float  # cycles and moves
    paid_hours: float | None = None  # shift start to release, summed over vehicles


class GoalOutcome(BaseModel):
    goal_id: str
    region_id: str
    tonnes_asked: float
    tonnes_planned: float
    tonnes_simulated: float | None = None


class BindingConstraintOut(BaseModel):
    kind: str
    name: str
    sentence: str


class InfeasibilityOut(BaseModel):
    kind: str
    sentence: str
    shortfall: float
    unit: str


class FaceOut(BaseModel):
    face_id: str
    region_id: str
    toe: PoseOut
    material: str
    moisture: str
    bank_volume_m3: float
    width_m: float
    height_m: float
    section_distances_m: list[float]
    section_heights_m: list[float]
    planned_bank_m3: float


class DumpOut(BaseModel):
    dump_id: str
    kind: str
    pose: PoseOut
    truck_count: int | None
    haul_rate_t_per_h: float | None
    capacity_bank_m3: float | None


class CandidateOut(BaseModel):
    """A candidate cycle's solved figures along its face's advance, or why it was left out."""

    candidate_id: str
    face_id: str
    dump_id: str
    machine_model: str
    payload_kg: float
    status: Literal["priced", "left_out"]
    reason: str | None = None
    removed_bank_m3: list[float]
    cycle_time_s: list[float]
    fuel_g: list[float]
    cost_keys: list[str]  # the stored solves, one per advance point (GET /plans/{id}/trajectories/{key})


class CycleOut(BaseModel):
    """One planned cycle of one vehicle: where, what, when, and its figures at the face's advance then."""

    vehicle_id: str
    order: int
    candidate_id: str
    face_id: str
    dump_id: str
    start_s: float
    end_s: float
    dig_pose: PoseOut
    dump_pose: PoseOut
    tonnes: float
    cycle_time_s: float  # its time at the face's advance: end_s - start_s
    fuel_g: float
    cost: float
    trajectory_key: str  # the solved cycle nearest this one's advance
    removed_bank_m3: float | None = None  # the face's advance when it begins (bank m3 already dug)


class VehicleEventOut(BaseModel):
    kind: str
    start_s: float
    end_s: float
    candidate_id: str | None = None
    from_id: str | None = None
    to_id: str | None = None


class VehicleOut(BaseModel):
    vehicle_id: str
    machine_model: str
    cycle_count: int
    tonnes: float
    cycle_hours: float
    move_hours: float
    wait_hours: float
    fuel_l: float  # cycles, moves and idle
    cost: float  # machine_cost + operator_cost + fuel_cost
    machine_cost: float  # paid hours at the machine rate
    operator_cost: float  # paid hours at the operator rate
    fuel_cost: float
    events: list[VehicleEventOut]
    paid_hours: float | None = None  # shift start to release (its last event's end)
    cycle_cost: float | None = None  # its rows
    move_cost: float | None = None  # its moves' hours and fuel
    wait_cost: float | None = None  # its paid waiting: hours and idle fuel


class PolicyOutcome(BaseModel):
    policy: str
    tonnes: float
    tonnes_by_goal: dict[str, float]
    cost: float
    fuel_l: float
    co2_kg: float
    idle_hours_short: float
    idle_hours_medium: float
    idle_hours_long: float
    truck_wait_hours: float
    goals_met: bool
    # Like for like with the plan's totals: paid from the shift's start to each vehicle's release.
    paid_hours: float | None = None
    hours_cost: float | None = None
    fuel_cost: float | None = None
    # The plan's policies: the plan's own money by the same rule (None for a dispatcher).
    planned_cost: float | None = None


class PlanDocument(BaseModel):
    # planned; infeasible (the goals cannot be met: the sentence says why); failed (the solver did not
    # reach a plan within its limits: no plan is given as if it were good).
    status: Literal["planned", "infeasible", "failed"]
    message: str
    name: str
    currency: str
    shift_length_h: float
    fuel_model: str
    fuel_note: str
    travel_model: str
    totals: PlanTotals | None
    goals: list[GoalOutcome]
    binding_constraints: list[BindingConstraintOut]
    infeasibility: InfeasibilityOut | None
    allocation: dict[str, Any]
    earthworks: dict[str, Any]
    faces: list[FaceOut]
    dumps: list[DumpOut]
    candidates: list[CandidateOut]
    interpolation_check: dict[str, Any]
    vehicles: list[VehicleOut]
    cycles: list[CycleOut]
    simulation: list[PolicyOutcome]
    timings_s: dict[str, float]
