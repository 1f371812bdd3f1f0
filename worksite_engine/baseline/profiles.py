"""Rule-based end-effector reference profiles of the baseline cycle (report sec. 4.1, Fig. 45-46).

Six phases: bucket loading (dig), drive back loaded, drive forward while lifting,
dump, drive back empty, drive forward to the pile. Each drive is a trapezoidal
speed profile with rate-limited steering (ramp, hold, ramp back to straight);
each cylinder move is a trapezoid too. The two V-shaped legs (pile -> truck and
truck -> pile) are shaped by solving for each leg's reverse and forward
distances and steering angles so that the integrated pose meets the dump pose
(and, on the way back, the pile pose). The pose integrates the machine models'
kinematics: dx/dt = v cos(h), dy/dt = v sin(h), dh/dt = 2 v tan(gamma/2) / L.

These are references only: tracking them with the simulation model is a later step.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq, least_squares

from worksite_engine.baseline.motion import SampledMove, Trapezoid, integrate_pose, steer_profile
from worksite_engine.baseline.pile_dig import pile_dig
from worksite_engine.baseline.scene import BaselineScene
from worksite_engine.errors import ScenarioError
from worksite_engine.vehicle.bucket_pose import level_tilt_cylinder_m
from worksite_engine.vehicle.linkage import bucket_pin_height_m
from worksite_engine.vehicle.params import MachineParams
from worksite_engine.vehicle.pile_contact import PilePlacement

PHASE_NAMES = (
    "bucket_loading",
    "drive_back_loaded",
    "drive_forward_lifting",
    "dump",
    "drive_back_empty",
    "drive_forward_to_pile",
)
# Integration sub-steps per output sample.
_SUBSTEPS = 10
# Integration step of the path search (the final profiles use time_step_s / _SUBSTEPS).
_SOLVER_STEP_S = 0.02
# A leg whose solved end pose misses its target by more than this is refused.
_LEG_TOLERANCE_M = 0.05


@dataclass(frozen=True)
class _Phase:
    name: str
    duration_s: float
    drive: Trapezoid | None = None
    articulation_peak_rad: float = 0.0
    lift: Trapezoid | SampledMove | None = None
    tilt: Trapezoid | None = None
    lift_start_m: float = 0.0
    tilt_start_m: float = 0.0
    payload_start_kg: float = 0.0
    payload_end_kg: float = 0.0


@dataclass(frozen=True)
class BaselineProfile:
    """Sampled reference profiles; every array is on ``time_s``."""

    time_s: np.ndarray
    phase: tuple[str, ...]
    phase_bounds_s: tuple[tuple[str, float, float], ...]
    vehicle_speed_m_s: np.ndarray
    vehicle_accel_m_s2: np.ndarray
    articulation_rad: np.ndarray
    articulation_rate_rad_s: np.ndarray
    lift_cylinder_speed_m_s: np.ndarray
    lift_cylinder_m: np.ndarray
    tilt_cylinder_speed_m_s: np.ndarray
    tilt_cylinder_m: np.ndarray
    payload_kg: np.ndarray
    x_m: np.ndarray
    y_m: np.ndarray
    heading_rad: np.ndarray
    dump_lift_cylinder_m: float
    dump_x_m: float
    dump_y_m: float

    @property
    def duration_s(self) -> float:
        return float(self.time_s[-1])

    def phase_window_s(self, name: str) -> tuple[float, float]:
        """(start, end) of phase ``name``, s."""
        return next((start, end) for phase, start, end in self.phase_bounds_s if phase == name)

    def phase_mask(self, name: str) -> np.ndarray:
        return np.array([p == name for p in self.phase])


def dump_lift_cylinder_m(machine: MachineParams, pin_height_m: float) -> float:
    """Lift-cylinder displacement (from fully retracted) that puts the bucket hinge pin at ``pin_height_m``."""
    link = machine.linkage
    lo, hi = link.lift_cylinder_min_length_m, link.lift_cylinder_max_length_m

    def miss(length_m: float) -> float:
        return float(bucket_pin_height_m(link, length_m)) - pin_height_m

    if miss(lo) * miss(hi) > 0:
        raise ScenarioError(
            f"dump pin height {pin_height_m:g} m is out of the lift range "
            f"{miss(lo) + pin_height_m:.2f}-{miss(hi) + pin_height_m:.2f} m of machine {machine.model_id!r}"
        )
    return float(brentq(miss, lo, hi, xtol=1e-9)) - lo


def _drive(scene: BaselineScene, distance_m: float) -> Trapezoid:
    speed = scene.forward_speed_m_s if distance_m >= 0 else scene.reverse_speed_m_s
    return Trapezoid(distance_m, speed, scene.acceleration_m_s2, scene.deceleration_m_s2)


def _cylinder(scene: BaselineScene, start_m: float, end_m: float, speed_m_s: float, start_s: float = 0.0) -> Trapezoid:
    accel = speed_m_s / scene.cylinder_ramp_time_s
    return Trapezoid(end_m - start_m, speed_m_s, accel, accel, start_s)


def _drive_end_pose(
    scene: BaselineScene, machine: MachineParams, start: tuple[float, float, float], distance_m: float, peak_rad: float
) -> tuple[float, float, float]:
    drive = _drive(scene, distance_m)
    n = max(int(math.ceil(drive.duration_s / _SOLVER_STEP_S)), 2)
    tau = np.linspace(0.0, drive.duration_s, n + 1)
    _, v, _ = drive.evaluate(tau)
    gamma, _ = steer_profile(peak_rad, scene.articulation_rate_rad_s, drive.duration_s, tau)
    x, y, h = integrate_pose(tau, v, gamma, machine.geometry.wheelbase_m, start)
    return float(x[-1]), float(y[-1]), float(h[-1])


def _wrap(angle_rad: float) -> float:
    return (angle_rad + math.pi) % (2.0 * math.pi) - math.pi


def solve_v_leg(
    scene: BaselineScene,
    machine: MachineParams,
    start: tuple[float, float, float],
    target: tuple[float, float, float],
) -> tuple[float, float, float, float]:
    """Reverse distance, reverse steering peak, forward distance, forward steering peak (m, rad, m, rad).

    They take the loader from ``start`` (backing out) to ``target`` (driving in), both poses
    (x_m, y_m, heading_rad). A weak pull towards a 1:2 reverse-to-forward split picks one of the
    many solutions (three conditions, four unknowns).
    """
    limit = scene.articulation_limit_fraction * machine.steering.max_articulation_angle_rad
    span = math.hypot(target[0] - start[0], target[1] - start[1])

    def residual(z: np.ndarray) -> np.ndarray:
        s_r, g_r, s_f, g_f = (float(v) for v in z)
        mid = _drive_end_pose(scene, machine, start, -s_r, g_r)
        end = _drive_end_pose(scene, machine, mid, s_f, g_f)
        return np.array(
            [end[0] - target[0], end[1] - target[1], 3.0 * _wrap(end[2] - target[2]), 1e-3 * (2.0 * s_r - s_f)]
        )

    best = None
    for g_r in (-0.5 * limit, 0.5 * limit):
        for g_f in (-0.5 * limit, 0.5 * limit):
            guess = np.array([0.4 * span, g_r, 0.8 * span, g_f])
            fit = least_squares(
                residual, guess, bounds=([0.5, -limit, 0.5, -limit], [3.0 * span + 5, limit, 3.0 * span + 5, limit])
            )
            if best is None or fit.cost < best.cost:
                best = fit
            if best.cost < 1e-8:
                break
        if best is not None and best.cost < 1e-8:
            break
    assert best is not None
    miss = float(np.linalg.norm(best.fun[:2]))
    if miss > _LEG_TOLERANCE_M or abs(best.fun[2]) > 3.0 * 0.02:
        raise ScenarioError(
            f"no V-shaped path within the steering limit joins ({start[0]:.1f}, {start[1]:.1f}) to "
            f"({target[0]:.1f}, {target[1]:.1f}); the closest misses by {miss:.2f} m - move the truck or the pile"
        )
    s_r, g_r, s_f, g_f = (float(v) for v in best.x)
    return s_r, g_r, s_f, g_f


def _phases(scene: BaselineScene, machine: MachineParams, pile: PilePlacement | None) -> tuple[list[_Phase], float]:
    x_dump = dump_lift_cylinder_m(machine, scene.dump_pin_height_m)
    carry, level, rack, dumped = scene.lift_carry_m, scene.tilt_level_m, scene.tilt_rackback_m, scene.tilt_dumped_m
    pile_pose = (scene.pile_x_m, scene.pile_y_m, scene.pile_heading_rad)
    dump = (scene.dump_x_m, scene.dump_y_m, scene.dump_heading_rad)

    # 1. Dig. Without a pile: crowd at dig speed for the dig time; rack back from half-way; break out to
    # carry height at the end. Into a pile that resists: crowd following its surface (pile_dig).
    if pile is None:
        v_dig = scene.dig_speed_m_s
        crowd = v_dig * (
            scene.dig_duration_s - v_dig / (2 * scene.acceleration_m_s2) - v_dig / (2 * scene.deceleration_m_s2)
        )
        dig_drive = Trapezoid(crowd, v_dig, scene.acceleration_m_s2, scene.deceleration_m_s2)
        rack_back = _cylinder(scene, level, rack, scene.tilt_speed_m_s, 0.5 * scene.dig_duration_s)
        break_out = _cylinder(scene, 0.0, carry, scene.lift_raise_speed_m_s)
        break_out = _cylinder(
            scene, 0.0, carry, scene.lift_raise_speed_m_s, scene.dig_duration_s - break_out.duration_s
        )
        dig_s = max(scene.dig_duration_s, dig_drive.duration_s, rack_back.end_s, break_out.end_s)
        dig_lift: Trapezoid | SampledMove = break_out
        dug_lift = carry
    else:
        cut = pile_dig(scene, machine, pile)
        crowd, dig_drive, rack_back, dig_lift, dig_s, dug_lift = (
            cut.crowd.distance,
            cut.crowd,
            cut.tilt,
            cut.lift,
            cut.duration_s,
            cut.end_lift_m,
        )
        level = level_tilt_cylinder_m(machine)
    dig = _Phase(PHASE_NAMES[0], dig_s, dig_drive, 0.0, dig_lift, rack_back, 0.0, level, 0.0, scene.payload_kg)
    dug = (pile_pose[0] + crowd * math.cos(pile_pose[2]), pile_pose[1] + crowd * math.sin(pile_pose[2]), pile_pose[2])

    # 2-3. Back out of the pile and drive to the truck, lifting on the way.
    s_r, g_r, s_f, g_f = solve_v_leg(scene, machine, dug, dump)
    back = _drive(scene, -s_r)
    forward = _drive(scene, s_f)
    raise_ = _cylinder(scene, dug_lift, x_dump, scene.lift_raise_speed_m_s, scene.lift_delay_s)
    p2 = _Phase(
        PHASE_NAMES[1], back.duration_s, back, g_r, None, None, dug_lift, rack, scene.payload_kg, scene.payload_kg
    )
    p3_s = max(forward.duration_s, raise_.end_s)
    p3 = _Phase(PHASE_NAMES[2], p3_s, forward, g_f, raise_, None, dug_lift, rack, scene.payload_kg, scene.payload_kg)

    # 4. Dump standing at the truck.
    tip = _cylinder(scene, rack, dumped, scene.tilt_speed_m_s)
    p4 = _Phase(
        PHASE_NAMES[3], max(scene.dump_duration_s, tip.end_s), None, 0.0, None, tip, x_dump, rack, scene.payload_kg, 0.0
    )

    # 5-6. Back away lowering to carry height, then drive into the pile setting the bucket down and then
    # levelling it (one after the other: lowering and levelling at once would need more than full pump flow).
    s_r2, g_r2, s_f2, g_f2 = solve_v_leg(scene, machine, dump, pile_pose)
    back2, forward2 = _drive(scene, -s_r2), _drive(scene, s_f2)
    lower = _cylinder(scene, x_dump, carry, scene.lift_lower_speed_m_s)
    p5_s = max(back2.duration_s, lower.end_s)
    p5 = _Phase(PHASE_NAMES[4], p5_s, back2, g_r2, lower, None, x_dump, dumped)
    set_down = _cylinder(scene, carry, 0.0, scene.lift_lower_speed_m_s)
    level_out = _cylinder(scene, dumped, level, scene.tilt_speed_m_s, set_down.end_s)
    # Pad the last phase so the cycle lasts a whole number of samples.
    so_far = dig_s + p2.duration_s + p3_s + p4.duration_s + p5_s
    p6_s = max(forward2.duration_s, level_out.end_s)
    total = math.ceil((so_far + p6_s) / scene.time_step_s - 1e-9) * scene.time_step_s
    p6 = _Phase(PHASE_NAMES[5], total - so_far, forward2, g_f2, set_down, level_out, carry, dumped)
    return [dig, p2, p3, p4, p5, p6], x_dump


def _evaluate(phases: list[_Phase], scene: BaselineScene, t: np.ndarray) -> tuple[dict[str, np.ndarray], np.ndarray]:
    names = ("v", "a", "g", "gr", "lx", "lv", "tx", "tv", "m")
    out = {k: np.zeros_like(t) for k in names}
    index = np.zeros(t.shape, dtype=int)
    start = 0.0
    for k, ph in enumerate(phases):
        end = start + ph.duration_s
        mask = (t >= start) & ((t < end) if k < len(phases) - 1 else (t <= end + 1e-9))
        tau = t[mask] - start
        index[mask] = k
        if ph.drive is not None:
            _, out["v"][mask], out["a"][mask] = ph.drive.evaluate(tau)
            out["g"][mask], out["gr"][mask] = steer_profile(
                ph.articulation_peak_rad, scene.articulation_rate_rad_s, ph.drive.duration_s, tau
            )
        out["lx"][mask] = ph.lift_start_m
        out["tx"][mask] = ph.tilt_start_m
        if ph.lift is not None:
            dx, out["lv"][mask], _ = ph.lift.evaluate(tau)
            out["lx"][mask] += dx
        if ph.tilt is not None:
            dx, out["tv"][mask], _ = ph.tilt.evaluate(tau)
            out["tx"][mask] += dx
        share = np.clip(tau / ph.duration_s, 0.0, 1.0)
        out["m"][mask] = ph.payload_start_kg + share * (ph.payload_end_kg - ph.payload_start_kg)
        start = end
    return out, index


def baseline_profiles(
    machine: MachineParams, scene: BaselineScene | None = None, pile: PilePlacement | None = None
) -> BaselineProfile:
    """Build and check the rule-based baseline cycle's reference profiles for ``machine``.

    With a ``pile``, the dig follows its surface and cuts the payload's cross-section from it
    (:mod:`worksite_engine.baseline.pile_dig`); without one it is the fixed crowd of the scene.
    """
    from worksite_engine.baseline.validation import validate_profile

    scene = scene or BaselineScene()
    phases, x_dump = _phases(scene, machine, pile)
    total = sum(ph.duration_s for ph in phases)
    n = int(round(total / scene.time_step_s))
    fine = np.linspace(0.0, total, n * _SUBSTEPS + 1)
    sig_fine, _ = _evaluate(phases, scene, fine)
    x, y, h = integrate_pose(
        fine,
        sig_fine["v"],
        sig_fine["g"],
        machine.geometry.wheelbase_m,
        (scene.pile_x_m, scene.pile_y_m, scene.pile_heading_rad),
    )
    t = fine[::_SUBSTEPS]
    sig, index = _evaluate(phases, scene, t)
    bounds, start = [], 0.0
    for ph in phases:
        bounds.append((ph.name, start, start + ph.duration_s))
        start += ph.duration_s
    profile = BaselineProfile(
        time_s=t,
        phase=tuple(PHASE_NAMES[k] for k in index),
        phase_bounds_s=tuple(bounds),
        vehicle_speed_m_s=sig["v"],
        vehicle_accel_m_s2=sig["a"],
        articulation_rad=sig["g"],
        articulation_rate_rad_s=sig["gr"],
        lift_cylinder_speed_m_s=sig["lv"],
        lift_cylinder_m=sig["lx"],
        tilt_cylinder_speed_m_s=sig["tv"],
        tilt_cylinder_m=sig["tx"],
        payload_kg=sig["m"],
        x_m=x[::_SUBSTEPS],
        y_m=y[::_SUBSTEPS],
        heading_rad=h[::_SUBSTEPS],
        dump_lift_cylinder_m=x_dump,
        dump_x_m=scene.dump_x_m,
        dump_y_m=scene.dump_y_m,
    )
    validate_profile(machine, profile)
    return profile
