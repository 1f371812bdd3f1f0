"""The machines' objective: weighted time and fuel, as two cost terms every stage lists.

The transport problem weighs seconds and grams as the scenario gives (report eq. 49); the loading
cycle normalizes each by a human cycle's (eq. 118). Either way the weights are problem parameters,
given per solve, so a built problem serves any weights.
"""

from __future__ import annotations

from worksite_engine.optimal_control.terms import Cost, DurationCost, RunningCost
from worksite_engine.vehicle.control_models import ControlModel

WEIGHT_TIME, WEIGHT_FUEL = "weight_time", "weight_fuel"
# The model parameter every moving stage takes from the solve: what the bucket carries, kg.
PAYLOAD = "payload_kg"
# The transport and cycle problems' parameters ahead of any shared model parameter (a pile's shape).
PROBLEM_PARAMETERS: tuple[str, ...] = (PAYLOAD, WEIGHT_TIME, WEIGHT_FUEL)


def time_and_fuel(model: ControlModel) -> tuple[Cost, ...]:
    """The stage's duration, weighted by ``weight_time`` per s, and its fuel, by ``weight_fuel`` per g."""
    return DurationCost("time_s", WEIGHT_TIME), RunningCost("fuel_g", WEIGHT_FUEL, model.fuel_rate_g_s)


def time_fuel_weights(time_per_s: float, fuel_per_g: float) -> dict[str, float]:
    """The problem parameters of the weights."""
    return {WEIGHT_TIME: time_per_s, WEIGHT_FUEL: fuel_per_g}
