"""The guessed V: two circular arcs the machine can drive, reverse out of one pose and forward into the next.

The first guess of a V-shape manoeuvre decides whether IPOPT converges in 60 iterations or
wanders for 500. Straight legs meeting where the two poses' rays cross are fine when the rays
do cross ahead of both; when they do not (a truck close beside the pile, say), the old fallback
midpoint gave legs that turned 0.7-1.8 m tight (the machine's tightest is 4.5 m) and headings up
to 136 deg off the direction of travel, and such cycles failed (issue 14's diagnosis). Here each
leg is one arc of constant curvature: reversing from the start, the heading turns by d1 over an
arc length l1; driving forward into the end it turns by d2 = (h1 - h0) - d1 over l2. For a chosen
d1 the two lengths follow from the 2x2 linear system that closes the position gap, since an arc
of length l turning by d moves the point by l sinc(d/2) along its mean heading. A grid over d1
keeps the shortest V whose curvature stays within ``CURVATURE_SHARE`` of the tightest turn, each
leg at least ``min_leg_m`` long (or, if none does, the least curved).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

# Guessed arcs turn at most this share of the machine's tightest curvature (room for the optimizer).
CURVATURE_SHARE = 0.85
HEADING_GRID_POINTS = 721


def _sinc(x: np.ndarray | float) -> np.ndarray:
    """sin(x) / x, 1 at 0."""
    return np.sinc(np.asarray(x) / math.pi)


@dataclass(frozen=True)
class TwoArcV:
    """A V of two arcs: reverse ``reverse_length_m`` turning ``reverse_turn_rad``, then forward."""

    reverse_length_m: float
    reverse_turn_rad: float
    forward_length_m: float
    forward_turn_rad: float
    feasible: bool  # within CURVATURE_SHARE of the tightest turn, both legs long enough


def arc_positions(
    x_m: float, y_m: float, heading_rad: float, turn_per_m: float, direction: float, travelled_m: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Positions and headings after travelling ``travelled_m`` along an arc (``direction`` -1 reversing).

    The heading turns by ``turn_per_m`` per metre travelled, whichever way the machine drives.
    """
    turned = turn_per_m * travelled_m
    reach = direction * travelled_m * _sinc(0.5 * turned)
    mean = heading_rad + 0.5 * turned
    return x_m + reach * np.cos(mean), y_m + reach * np.sin(mean), heading_rad + turned


def two_arc_v(
    start: tuple[float, float, float],
    end: tuple[float, float, float],
    min_turning_radius_m: float,
    min_leg_m: float = 1.5,
) -> TwoArcV | None:
    """The shortest feasible two-arc V from ``start`` to ``end`` (x, y, heading), or the least curved one;
    None only if no split of the turn closes the gap (poses on top of each other)."""
    x0, y0, h0 = start
    x1, y1, h1 = end
    total = h1 - h0
    # Every split of the turn at once: d1 reversing, d2 driving forward, each within (-pi, pi).
    d1 = np.linspace(-math.pi + 1e-3, math.pi - 1e-3, HEADING_GRID_POINTS)
    d2 = total - d1
    back_x, back_y = _sinc(d1 / 2) * np.cos(h0 + d1 / 2), _sinc(d1 / 2) * np.sin(h0 + d1 / 2)
    ahead_x, ahead_y = _sinc(d2 / 2) * np.cos(h0 + d1 + d2 / 2), _sinc(d2 / 2) * np.sin(h0 + d1 + d2 / 2)
    # Solve [-back, ahead] [l1, l2]^T = end - start by Cramer's rule, split by split.
    det = -back_x * ahead_y + back_y * ahead_x
    usable = (np.abs(d2) < math.pi) & (np.abs(det) > 1e-9)
    safe = np.where(usable, det, 1.0)
    gap_x, gap_y = x1 - x0, y1 - y0
    l1 = (gap_x * ahead_y - gap_y * ahead_x) / safe
    l2 = (-back_x * gap_y + back_y * gap_x) / safe
    usable &= (l1 >= min_leg_m) & (l2 >= min_leg_m)
    if not usable.any():
        return None
    curvature = np.maximum(np.abs(d1) / np.where(usable, l1, 1.0), np.abs(d2) / np.where(usable, l2, 1.0))
    feasible = usable & (curvature * min_turning_radius_m <= CURVATURE_SHARE)
    if feasible.any():
        k = int(np.argmin(np.where(feasible, l1 + l2, np.inf)))
    else:
        k = int(np.argmin(np.where(usable, curvature, np.inf)))
    return TwoArcV(float(l1[k]), float(d1[k]), float(l2[k]), float(d2[k]), bool(feasible[k]))
