"""Cycle scenario files (``"kind": "cycle"``): the whole short loading cycle, digging included.

The cycle starts at the dump pose with the bucket just emptied, backs out, drives to the pile,
digs (driving into it, then stationary), backs out and drives to the dump pose again with the
bucket raised: the report's six stages (sec. 2.2.3, eq. 92-173).
"""

from __future__ import annotations

from typing import Literal

from pydantic import Field, model_validator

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

# Points of a polyline pile: every vertex adds a term to the pile height at every collocation point
# of the NLP, so its size drives the problem's memory. 200 is a 100 m section at 0.5 m steps, twelve
# times the 17-point section a plan's face gives (decision #630).
MAX_POLYLINE_POINTS = 200


class PileSpec(StrictModel):
    """Where the pile is and its cross-section along the loader's approach.

    (x_m, y_m) is the pile's toe, where the bucket first touches it; ``heading_rad`` is the
    direction the loader faces when it digs into it. Profile parameters (pile frame: distance
    from the toe into the pile, height above the toe), by ``profile``:

    * ``parabola``: ``peak_height_m``, ``peak_distance_m`` (default the report's 3 m at 4 m);
    * ``straight``: ``slope_rad``, optional ``crest_height_m``;
    * ``curve``: ``toe_slope_rad``, ``max_height_m``;
    * ``polyline``: ``distances_m``, ``heights_m`` (a terrain cross-section).
    """

    profile: Literal["parabola", "straight", "curve", "polyline"] = "parabola"
    x_m: FiniteFloat
    y_m: FiniteFloat
    heading_rad: FiniteFloat
    peak_height_m: PositiveFloat | None = None
    peak_distance_m: PositiveFloat | None = None
    slope_rad: PositiveFloat | None = None
    crest_height_m: PositiveFloat | None = None
    toe_slope_rad: PositiveFloat | None = None
    max_height_m: PositiveFloat | None = None
    distances_m: list[FiniteFloat] | None = Field(None, max_length=MAX_POLYLINE_POINTS)
    heights_m: list[FiniteFloat] | None = Field(None, max_length=MAX_POLYLINE_POINTS)

    def profile_spec(self) -> dict[str, object]:
        """The profile alone, as :func:`worksite_engine.soil.pile_profiles.pile_profile_from_spec` reads it."""
        spec: dict[str, object] = {"profile": self.profile}
        for name in PileSpec.model_fields:
            if name not in ("profile", "x_m", "y_m", "heading_rad") and getattr(self, name) is not None:
                spec[name] = getattr(self, name)
        if self.profile == "parabola":
            spec.setdefault("peak_height_m", 3.0)  # report sec. 2.2.2.5, eq. 86-89 (docs/model-decisions.md)
            spec.setdefault("peak_distance_m", 4.0)
        return spec


class DumpPose(StrictModel):
    """Where the loader dumps into the truck; the cycle starts and ends here."""

    x_m: FiniteFloat
    y_m: FiniteFloat
    heading_rad: FiniteFloat
    # Lift-cylinder extension at the dump (m); 0.8 m puts the bucket pin at about 3.9 m on reference-midsize.
    lift_cylinder_m: NonNegativeFloat = 0.8


class CycleWeights(StrictModel):
    """Cost = time * T / T_human + fuel * m_fuel / m_fuel_human (eq. 118); the report's 0.35 / 0.65."""

    time: NonNegativeFloat = 0.35
    fuel: NonNegativeFloat = 0.65

    @model_validator(mode="after")
    def _not_both_zero(self) -> CycleWeights:
        if self.time == 0.0 and self.fuel == 0.0:
            raise ValueError("at least one of the time and fuel weights must be positive")
        return self


class HumanReference(StrictModel):
    """The human cycle eq. 118 normalizes by: by default the human-like baseline of ``worksite evaluate``."""

    cycle_time_s: PositiveFloat = 45.0
    fuel_g: PositiveFloat = 115.9


class CycleBounds(StrictModel):
    """Site limits for the vehicle's position (null: 15 m around the pile and the dump pose)."""

    x_m: Bound | None = None
    y_m: Bound | None = None
    transport_stage_duration_s: Bound = (0.5, 30.0)
    digging_stage_duration_s: Bound = (0.2, 10.0)


class CycleMesh(StrictModel):
    transport_intervals_per_stage: WireInt = Field(20, ge=5, le=200)
    digging_intervals_per_stage: WireInt = Field(12, ge=4, le=200)
    collocation_degree: WireInt = Field(3, ge=1, le=9)


class CycleScenario(StrictModel):
    kind: Literal["cycle"]
    name: str = Field("cycle", max_length=200, pattern=NO_NUL_PATTERN)
    description: str = ""
    machine: str
    payload_kg: PositiveFloat
    material: str = "gravel"
    moisture: Literal["dry", "moist", "wet", "saturated"] = "moist"
    # "fee": the fundamental earthmoving equation for the material; "constant_15kN": the report's simplification.
    resistance: Literal["fee", "constant_15kN"] = "fee"
    # The ground's rolling resistance coefficient where the loader drives (wet or soft ground rolls
    # heavier); null: the machine file's, for a compacted site.
    rolling_resistance: FiniteFloat | None = Field(None, ge=0.005, le=0.3)
    pile: PileSpec
    dump: DumpPose
    start_engine_speed_rad_s: FiniteFloat = 120.0  # eq. 132
    gear_selection: GearSelection = "fixed"
    weights: CycleWeights = CycleWeights()
    human_reference: HumanReference = HumanReference()
    bounds: CycleBounds = CycleBounds()
    mesh: CycleMesh = CycleMesh()
    solver: Solver = Solver()
    # Where a solve without a warm start begins (docs/model-decisions.md #67): "geometric", a guessed V,
    # dig path and V, restarting from the separately solved phases if that fails; "solved_phases", from
    # the phases at once (slower on typical cycles, sometimes a better optimum on hard ones).
    initial_guess: Literal["geometric", "solved_phases"] = "geometric"
