"""Shared field types for the wire models."""

from __future__ import annotations

from typing import Annotated, Any, Literal

from pydantic import BaseModel, BeforeValidator, ConfigDict, Field
from pydantic_core import PydanticCustomError


def _not_text_or_boolean(value: Any) -> Any:
    """Refuse text and booleans where a number is meant (decision #506).

    Pydantic's lax mode reads ``"2"`` and ``true`` as numbers, where the OpenAPI document (JSON
    Schema) says ``integer`` or ``number``; its strict mode would also refuse ``2.0`` for an integer,
    which JSON Schema counts as one, and the engine's own numpy numbers.
    """
    if isinstance(value, str | bytes | bool):
        raise PydanticCustomError("number_type", "Input should be a number, not text or true/false")
    return value


# A number given as a number: 2 and 2.0, never "2" or true.
AsNumber = BeforeValidator(_not_text_or_boolean)
# An integer on the wire: 2 or 2.0 (JSON Schema's integer), never "2" or true.
WireInt = Annotated[int, AsNumber]
# Every float on the wire is finite: a NaN or infinity in a scenario is an error, not a value.
FiniteFloat = Annotated[float, AsNumber, Field(allow_inf_nan=False)]
NonNegativeFloat = Annotated[float, AsNumber, Field(ge=0.0, allow_inf_nan=False)]
PositiveFloat = Annotated[float, AsNumber, Field(gt=0.0, allow_inf_nan=False)]
# Text stored in a database column: PostgreSQL text cannot hold NUL characters.
NO_NUL_PATTERN = r"^[^\x00]*$"


class StrictModel(BaseModel):
    """Refuses unknown fields, so a misspelt key is an error rather than a silent default."""

    model_config = ConfigDict(extra="forbid", frozen=True)


# A bound is [low, high]; null for either end means unbounded on that side.
Bound = tuple[FiniteFloat | None, FiniteFloat | None]


# The gear of each moving stage: "fixed", the machine's planning gear (the report's single ratio);
# "search", the best of the machine's gear set per stage (worksite_engine/optimal_control/gears.py).
GearSelection = Literal["fixed", "search"]


class Solver(StrictModel):
    max_iterations: WireInt = Field(500, ge=1, le=10_000)
    tolerance: FiniteFloat = Field(1e-6, gt=0.0, lt=1.0)
    max_wall_time_s: FiniteFloat = Field(60.0, gt=0.0, le=3600.0)
