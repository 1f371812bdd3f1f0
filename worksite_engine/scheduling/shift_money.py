"""What a vehicle's shift costs: one rule for the plan and for every simulated shift (decisions #109, #112).

A vehicle is paid at both its rates from the shift's start until it is released, its last event's
end: cycles, moves and every wait between them, planned or queued. An operator on the shift's
roster and a machine hired by the hour are paid while they wait, so a plan that left its waits out
would not be the money the shift costs, nor comparable with its simulation or a dispatcher.

Fuel: each cycle's own (the optimizer's figure at the face's advance); a move at the vehicle's mean
cycle rate (a loader relocating drives as its cycles do, #109); a wait at idle.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

from worksite_engine.scheduling.instance import DIESEL_DENSITY_KG_PER_L, PlanInstance, Vehicle
from worksite_engine.units import G_PER_KG

SECONDS_PER_HOUR = 3600.0
# Fuel while standing (decision #109). Judgement: a 150-200 kW loader diesel at low idle burns a few
# litres an hour; 3 L/h.
IDLE_FUEL_G_PER_S = 3.0 * DIESEL_DENSITY_KG_PER_L * G_PER_KG / SECONDS_PER_HOUR


def move_fuel_rate_g_per_s(instance: PlanInstance, vehicle: Vehicle) -> float:
    """The vehicle's mean cycle fuel rate over its candidates: what it burns while it moves (#109)."""
    own = [c for c in instance.candidates_for(vehicle) if c.cycle_time_s > 0.0]
    return sum(c.fuel_g for c in own) / sum(c.cycle_time_s for c in own) if own else 0.0


@dataclass(frozen=True)
class ShiftMoney:
    """A vehicle's paid hours, fuel and money under the rule above."""

    paid_h: float  # shift start to release
    worked_h: float  # cycles and moves
    fuel_g: float
    fuel_cost: float
    hours_cost: float

    @property
    def cost(self) -> float:
        return self.fuel_cost + self.hours_cost

    @property
    def waited_h(self) -> float:
        return self.paid_h - self.worked_h


def shift_money(
    vehicle: Vehicle, instance: PlanInstance, release_s: float, worked_s: float, fuel_g: float
) -> ShiftMoney:
    """Money of a vehicle released at ``release_s`` that worked ``worked_s`` and burnt ``fuel_g`` in all."""
    litres = fuel_g / G_PER_KG / DIESEL_DENSITY_KG_PER_L
    paid_h = release_s / SECONDS_PER_HOUR
    return ShiftMoney(
        paid_h=paid_h,
        worked_h=worked_s / SECONDS_PER_HOUR,
        fuel_g=fuel_g,
        fuel_cost=litres * instance.constraints.fuel_price_per_l,
        hours_cost=paid_h * (vehicle.machine_rate_per_h + vehicle.operator_rate_per_h),
    )


def planned_fuel_g(
    instance: PlanInstance, vehicle: Vehicle, release_s: float, cycles: Iterable[tuple[float, float]], move_s: float
) -> float:
    """A plan's fuel by the rule: its cycles' (duration s, fuel g), its moves, and idle for the rest up to release."""
    cycles = list(cycles)
    cycle_s = sum(t for t, _ in cycles)
    waited_s = max(0.0, release_s - cycle_s - move_s)
    return sum(f for _, f in cycles) + move_s * move_fuel_rate_g_per_s(instance, vehicle) + waited_s * IDLE_FUEL_G_PER_S
