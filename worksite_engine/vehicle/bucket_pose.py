"""Where the bucket tip is, relative to the machine, from the two cylinder extensions, and back.

Extensions are from fully retracted, as in the simulation model's ``lift_cylinder_m`` and
``tilt_cylinder_m``. Positions are in the machine's own vertical plane: the distance of the tip
ahead of the machine's reference point along its heading, and its height above level ground.

The linkage (:mod:`worksite_engine.vehicle.linkage`) measures from joint Y on the front frame.
Where Y sits on the machine follows from the optimizer's cycle model, whose approach pose puts the
tip ``geometry.bucket_reach_m`` ahead of the reference point with the bucket on the ground and its
floor level: Y is ``bucket_reach_m`` minus the linkage's tip distance in that pose ahead of the
reference point. The two models then agree on where the bucket meets the pile.

Pitch follows the cycle model's convention (``bucket_angle_rad``): 0 with the floor level, positive
curled up (racked back); the linkage's own orientation is tip-down positive.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from functools import cache
from typing import Any

import numpy as np
from scipy.optimize import brentq, least_squares

from worksite_engine.vehicle.linkage import bucket_orientation_rad, height_above_ground_m, tip_position_m
from worksite_engine.vehicle.linkage_fit_store import stored_fit
from worksite_engine.vehicle.params import MachineParams


@cache
def level_tilt_cylinder_m(machine: MachineParams) -> float:
    """Tilt extension that holds the bucket floor level with the lift fully retracted (bucket on the ground)."""
    link = machine.linkage

    def pitch(tilt_m: float) -> float:
        return bucket_pitch_rad(machine, 0.0, tilt_m)

    return float(brentq(pitch, 0.0, link.tilt_cylinder_stroke_m, xtol=1e-9))


@cache
def _mount_offset_m(machine: MachineParams) -> float:
    link = machine.linkage
    level_x_m, _ = tip_position_m(
        link, link.lift_cylinder_min_length_m, link.tilt_cylinder_min_length_m + level_tilt_cylinder_m(machine)
    )
    return machine.geometry.bucket_reach_m - float(level_x_m)


def tip_pose_m(machine: MachineParams, lift_m: float, tilt_m: float) -> tuple[float, float]:
    """(distance of the bucket tip ahead of the machine's reference point, its height above level ground), m."""
    link = machine.linkage
    x_m, y_m = tip_position_m(link, link.lift_cylinder_min_length_m + lift_m, link.tilt_cylinder_min_length_m + tilt_m)
    return float(x_m) + _mount_offset_m(machine), float(height_above_ground_m(link, y_m))


def tip_ahead_m(machine: MachineParams, lift_m: float, tilt_m: float) -> float:
    """Distance of the bucket tip ahead of the machine's reference point, m."""
    return tip_pose_m(machine, lift_m, tilt_m)[0]


def tip_height_m(machine: MachineParams, lift_m: float, tilt_m: float) -> float:
    """Height of the bucket tip above level ground, m."""
    return tip_pose_m(machine, lift_m, tilt_m)[1]


def bucket_pitch_rad(machine: MachineParams, lift_m: float, tilt_m: float) -> float:
    """Bucket pitch, 0 with the floor level, positive racked back (the cycle model's ``bucket_angle_rad``)."""
    link = machine.linkage
    return -float(
        bucket_orientation_rad(link, link.lift_cylinder_min_length_m + lift_m, link.tilt_cylinder_min_length_m + tilt_m)
    )


def cylinders_for_tip(
    machine: MachineParams, height_m: float, pitch_rad: float, guess: tuple[float, float]
) -> tuple[float, float]:
    """Lift and tilt extensions (m) that put the tip at ``height_m`` with the bucket at ``pitch_rad``.

    The closest pose within both strokes when no pose meets both: the height is held first (a
    height miss weighs 1 per metre, a pitch miss 0.2 per radian), since the height sets the cut.
    """
    link = machine.linkage

    def miss(z: np.ndarray) -> np.ndarray:
        lift_m, tilt_m = float(z[0]), float(z[1])
        return np.array(
            [
                tip_height_m(machine, lift_m, tilt_m) - height_m,
                0.2 * (bucket_pitch_rad(machine, lift_m, tilt_m) - pitch_rad),
            ]
        )

    fit = least_squares(
        miss,
        np.clip(np.asarray(guess, dtype=float), 0.0, [link.lift_cylinder_stroke_m, link.tilt_cylinder_stroke_m]),
        bounds=([0.0, 0.0], [link.lift_cylinder_stroke_m, link.tilt_cylinder_stroke_m]),
        xtol=1e-10,
        ftol=1e-12,
    )
    return float(fit.x[0]), float(fit.x[1])


def lift_for_tip_height(
    machine: MachineParams, height_m: float | Callable[[float], float], tilt_m: float, xtol_m: float = 1e-9
) -> float:
    """Lift extension (m) that puts the tip at ``height_m`` at tilt extension ``tilt_m`` (clipped to the stroke).

    ``height_m`` may depend on where the tip then is: a function of its distance ahead of the
    reference point (the lift swings the tip forward as it raises it).
    """
    stroke = machine.linkage.lift_cylinder_stroke_m
    target = height_m if callable(height_m) else (lambda _ahead_m: height_m)

    def miss(lift_m: float) -> float:
        ahead, height = tip_pose_m(machine, lift_m, tilt_m)
        return height - target(ahead)

    if miss(0.0) >= 0.0:
        return 0.0
    if miss(stroke) <= 0.0:
        return stroke
    return float(brentq(miss, 0.0, stroke, xtol=xtol_m))


# The linkage's tip reach as a polynomial in tip height and pitch (see tip_reach_polynomial).
REACH_FIT_DEGREE = 3
# Fitted over tip heights up to this and pitches within this range: the poses a dig uses.
REACH_FIT_MAX_HEIGHT_M = 2.0
REACH_FIT_PITCH_RAD = (-0.2, 1.7)


def _sampled_poses(machine: MachineParams, lift_count: int, tilt_count: int) -> np.ndarray:
    """(tip ahead of the reference point, tip height, pitch) over a grid of both cylinders' strokes."""
    link = machine.linkage
    return np.array(
        [
            (*tip_pose_m(machine, lift, tilt), bucket_pitch_rad(machine, lift, tilt))
            for lift in np.linspace(0.0, link.lift_cylinder_stroke_m, lift_count)
            for tilt in np.linspace(0.0, link.tilt_cylinder_stroke_m, tilt_count)
        ]
    ).T


@dataclass(frozen=True)
class ReachPolynomial:
    """How far the linkage puts the tip beyond ``bucket_reach_m`` (m) at a tip height and pitch.

    With both cylinders fixed by the tip's height and pitch, the linkage also fixes how far ahead
    of the machine the tip is.
    """

    exponents: tuple[tuple[int, int], ...]  # (power of height, power of pitch) per term
    coefficients: tuple[float, ...]
    rms_error_m: float
    max_error_m: float

    def __call__(self, height_m: Any, pitch_rad: Any) -> Any:
        """Works on floats, numpy arrays and CasADi symbols alike."""
        return sum(c * height_m**i * pitch_rad**j for (i, j), c in zip(self.exponents, self.coefficients, strict=True))


@cache
def tip_reach_polynomial(machine: MachineParams) -> ReachPolynomial:
    """A least-squares fit, over the linkage's own poses (both strokes sampled), of the tip's reach
    beyond ``bucket_reach_m`` against its height and pitch. Cubic: 1.5 mm RMS and 6.5 mm at worst for
    ``reference-midsize`` (tests/vehicle/test_bucket_pose.py checks poses between the samples)."""
    exponents = tuple((i, j) for i in range(REACH_FIT_DEGREE + 1) for j in range(REACH_FIT_DEGREE + 1 - i))

    def fit() -> dict[str, Any]:
        reach = machine.geometry.bucket_reach_m
        ahead, height, pitch = _sampled_poses(machine, 31, 41)
        used = (
            (height <= REACH_FIT_MAX_HEIGHT_M) & (pitch >= REACH_FIT_PITCH_RAD[0]) & (pitch <= REACH_FIT_PITCH_RAD[1])
        )
        ahead, height, pitch = ahead[used], height[used], pitch[used]
        design = np.stack([height**i * pitch**j for i, j in exponents], axis=1)
        coefficients, *_ = np.linalg.lstsq(design, ahead - reach, rcond=None)
        residual = design @ coefficients - (ahead - reach)
        return {
            "coefficients": [float(c) for c in coefficients],
            "rms_error_m": float(np.sqrt(np.mean(residual**2))),
            "max_error_m": float(np.max(np.abs(residual))),
        }

    kept = stored_fit("tip_reach", machine, fit)
    return ReachPolynomial(exponents, tuple(kept["coefficients"]), kept["rms_error_m"], kept["max_error_m"])


@dataclass(frozen=True)
class HeightPolynomial:
    """A polynomial in tip height (m); coefficients in ascending powers. Works on floats, arrays and CasADi."""

    coefficients: tuple[float, ...]

    def __call__(self, height_m: Any) -> Any:
        return sum(c * height_m**i for i, c in enumerate(self.coefficients))


@cache
def rack_back_limit(machine: MachineParams) -> HeightPolynomial:
    """The most the bucket can be racked back (pitch, rad) with its tip at a height (m), as a cubic in height.

    Racking back raises the tip, so near the ground the stop comes early (about 0.05 rad at the ground and
    0.66 rad at 1 m for ``reference-midsize``). Fitted to the largest pitch of the linkage's poses in 5 cm
    bands of tip height, up to REACH_FIT_MAX_HEIGHT_M.
    """

    def fit() -> dict[str, Any]:
        _ahead, height, pitch = _sampled_poses(machine, 91, 121)
        bands = np.arange(0.0, REACH_FIT_MAX_HEIGHT_M + 1e-9, 0.05)
        largest = [pitch[np.abs(height - band) < 0.025].max() for band in bands]
        return {"coefficients": [float(c) for c in np.polyfit(bands, largest, 3)[::-1]]}

    return HeightPolynomial(tuple(stored_fit("rack_back", machine, fit)["coefficients"]))
