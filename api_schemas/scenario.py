"""Scenario files: what to optimize. JSON on disk, and the body of the API's scenario resource.

Defaults are the report's (shared/reference/wheel-loader-energy-report.txt,
sec. 2.2.1.5, eq. 55-64) unless a field says otherwise. A bound is a two-element list ``[low, high]``;
``null`` for either end means unbounded on that side.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated, Literal

from pydantic import Field, TypeAdapter, ValidationError, model_validator

from api_schemas.common import (
    NO_NUL_PATTERN,
    Bound,
    FiniteFloat,
    GearSelection,
    NonNegativeFloat,
    PositiveFloat,
    Solver,
    StrictModel,
    WireInt,
)
from api_schemas.cycle_scenario import CycleScenario


class StartPose(StrictModel):
    """Where the cycle starts: at rest (final-drive speed 0), bucket at rest, wheels straight."""

    x_m: FiniteFloat
    y_m: FiniteFloat
    heading_rad: FiniteFloat
    lift_cylinder_m: FiniteFloat
    engine_speed_rad_s: FiniteFloat = 90.0  # eq. 55
    steering_rad: FiniteFloat = 0.0  # eq. 55


class EndPose(StrictModel):
    """Where the cycle ends: at rest with the bucket at rest; engine speed and steering are free (eq. 56)."""

    x_m: FiniteFloat
    y_m: FiniteFloat
    heading_rad: FiniteFloat
    lift_cylinder_m: FiniteFloat


class Weights(StrictModel):
    """Cost = time * cycle time (s) + fuel * fuel (g), eq. 49."""

    time: NonNegativeFloat = 100.0
    fuel: NonNegativeFloat = 1.0

    @model_validator(mode="after")
    def _not_both_zero(self) -> Weights:
        if self.time == 0.0 and self.fuel == 0.0:
            raise ValueError("at least one of the time and fuel weights must be positive")
        return self


class TransportBounds(StrictModel):
    """State, control and duration bounds of the two transport stages (eq. 57-64).

    ``null`` for a machine-dependent bound (engine speed, fuel injection, brake
    torque) takes the machine model's own limit; for ``reference-midsize`` those
    are the report's values. ``null`` for a position bound is 15 m around the
    start and end poses.
    """

    engine_speed_rad_s: Bound | None = None
    reverse_final_drive_speed_rad_s: Bound = (-120.0, 0.0)
    forward_final_drive_speed_rad_s: Bound = (0.0, 100.0)
    # null: 15 m around the start and end poses, as a cycle's bounds are around its pile and dump
    # (the report's scene had [-4, 10] and no y bound); [null, null] is unbounded.
    x_m: Bound | None = None
    y_m: Bound | None = None
    # null: the machine's articulation stops (the report's +-pi/4 is wider than a 40-degree frame can turn).
    steering_rad: Bound | None = None
    # (0, 5) when the scenario raises the bucket (eq. 57/61); a lowering scenario defaults to (-5, 0).
    lift_cylinder_speed_m_s: Bound | None = None
    fuel_injection_mg_per_cycle: Bound | None = None
    steering_rate_rad_s: Bound = (-2.0, 2.0)
    lift_cylinder_accel_m_s2: Bound = (-5.0, 5.0)
    brake_torque_n_m: Bound | None = None
    # Not in the report: keeps each stage's free duration finite, so an unreachable pose fails.
    # Positive and finite at both ends, as the schema says (the check below remains for its sentence).
    stage_duration_s: tuple[PositiveFloat, FiniteFloat] = (0.5, 30.0)

    @model_validator(mode="after")
    def _ordered(self) -> TransportBounds:
        for name, bound in self:
            if bound is None:
                continue
            low, high = bound
            if low is not None and high is not None and low > high:
                raise ValueError(f"bound {name}: low {low} is above high {high}")
        low, high = self.stage_duration_s
        if low is None or high is None or low <= 0:
            raise ValueError("bound stage_duration_s needs a positive low and a finite high")
        return self


class Mesh(StrictModel):
    intervals_per_stage: WireInt = Field(30, ge=5, le=400)
    collocation_degree: WireInt = Field(3, ge=1, le=9)


class TransportScenario(StrictModel):
    """The V-shape transport phase: reverse from the pile to a free midpoint, then forward to the dump."""

    kind: Literal["transport"]
    name: str = Field("transport", max_length=200, pattern=NO_NUL_PATTERN)
    # "raise": the report's transport with lifting (eq. 36 lift power); "lower": the bucket is lowered
    # under gravity on the way back from the dump (no lifting work).
    lift: Literal["raise", "lower"] = "raise"
    description: str = ""
    machine: str
    payload_kg: NonNegativeFloat
    start: StartPose
    end: EndPose
    gear_selection: GearSelection = "fixed"
    weights: Weights = Weights()
    bounds: TransportBounds = TransportBounds()
    mesh: Mesh = Mesh()
    solver: Solver = Solver()


# Every kind of scenario the planner optimizes, told apart by "kind".
Scenario = Annotated[TransportScenario | CycleScenario, Field(discriminator="kind")]
_SCENARIO_ADAPTER: TypeAdapter[TransportScenario | CycleScenario] = TypeAdapter(Scenario)


class ScenarioFileError(ValueError):
    """A scenario file is unreadable or not a valid scenario; the message lists each bad field."""


def describe_validation_error(error: ValidationError) -> str:
    """One line per bad field: ``end.x_m: Input should be a finite number``."""
    lines = []
    for item in error.errors():
        path = ".".join(str(part) for part in item["loc"]) or "(top level)"
        lines.append(f"{path}: {item['msg']}")
    return "\n".join(lines)


def parse_scenario(document: object, source: str = "scenario") -> TransportScenario | CycleScenario:
    try:
        return _SCENARIO_ADAPTER.validate_python(document)
    except ValidationError as exc:
        raise ScenarioFileError(f"{source} is not a valid scenario:\n{describe_validation_error(exc)}") from exc


def read_json_file(path: Path, what: str) -> object:
    """A JSON file's document; an unreadable file or bad JSON is a ScenarioFileError saying where."""
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise ScenarioFileError(f"cannot read {what} {path}: {exc.strerror}") from exc
    try:
        return json.loads(text)
    except json.JSONDecodeError as exc:
        raise ScenarioFileError(
            f"{path} is not valid JSON: {exc.msg} at line {exc.lineno}, column {exc.colno}"
        ) from exc


def load_scenario_file(path: Path) -> TransportScenario | CycleScenario:
    return parse_scenario(read_json_file(path, "scenario file"), source=str(path))
