"""Can the V-shape manoeuvre reach a pose at all? A check made before the NLP is built or solved.

The V (reverse from the start to a free midpoint, then forward to the end)
can reach almost any pose given time and room: reversing lets an articulated
loader make what a car would need a three-point turn for. So there is no pose
that needs "more articulation than the stops" in free space; the minimum
turning radius only makes a pose unreachable together with a limit on the
distance travelled or on the room to turn in. The check below refuses only
what no trajectory of the optimizer's model can do, and passes the rest to
the optimizer, which may still fail on them.

The model (report eq. 41-43, :func:`worksite_engine.vehicle.control_models.drive_terms`)
moves its reference point at the signed speed v along the heading psi, with
d psi / dt = 2 v tan(gamma / 2) / L for an articulation gamma and a wheelbase
L. So along the arc length s of the point's path, |d psi / ds| <= 1 / R_min,
where R_min = L / (2 tan(gamma_max / 2)) (:func:`min_turning_radius_m`).
Writing it for each half of the frame: with the front axle l_f ahead of the
articulation joint and the rear axle l_r behind it, the instantaneous centre
lies where the two axle lines meet, at R_f = (l_f cos gamma + l_r) / sin gamma
from the front axle and R_r = (l_r cos gamma + l_f) / sin gamma from the rear
(Corke and Ridley, "Steering kinematics for a center-articulated mobile
robot", IEEE Trans. Robotics and Automation 17(2), 2001, eq. 1-3). The model
puts the joint midway, l_f = l_r = L / 2, where both become L / (2 tan(gamma / 2)),
eq. 43's radius (:func:`axle_turning_radius_m`).

Three necessary conditions, each a lower bound on what any trajectory needs:

1. **Distance.** The straight-line distance d between the poses is at most
   the path length, and each stage covers at most (its longest duration) x
   (its top speed), the top speed being the largest final-drive speed its
   bounds allow times R_wh / k_f. This holds for the transcribed problem as
   well as the continuous one: a Radau interval moves the point by
   h sum_j b_j v_j (cos psi_j, sin psi_j), with positive weights b_j summing
   to one and every |v_j| bounded.
2. **Heading.** The end heading is pinned to the equivalent within pi of the
   start's (:func:`~worksite_engine.optimal_control.scenario_bounds.nearest_equivalent_heading_rad`),
   so the heading must turn by theta = |remainder(psi_1 - psi_0, 2 pi)|, which
   takes a path of at least R_min theta; the same quadrature argument holds
   for the transcription.
3. **Room.** While a path of curvature <= 1 / R_min travelling one way turns
   its heading through an interval of width w <= pi, its projection onto the
   interval's mid-direction grows by at least the chord 2 R_min sin(w / 2)
   (along the turn, d(p . n)/ds = cos(psi - psi_mid) >= 0 and
   ds >= R_min |d psi|, so the projection grows by at least
   R_min times the integral of cos over the interval). The V reverses once,
   at a heading psi_c it is free to choose: the reverse stage turns through
   [psi_0, psi_c], the forward stage through [psi_c, psi_1] (each at least).
   A position box whose extent along a direction n is w_x |n_x| + w_y |n_y|
   must hold both chords, for some psi_c. Turns wider than pi are credited
   only the pi next to the fixed pose (chord 2 R_min), which makes the test
   weaker, never wrong. Unlike 1 and 2 this argument is for the continuous
   path; the transcription only bounds the states at its nodes and
   collocation points, so the box test keeps a generous slack
   (``ROOM_CHORD_FRACTION``, ``ROOM_SLACK_M``; judgement) and catches only
   boxes plainly too small to turn in.

The cycle's transport phases are the same V and can reuse
:func:`stage_motion_limits` and :func:`unreachable_reason`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from worksite_engine.errors import ScenarioError
from worksite_engine.optimal_control.stage import Interval, Stage

# The box test (condition 3) refuses only when the box's extent falls short of this fraction of the
# chord a turn needs by more than this many metres. Judgement, not a bound: the transcription holds
# the path in the box only at its nodes and collocation points (module docstring), a few tenths of a
# metre apart on solved transports (30 intervals over 3-8 s stages at up to 4 m/s).
ROOM_CHORD_FRACTION = 0.8
ROOM_SLACK_M = 0.5
# Reverse headings tried for the room test, over at most 3 pi (a step of ~2.4 mrad).
CUSP_HEADING_SAMPLES = 4001
# Distances and turns within this relative margin of a limit are given the benefit of the doubt.
RELATIVE_TOLERANCE = 1e-6


@dataclass(frozen=True)
class PlanarPose:
    """Where the machine's reference point is and where it faces."""

    x_m: float
    y_m: float
    heading_rad: float

    def describe(self) -> str:
        return f"({self.x_m:.1f}, {self.y_m:.1f}) m heading {self.heading_rad:.3f} rad"


@dataclass(frozen=True)
class Leg:
    """One stage of the V: one direction of travel, at most ``max_duration_s`` at up to ``max_speed_m_s``."""

    name: str
    max_duration_s: float
    max_speed_m_s: float  # inf when the stage's speed is unbounded

    @property
    def max_travel_m(self) -> float:
        return self.max_duration_s * self.max_speed_m_s


@dataclass(frozen=True)
class MotionLimits:
    """What limits the V between two poses: the turning radius, the stages' reach and the position box."""

    min_turning_radius_m: float  # inf when the steering bounds allow no articulation
    legs: tuple[Leg, ...]  # in order: the reverse stage, then the forward stage
    x_bounds_m: Interval
    y_bounds_m: Interval

    @property
    def max_travel_m(self) -> float:
        return sum(leg.max_travel_m for leg in self.legs)


def axle_turning_radius_m(front_half_length_m: float, rear_half_length_m: float, articulation_rad: float) -> float:
    """Distance from the front axle's centre to the instantaneous centre, in m, at an articulation (rad).

    R_f = (l_f cos gamma + l_r) / sin gamma, with l_f and l_r the joint-to-axle lengths of the
    front and rear frames (Corke and Ridley 2001; swap them for the rear axle). Infinite when straight.
    """
    gamma = abs(articulation_rad)
    if gamma == 0.0:
        return math.inf
    return (front_half_length_m * math.cos(gamma) + rear_half_length_m) / math.sin(gamma)


def min_turning_radius_m(wheelbase_m: float, max_articulation_rad: float) -> float:
    """The tightest radius, in m, of the model's reference point: L / (2 tan(gamma_max / 2)) (eq. 43).

    The model puts the articulation joint midway between the axles, so this is
    :func:`axle_turning_radius_m` with both half-lengths L / 2.
    """
    return axle_turning_radius_m(0.5 * wheelbase_m, 0.5 * wheelbase_m, max_articulation_rad)


def stage_motion_limits(stages: Sequence[Stage], wheelbase_m: float, meters_per_final_drive_rad: float) -> MotionLimits:
    """The limits of a V made of ``stages`` (each with ``x_m``, ``y_m``, ``steering_rad`` and
    ``final_drive_speed_rad_s`` states), from their bounds: widest articulation, longest durations,
    top speeds (final-drive speed times R_wh / k_f, in m per rad) and the tightest position box."""
    articulation = max(max(abs(v) for v in stage.state_interval("steering_rad")) for stage in stages)
    legs = tuple(
        Leg(
            name=stage.name,
            max_duration_s=stage.duration_bounds_s[1],
            max_speed_m_s=max(abs(v) for v in stage.state_interval("final_drive_speed_rad_s"))
            * meters_per_final_drive_rad,
        )
        for stage in stages
    )

    def box(name: str) -> Interval:
        return (
            max(stage.state_interval(name)[0] for stage in stages),
            min(stage.state_interval(name)[1] for stage in stages),
        )

    return MotionLimits(min_turning_radius_m(wheelbase_m, articulation), legs, box("x_m"), box("y_m"))


def _heading_change_rad(start: PlanarPose, end: PlanarPose) -> float:
    """The turn the V must make: to the end heading's equivalent within pi of the start's."""
    return math.remainder(end.heading_rad - start.heading_rad, 2.0 * math.pi)


def _extent_m(width_x_m: float, width_y_m: float, direction_rad: np.ndarray) -> np.ndarray:
    """The box's extent along each direction: w_x |cos| + w_y |sin| (an infinite width counts only where used)."""
    along_x, along_y = np.abs(np.cos(direction_rad)), np.abs(np.sin(direction_rad))
    with np.errstate(invalid="ignore"):
        x_part = np.where(along_x > 0.0, width_x_m * along_x, 0.0)
        y_part = np.where(along_y > 0.0, width_y_m * along_y, 0.0)
    return np.asarray(x_part + y_part)


def _chord(radius_m: float, anchor_rad: float, other_rad: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The least chord, and its direction, of a one-way turn from ``anchor_rad`` to ``other_rad``,
    crediting at most the pi of it next to the anchor (module docstring, condition 3)."""
    sweep = np.minimum(np.abs(other_rad - anchor_rad), math.pi)
    direction = anchor_rad + 0.5 * np.sign(other_rad - anchor_rad) * sweep
    return 2.0 * radius_m * np.sin(0.5 * sweep), direction


def _no_room(start: PlanarPose, turn_rad: float, limits: MotionLimits) -> bool:
    """True when no reverse heading lets both stages' turns fit in the position box (condition 3)."""
    radius = limits.min_turning_radius_m
    width_x = limits.x_bounds_m[1] - limits.x_bounds_m[0]
    width_y = limits.y_bounds_m[1] - limits.y_bounds_m[0]
    diagonal = math.hypot(width_x, width_y)
    if turn_rad == 0.0 or not math.isfinite(radius) or not math.isfinite(diagonal):
        return False
    psi0 = start.heading_rad
    psi1 = psi0 + turn_rad
    # Beyond pi past both poses' headings each stage is credited its pi only, so the test stops changing.
    cusp = np.linspace(min(psi0, psi1) - math.pi, max(psi0, psi1) + math.pi, CUSP_HEADING_SAMPLES)
    step = float(cusp[1] - cusp[0])
    # Between samples the directions move by at most step / 4 and the chords by at most radius * step / 4.
    slack = ROOM_SLACK_M + 0.25 * step * (diagonal + radius)
    fits = np.ones(cusp.shape, dtype=bool)
    for anchor in (psi0, psi1):
        chord, direction = _chord(radius, anchor, cusp)
        fits &= _extent_m(width_x, width_y, direction) + slack >= ROOM_CHORD_FRACTION * chord
    return not bool(fits.any())


def unreachable_reason(start: PlanarPose, end: PlanarPose, limits: MotionLimits) -> str | None:
    """Why no V within ``limits`` can go from ``start`` to ``end``, or None if the check finds no reason.

    None does not promise a solution: the check is conservative (module docstring).
    """
    travel = limits.max_travel_m
    allowance = travel * (1.0 + RELATIVE_TOLERANCE)
    legs = ", ".join(f"{leg.name} {leg.max_duration_s:g} s at {leg.max_speed_m_s:.1f} m/s" for leg in limits.legs)
    distance = math.hypot(end.x_m - start.x_m, end.y_m - start.y_m)
    if distance > allowance:
        return (
            f"it is {distance:.1f} m from the start, but the stages can cover at most {travel:.1f} m "
            f"({legs} at most); move it closer, or raise the stage duration or speed bounds"
        )
    turn = _heading_change_rad(start, end)
    radius = limits.min_turning_radius_m
    turn_text = f"its heading is {math.degrees(abs(turn)):.0f} degrees from the start's"
    if abs(turn) > RELATIVE_TOLERANCE and not math.isfinite(radius):
        return f"{turn_text}, but the steering bounds allow no articulation, so the heading cannot change"
    if radius * abs(turn) > allowance:
        return (
            f"{turn_text}, and turning that far at the minimum turning radius of {radius:.2f} m takes "
            f"{radius * abs(turn):.1f} m of travel, more than the {travel:.1f} m the stages can cover "
            f"({legs} at most); raise the stage duration or speed bounds"
        )
    if _no_room(start, turn, limits):
        (x_low, x_high), (y_low, y_high) = limits.x_bounds_m, limits.y_bounds_m
        return (
            f"{turn_text}, and a turn that far with one reversal at the minimum turning radius of {radius:.2f} m "
            f"does not fit in the position bounds x [{x_low:g}, {x_high:g}] m, y [{y_low:g}, {y_high:g}] m; "
            "widen the position bounds"
        )
    return None


def check_reachable(start: PlanarPose, end: PlanarPose, limits: MotionLimits, label: str = "end pose") -> None:
    """Raise :class:`ScenarioError` with a sentence naming ``end`` if :func:`unreachable_reason` finds a reason."""
    reason = unreachable_reason(start, end, limits)
    if reason is not None:
        raise ScenarioError(
            f"the {label} {end.describe()} cannot be reached from the start pose {start.describe()}: {reason}"
        )
