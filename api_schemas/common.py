"""Shared field types for the wire models."""

from __future__ import annotations

from typing import Annotated, Any, Literal

from pydantic import BaseModel, BeforeValidator, ConfigDict, Field, GetJsonSchemaHandler
from pydantic.json_schema import JsonSchemaValue
from pydantic_core import CoreSchema, PydanticCustomError

from api_schemas.json_schema_bounds import with_json_schema_bounds


def _not_text_or_boolean(value: Any) -> Any:
    """Refuse text and booleans where a number is meant (decision #506).

    Pydantic's lax mode reads ``"2"`` and ``true`` as numbers, where the OpenAPI document (JSON
    Schema) says ``integer`` or ``number``; its strict mode would also refuse ``2.0`` for an integer,
    which JSON Schema counts as one, and the engine's own numpy numbers.
    """
    if isinstance(value, str | bytes | bool):
        raise PydanticCustomError("number_type", "Input should be a number, not text or true/false")
    return value


# A number given as a number: 2 and 2.0, never "2" or true. It comes LAST in an Annotated alias
# (decision #641): a before-validator runs outermost-first, so it still checks the raw input before
# anything else, and the bounds before it sit on the number schema itself, where pydantic writes them
# as JSON Schema (minimum, exclusiveMinimum, ...). A bound after it can only wrap it, and pydantic
# then writes the bound's Python name (gt, ge) into the document (pydantic issue #11576).
AsNumber = BeforeValidator(_not_text_or_boolean)
# An integer on the wire: 2 or 2.0 (JSON Schema's integer), never "2" or true.
WireInt = Annotated[int, AsNumber]
# Every float on the wire is finite: a NaN or infinity in a scenario is an error, not a value.
FiniteFloat = Annotated[float, Field(allow_inf_nan=False), AsNumber]
NonNegativeFloat = Annotated[float, Field(ge=0.0, allow_inf_nan=False), AsNumber]
PositiveFloat = Annotated[float, Field(gt=0.0, allow_inf_nan=False), AsNumber]
# Text stored in a database column: PostgreSQL text cannot hold NUL characters.
NO_NUL_PATTERN = r"^[^\x00]*$"


class StrictModel(BaseModel):
    """Refuses unknown fields, so a misspelt key is an error rather than a silent default."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    @classmethod
    def __get_pydantic_json_schema__(cls, core_schema: CoreSchema, handler: GetJsonSchemaHandler) -> JsonSchemaValue:
        """The model's JSON Schema, with every bound under its JSON Schema name (decision #641).

        A bound a field adds to a nullable or union number (``WireInt | None = Field(None, ge=1)``)
        lands beside AsNumber, not on the number schema, and pydantic writes it as ``ge``.
        """
        json_schema = handler(core_schema)
        with_json_schema_bounds(handler.resolve_ref_schema(json_schema))
        return json_schema


# A bound is [low, high]; null for either end means unbounded on that side.
Bound = tuple[FiniteFloat | None, FiniteFloat | None]


# The gear of each moving stage: "fixed", the machine's planning gear (the report's single ratio);
# "search", the best of the machine's gear set per stage (worksite_engine/optimal_control/gears.py).
GearSelection = Literal["fixed", "search"]


class Solver(StrictModel):
    # The iteration budget of a cold solve: with the warm starts' it decides whether a solve converges.
    max_iterations: WireInt = Field(500, ge=1, le=10_000)
    tolerance: FiniteFloat = Field(1e-6, gt=0.0, lt=1.0)
    # A wall-clock safety net per IPOPT call, never the deciding budget: a solve it stops is a transient
    # failure of that run, never stored (the engine's SAFETY_WALL_TIME_S, decisions #781-#782).
    max_wall_time_s: FiniteFloat = Field(600.0, gt=0.0, le=3600.0)
