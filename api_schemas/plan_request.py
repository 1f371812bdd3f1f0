"""What a site manager asks of a shift plan: goals, fleet, rates, constraints and weather (report sec. 2.1.3).

The body of ``POST /sites/{id}/plans`` and, with the site's files named, of ``worksite plan --site``.
Poses are in site metres, headings in radians from +x (east), counter-clockwise.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Literal

from pydantic import ConfigDict, Field, ValidationError, model_validator
from pydantic.json_schema import JsonDict
from pydantic_core import PydanticCustomError

from api_schemas.common import NO_NUL_PATTERN, FiniteFloat, NonNegativeFloat, PositiveFloat, StrictModel, WireInt
from api_schemas.scenario import ScenarioFileError, describe_validation_error, read_json_file

Identifier = str  # ids are short names a site manager types: "north pad", "T1"
MoistureState = Literal["dry", "moist", "wet", "saturated"]
ID_FIELD = Field(min_length=1, max_length=64, pattern=NO_NUL_PATTERN)

# Bounds on what one plan request may ask for: each keeps the work a plan job allocates (candidate
# solves, the allocation's variables, the simulation's events) bounded, and the allocation's MILP
# within the coefficient range HiGHS solves reliably (decisions #621-#629).
# A shift is at most a day.
MAX_SHIFT_LENGTH_H = 24.0
# Six minutes: about eight cycles of 45 s; a shorter block holds so few cycles that the move reserve
# each arrival is charged (minutes) decides it, and the allocation's size grows with the blocks.
MIN_BLOCK_LENGTH_H = 0.1
# Blocks a shift is split into (shift / block): a 10 h shift in 6-minute blocks. The allocation has
# variables per vehicle, candidate and block; at 100 blocks the 10-loader benchmark site is 22,000.
MAX_BLOCKS_PER_SHIFT = 100
# Goals, dump points and placed faces of one request: a site of tens of cut regions and truck stands.
MAX_GOALS = 50
MAX_DUMPS = 50
MAX_FACES = 50
# Fleet entries are machine models, each given once (with its count).
MAX_FLEET_ENTRIES = 20
# Loaders of one plan, all entries together: ten times the benchmark site's fleet.
MAX_FLEET_VEHICLES = 100
# One tonne, a fifth of the smallest shipped loader's 5 t bucket: a goal is at least part of a bucket.
# Far below it (1e-300 t) a goal sits under HiGHS's feasibility tolerance and is "met" by zero cycles.
MIN_GOAL_TONNES = 1.0
# Ten megatonnes: over four times what the largest fleet allowed (100 loaders of 10 t buckets at 40 s
# cycles, 900 t/h each) moves in 24 h; a goal above it cannot be met by any plan.
MAX_GOAL_TONNES = 1e7
# Money is in any currency (``currency``); the bounds are generous euro figures times 1e6, the
# weakest currency unit in circulation (about a millionth of a euro), and keep every cost in the
# MILP (per cycle up to about 2e7, per shift up to about 3e12) far inside HiGHS's infinity (1e20)
# and within 1e9 of the other coefficients (seconds, tonnes, cubic metres).
MAX_FUEL_PRICE_PER_L = 1e7  # 10 EUR a litre
MAX_RATE_PER_H = 1e9  # 1,000 EUR an hour for a machine, or for its operator
MAX_OPERATING_COST = 1e13  # above what 100 loaders at the top rates cost in 24 h (3e12)
# A truck stand: 200 trucks (truck_count's maximum) of 500 t hauling once an hour.
MAX_HAUL_RATE_T_PER_H = 1e5
# A truck's payload: a one-tonne dumper to the largest haul trucks (450 t).
MIN_TRUCK_PAYLOAD_KG = 1_000.0
MAX_TRUCK_PAYLOAD_KG = 500_000.0
# A fill zone: the bank volume of the largest earth dams (1e8 m^3).
MAX_FILL_CAPACITY_BANK_M3 = 1e8
# numpy's SeedSequence takes any non-negative integer; 32 bits is what every numpy generator and
# HiGHS's random_seed option accept, and plenty to tell runs apart.
MAX_SEED = 2**32 - 1


def _refuse(sentence: str) -> PydanticCustomError:
    """A refusal whose message is the sentence alone (not pydantic's "Value error, ...")."""
    return PydanticCustomError("plan_request", sentence)


def _repeated(ids: list[str]) -> list[str]:
    """The ids given more than once, each named once, in the order they first repeat."""
    seen: set[str] = set()
    twice: dict[str, None] = {}
    for item in ids:
        if item in seen:
            twice[item] = None
        seen.add(item)
    return list(twice)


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
    haul_rate_t_per_h: PositiveFloat | None = Field(None, le=MAX_HAUL_RATE_T_PER_H)
    # Truck stand: one truck's payload (default 28 t).
    truck_payload_kg: PositiveFloat | None = Field(None, ge=MIN_TRUCK_PAYLOAD_KG, le=MAX_TRUCK_PAYLOAD_KG)
    capacity_bank_m3: PositiveFloat | None = Field(None, le=MAX_FILL_CAPACITY_BANK_M3)  # fill zone: bank m^3 it takes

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
    dump_ids: list[str] = Field(min_length=1, max_length=MAX_DUMPS, json_schema_extra={"uniqueItems": True})
    tonnes: FiniteFloat = Field(ge=MIN_GOAL_TONNES, le=MAX_GOAL_TONNES)

    @model_validator(mode="after")
    def _dumps_once(self) -> GoalSpec:
        twice = _repeated(self.dump_ids)
        if twice:
            raise _refuse(f"goal {self.goal_id} names dump point {', '.join(twice)} more than once: name each once")
        return self


class FleetEntry(StrictModel):
    """``count`` machines of one model, what an hour of each costs, and where they start the shift."""

    machine_model: str = ID_FIELD
    count: WireInt = Field(ge=1, le=MAX_FLEET_VEHICLES)
    # Ownership, maintenance and tyres per engine hour.
    machine_rate_per_h: NonNegativeFloat = Field(le=MAX_RATE_PER_H)
    operator_rate_per_h: NonNegativeFloat = Field(0.0, le=MAX_RATE_PER_H)  # operator or remote supervision per hour
    start_x_m: FiniteFloat | None = None  # default: the first face
    start_y_m: FiniteFloat | None = None


class ShiftSpec(StrictModel):
    shift_length_h: PositiveFloat = Field(10.0, le=MAX_SHIFT_LENGTH_H)
    # The allocation's time block; at least MIN_BLOCK_LENGTH_H, at most the shift, and at most
    # MAX_BLOCKS_PER_SHIFT blocks to a shift.
    block_length_h: FiniteFloat = Field(1.0, ge=MIN_BLOCK_LENGTH_H, le=MAX_SHIFT_LENGTH_H)
    max_operating_cost: NonNegativeFloat | None = Field(None, le=MAX_OPERATING_COST)
    fuel_price_per_l: NonNegativeFloat = Field(1.50, le=MAX_FUEL_PRICE_PER_L)
    currency: str = Field("EUR", min_length=1, max_length=8, pattern=NO_NUL_PATTERN)

    @model_validator(mode="after")
    def _blocks_fit_the_shift(self) -> ShiftSpec:
        if self.block_length_h > self.shift_length_h:
            raise _refuse(
                f"block_length_h is {self.block_length_h:g} h, longer than the shift's {self.shift_length_h:g} h: "
                "give a block no longer than the shift"
            )
        blocks = math.ceil(self.shift_length_h / self.block_length_h - 1e-9)
        if blocks > MAX_BLOCKS_PER_SHIFT:
            shortest = self.shift_length_h / MAX_BLOCKS_PER_SHIFT
            raise _refuse(
                f"a {self.shift_length_h:g} h shift in blocks of {self.block_length_h:g} h is {blocks} blocks, more "
                f"than the {MAX_BLOCKS_PER_SHIFT} a plan may have: give blocks of at least {shortest:.3g} h"
            )
        return self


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
    seed: WireInt = Field(1, ge=0, le=MAX_SEED)
    cycle_time_cv: FiniteFloat = Field(0.10, ge=0.0, le=0.5)  # decision #108


class PlanRequest(StrictModel):
    name: str = Field("shift plan", max_length=200, pattern=NO_NUL_PATTERN)
    goals: list[GoalSpec] = Field(min_length=1, max_length=MAX_GOALS)
    fleet: list[FleetEntry] = Field(min_length=1, max_length=MAX_FLEET_ENTRIES)
    dumps: list[DumpPointSpec] = Field(min_length=1, max_length=MAX_DUMPS)
    # Empty: one face proposed per cut region.
    faces: list[FacePlacement] = Field(default_factory=list, max_length=MAX_FACES)
    shift: ShiftSpec = ShiftSpec()
    weather: WeatherSpec = WeatherSpec()
    options: PlanOptions = PlanOptions()

    @model_validator(mode="after")
    def _ids_and_references(self) -> PlanRequest:
        """Refused here, before anything is stored: what would otherwise fail in the job (decision #626)."""
        for what, ids in (
            ("goal", [g.goal_id for g in self.goals]),
            ("dump point", [d.dump_id for d in self.dumps]),
            ("face", [f.face_id for f in self.faces]),
        ):
            twice = _repeated(ids)
            if twice:
                raise _refuse(f"{what} id {', '.join(twice)} is given more than once: give each {what} its own id")
        models = _repeated([entry.machine_model for entry in self.fleet])
        if models:
            raise _refuse(
                f"the fleet lists machine model {', '.join(models)} more than once: "
                "give each model once, with its count"
            )
        vehicles = sum(entry.count for entry in self.fleet)
        if vehicles > MAX_FLEET_VEHICLES:
            raise _refuse(
                f"the fleet has {vehicles} loaders, more than the {MAX_FLEET_VEHICLES} one plan may have: "
                "plan the site in parts"
            )
        dump_ids = {d.dump_id for d in self.dumps}
        for goal in self.goals:
            unknown = [d for d in goal.dump_ids if d not in dump_ids]
            if unknown:
                raise _refuse(
                    f"goal {goal.goal_id} names dump point {', '.join(unknown[:5])}, which the request's dumps do not "
                    f"have (they are {', '.join(sorted(dump_ids)[:10])})"
                )
        for i, first in enumerate(self.goals):
            for second in self.goals[i + 1 :]:
                shared = sorted(set(first.dump_ids) & set(second.dump_ids))
                if first.region_id == second.region_id and shared:
                    raise _refuse(
                        f"goals {first.goal_id} and {second.goal_id} both count tonnes from region {first.region_id} "
                        f"to {', '.join(shared)}: merge them into one goal or give them different dump points"
                    )
        return self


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
