"""Scenario bounds and poses the transport problem and the loading cycle both read.

A scenario writes a bound as [low, high] with null ends; a null position bound is drawn
``POSITION_MARGIN_M`` around the scenario's poses, so scenarios can be written in site
coordinates; a null machine bound is the machine's own limit; an end heading is the
equivalent one nearest the start's, so no stage turns a full circle.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from api_schemas.scenario import Bound
from worksite_engine.optimal_control.stage import UNBOUNDED, Interval
from worksite_engine.vehicle.params import MachineParams

# A null position bound reaches this far, in m, beyond the scenario's poses on every side.
POSITION_MARGIN_M = 15.0


def interval_from_bound(bound: Bound) -> Interval:
    """A scenario bound [low, high] with null ends as an interval (null: unbounded on that side)."""
    low, high = bound
    return (-math.inf if low is None else low, math.inf if high is None else high)


def bounds_around(
    points_m: Sequence[tuple[float, float]], margin_m: float = POSITION_MARGIN_M
) -> tuple[Interval, Interval]:
    """The x and y intervals, in m, that reach ``margin_m`` beyond every (x, y) point on each side.

    With no points, both are unbounded.
    """
    if not points_m:
        return UNBOUNDED, UNBOUNDED
    xs, ys = [x for x, _ in points_m], [y for _, y in points_m]
    return (min(xs) - margin_m, max(xs) + margin_m), (min(ys) - margin_m, max(ys) + margin_m)


def position_bounds(
    x_m: Bound | None,
    y_m: Bound | None,
    points_m: Sequence[tuple[float, float]],
    margin_m: float = POSITION_MARGIN_M,
) -> tuple[Interval, Interval]:
    """A scenario's x and y bounds, in m: a given bound as it is (a null end unbounded), a null one
    ``margin_m`` around ``points_m`` (:func:`bounds_around`), for transport and cycle scenarios alike."""
    around_x, around_y = bounds_around(points_m, margin_m)
    return (
        around_x if x_m is None else interval_from_bound(x_m),
        around_y if y_m is None else interval_from_bound(y_m),
    )


def machine_limits(machine: MachineParams) -> dict[str, Bound]:
    """Bounds a scenario leaves to the machine (``null`` in the scenario file)."""
    return {
        "engine_speed_rad_s": (machine.engine.min_operating_speed_rad_s, machine.engine.high_idle_speed_rad_s),
        "fuel_injection_mg_per_cycle": (0.0, machine.engine.max_fuel_injection_mg_per_cycle),
        "brake_torque_n_m": (0.0, machine.driveline.service_brake_max_torque_n_m),
        "steering_rad": (-machine.steering.max_articulation_angle_rad, machine.steering.max_articulation_angle_rad),
    }


def nearest_equivalent_heading_rad(heading_rad: float, reference_rad: float) -> float:
    """The heading equal to ``heading_rad`` modulo 2 pi that lies within pi of ``reference_rad``.

    A loader told to end facing pi/2 should not turn a full circle to face pi/2 + 2 pi.
    """
    return reference_rad + math.remainder(heading_rad - reference_rad, 2.0 * math.pi)
