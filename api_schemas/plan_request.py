"""What a site manager asks of a shift plan: goals, fleet, rates, constraints and weather (report sec. 2.1.3).

The body of ``POST /sites/{id}/plans`` and, with the site's files named, of ``worksite plan --site``.
Poses are in site metres, headings in radians from +x (east), counter-clockwise.
"""

from __future__ import annotations

from pathlib import Path
from typing import Literal

from pydantic import ConfigDict, Field, ValidationError, model_validator
from pydantic.json_schema import JsonDict

from api_schemas.common import NO_NUL_PATTERN, FiniteFloat, NonNegativeFloat, PositiveFloat, StrictModel, WireInt
from api_schemas.scenario import ScenarioFileError, describe_validation_error, read_json_file

Identifier = str  # ids are short names a site manager types: "north pad", "T1"
MoistureState = Literal["dry", "moist", "wet", "saturated"]
ID_FIELD = Field(min_length=1, max_length=64, pattern=NO_NUL_PATTERN)


class FacePlacement(StrictModel):
    """A dig face the site manager places: the loader's toe pose on a cut region's edge.

    Without ``heading_rad`` the face looks up the terrain's slope there. ``region_id`` is the cut region
    it digs (C1, C2 ... by volume, as ``GET /sites/{id}/cutfill`` lists them); by default the one nearest.
    """

    face_id: str = ID_FIELD
    x_m: FiniteFloat
    y_m: FiniteFloat
    heading_rad: FiniteFloat | None = None
    region_id: str | None = None


# The kind rule of _kind_fields below, as JSON Schema (if/then), so the OpenAPI document states it (decision #643).
NOT_NULL: JsonDict = {"not": {"type": "null"}}
DUMP_KIND_RULES: JsonDict = {
    "allOf": [
        {
            "if": {"properties": {"kind": {"const": kind}}, "required": ["kind"]},
            "then": {"required": list(needed), "properties": dict.fromkeys(needed, NOT_NULL)},
        }
        for kind, needed in (("truck", ("truck_count", "haul_rate_t_per_h")), ("fill", ("capacity_bank_m3",)))
    ]
}


class DumpPointSpec(StrictModel):
    """Where loaders dump: a truck stand or a fill zone. The pose is the loader's as it dumps."""

    model_config = ConfigDict(json_schema_extra=DUMP_KIND_RULES)
    dump_id: str = ID_FIELD
    kind: Literal["truck", "fill"]
    x_m: FiniteFloat
    y_m: FiniteFloat
    heading_rad: FiniteFloat
    truck_count: WireInt | None = Field(None, ge=1, le=200)  # truck stand: trucks serving it
    # Truck stand: what its trucks carry away per hour not counting loading: count x payload over the
    # time a truck is away (haul, tip, return). Loading time comes on top (docs/model-decisions.md).
    haul_rate_t_per_h: PositiveFloat | None = None
    truck_payload_kg: PositiveFloat | None = None  # truck stand: one truck's payload (default 28 t)
    capacity_bank_m3: PositiveFloat | None = None  # fill zone: bank m^3 it takes

    @model_validator(mode="after")
    def _kind_fields(self) -> DumpPointSpec:
        if self.kind == "truck" and (self.truck_count is None or self.haul_rate_t_per_h is None):
            raise ValueError(f"truck stand {self.dump_id} needs truck_count and haul_rate_t_per_h")
        if self.kind == "fill" and self.capacity_bank_m3 is None:
            raise ValueError(f"fill zone {self.dump_id} needs capacity_bank_m3")
        return self


class GoalSpec(StrictModel):
    """Move at least ``tonnes`` from cut region ``region_id`` to any of ``dump_ids`` by the shift's end."""

    goal_id: str = ID_FIELD
    region_id: str = ID_FIELD
    dump_ids: list[str] = Field(min_length=1)
    tonnes: PositiveFloat


class FleetEntry(StrictModel):
    """``count`` machines of one model, what an hour of each costs, and where they start the shift."""

    machine_model: str = ID_FIELD
    count: WireInt = Field(ge=1, le=100)
    machine_rate_per_h: NonNegativeFloat  # ownership, maintenance and tyres per engine hour
    operator_rate_per_h: NonNegativeFloat = 0.0  # operator or remote supervision per hour
    start_x_m: FiniteFloat | None = None  # default: the first face
    start_y_m: FiniteFloat | None = None


class ShiftSpec(StrictModel):
    shift_length_h: PositiveFloat = Field(10.0, le=24.0)
    block_length_h: PositiveFloat = 1.0
    max_operating_cost: NonNegativeFloat | None = None
    fuel_price_per_l: NonNegativeFloat = 1.50
    currency: str = Field("EUR", min_length=1, max_length=8, pattern=NO_NUL_PATTERN)


class WeatherSpec(StrictModel):
    """The ground's moisture state after the weather: for every soil class, or per class.

    ``moisture`` also sets the haul ground's rolling resistance (wet 5 %, saturated 10 %, else the
    machine's 3 %); a class's own state sets its digging forces and densities.
    """

    moisture: MoistureState = "moist"
    moisture_by_class: dict[str, MoistureState] = Field(default_factory=dict)


class PlanOptions(StrictModel):
    cell_size_m: PositiveFloat = 1.0
    tolerance_m: NonNegativeFloat = 0.05
    # Face advance: cycles solved at this many toe positions from untouched to fully dug, interpolated between.
    advance_points: WireInt = Field(4, ge=2, le=9)
    # Soil class of faces the material map does not cover (or of every face, when the site has none).
    default_material: str = "gravel"
    # The shift simulation's seed and cycle-time variation (coefficient of variation).
    seed: WireInt = 1
    cycle_time_cv: FiniteFloat = Field(0.10, ge=0.0, le=0.5)  # decision #108


class PlanRequest(StrictModel):
    name: str = Field("shift plan", max_length=200, pattern=NO_NUL_PATTERN)
    goals: list[GoalSpec] = Field(min_length=1)
    fleet: list[FleetEntry] = Field(min_length=1)
    dumps: list[DumpPointSpec] = Field(min_length=1)
    faces: list[FacePlacement] = Field(default_factory=list)  # empty: one face proposed per cut region
    shift: ShiftSpec = ShiftSpec()
    weather: WeatherSpec = WeatherSpec()
    options: PlanOptions = PlanOptions()


class SiteFileRef(StrictModel):
    """A site file for the CLI: a path (relative to the site file) and its upload options."""

    path: str = Field(min_length=1)
    surface_name: str | None = None
    cell_size_m: PositiveFloat | None = None
    linear_unit: str | None = None


class SitePlanFile(PlanRequest):
    """``worksite plan --site FILE``: the plan request with the site's terrain, design and material files."""

    terrain: SiteFileRef
    design: SiteFileRef
    materials: SiteFileRef | None = None


def load_site_plan_file(path: Path) -> SitePlanFile:
    """Read ``worksite plan --site FILE``; every problem is a ScenarioFileError naming the field."""
    document = read_json_file(path, "site file")
    try:
        return SitePlanFile.model_validate(document)
    except ValidationError as exc:
        raise ScenarioFileError(f"{path} is not a valid site plan file:\n{describe_validation_error(exc)}") from exc
