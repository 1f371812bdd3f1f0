"""Optimization results: ``solution.json``, and the API's result resource.

A solution whose status is ``failed`` carries the reason in ``message`` and
no trajectory: a failed solve is never handed on as a plan.
"""

from __future__ import annotations

from typing import Literal

from pydantic import BaseModel


class StageSummary(BaseModel):
    name: str
    duration_s: float
    fuel_g: float
    # The engaged gear (1 = first, in the stage's direction) and its turbine-to-final-drive ratio; null in
    # neutral (the standing digging stage).
    gear: int | None = None
    gear_ratio: float | None = None


class GearTrialSummary(BaseModel):
    """One solve of a gear search (scenario ``gear_selection: "search"``)."""

    gears: list[int | None]  # per stage, as in ``stages``
    status: str  # "optimal", "failed", or "cannot hold the stop" (not solved: see the README)
    cost: float | None
    kept: bool  # it became the best so far


class Verification(BaseModel):
    """The returned controls replayed through the same model by an independent adaptive integrator."""

    method: str
    final_position_error_m: float
    max_position_error_m: float
    fuel_error_fraction: float
    final_heading_error_rad: float
    final_lift_cylinder_error_m: float
    position_tolerance_m: float
    fuel_tolerance_fraction: float
    passed: bool


class SolverStatistics(BaseModel):
    solver: str
    return_status: str
    iterations: int
    construction_time_s: float
    ipopt_time_s: float


class TransportSolution(BaseModel):
    status: Literal["optimal", "failed"]
    message: str
    scenario: str
    machine: str
    cost: float | None
    cycle_time_s: float | None
    fuel_g: float | None
    solve_time_s: float
    iterations: int
    stages: list[StageSummary]
    # Column name -> values on the time grid; "stage" holds stage names, every other column numbers.
    trajectory: dict[str, list[float] | list[str]] | None
    verification: Verification | None
    solver: SolverStatistics
    # Every solve of the gear search, in order; empty with gear_selection "fixed".
    gear_search: list[GearTrialSummary] = []


class ParetoPoint(BaseModel):
    weight_time: float
    weight_fuel: float
    status: Literal["optimal", "failed"]
    cycle_time_s: float | None
    fuel_g: float | None
    message: str


class ParetoCurve(BaseModel):
    scenario: str
    machine: str
    points: list[ParetoPoint]
    monotone: bool
