"""Shared field types for the wire models."""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import BaseModel, ConfigDict, Field

# Every float on the wire is finite: a NaN or infinity in a scenario is an error, not a value.
FiniteFloat = Annotated[float, Field(allow_inf_nan=False)]
NonNegativeFloat = Annotated[float, Field(ge=0.0, allow_inf_nan=False)]
PositiveFloat = Annotated[float, Field(gt=0.0, allow_inf_nan=False)]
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
    max_iterations: int = Field(500, ge=1, le=10_000, strict=True)
    tolerance: float = Field(1e-6, gt=0.0, lt=1.0)
    max_wall_time_s: float = Field(60.0, gt=0.0, le=3600.0)
