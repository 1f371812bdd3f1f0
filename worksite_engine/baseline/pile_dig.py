"""The human-like dig into a real pile: crowd in, following the surface, until the bucket holds the load.

Without a pile the baseline's dig is a fixed crowd with the bucket on the ground
(:mod:`worksite_engine.baseline.profiles`). Against a pile that resists
(:mod:`worksite_engine.vehicle.pile_contact`), an operator does not drive a grounded bucket metres
into it: the machine would stall. A common technique, and the one here, is to crowd in at dig
speed in 1st gear and raise the lift so that the cutting edge runs at a steady depth below the
surface, to rack back once the crowd ends, and to break out, lifting the edge to the surface while
the rack-back goes on. The crowd is as long as it takes the edge's path
to cut the cross-section the payload needs, at the material's bulk density across the bucket.

The lift is solved sample by sample from the linkage (:mod:`worksite_engine.vehicle.bucket_pose`):
the tip's height must be the surface's height minus the cut depth at the tip's own distance into
the pile, which itself moves with the lift.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from worksite_engine.baseline.motion import SampledMove, Trapezoid
from worksite_engine.baseline.scene import BaselineScene
from worksite_engine.errors import ScenarioError
from worksite_engine.soil.pile_profiles import fill_area_m2
from worksite_engine.vehicle.bucket_pose import level_tilt_cylinder_m, lift_for_tip_height, tip_pose_m
from worksite_engine.vehicle.hydraulics import cylinder_areas_m2
from worksite_engine.vehicle.params import MachineParams
from worksite_engine.vehicle.pile_contact import PilePlacement

# Sample period of the solved lift path.
_STEP_S = 0.02


@dataclass(frozen=True)
class PileDig:
    """The dig's moves (phase-local), its length and the cut it makes."""

    crowd: Trapezoid
    lift: SampledMove
    tilt: Trapezoid
    duration_s: float
    end_lift_m: float
    fill_area_m2: float


def _lift_for_cut(machine: MachineParams, pile: PilePlacement, advance_m: float, tilt_m: float, cut_m: float) -> float:
    """Lift extension putting the tip ``cut_m`` below the surface (or on the ground) where it then is."""
    reach = machine.geometry.bucket_reach_m

    def target_m(ahead_m: float) -> float:
        return float(pile.profile.height_m(advance_m + ahead_m - reach)) - cut_m

    return lift_for_tip_height(machine, target_m, tilt_m, xtol_m=1e-7)


def _spare_lift_speed_m_s(machine: MachineParams, tilt_speed_m_s: np.ndarray) -> np.ndarray:
    """Lift raise speed the pump's flow at high idle still allows beside the tilt's, 10 % kept for steering."""
    pump, work = machine.main_pump, machine.work_hydraulics
    full_m3_s = pump.displacement_m3_per_rad * machine.engine.high_idle_speed_rad_s * pump.volumetric_efficiency
    lift_head_m2 = cylinder_areas_m2(work.lift_bore_m, work.lift_rod_m, work.lift_cylinder_count)[0]
    tilt_head_m2 = cylinder_areas_m2(work.tilt_bore_m, work.tilt_rod_m, 1.0)[0]
    return np.maximum(0.9 * full_m3_s - tilt_head_m2 * np.abs(tilt_speed_m_s), 0.0) / lift_head_m2


def _dig(scene: BaselineScene, machine: MachineParams, pile: PilePlacement, crowd_m: float) -> PileDig:
    level, rack = level_tilt_cylinder_m(machine), scene.tilt_rackback_m
    crowd = Trapezoid(crowd_m, scene.dig_speed_m_s, scene.acceleration_m_s2, scene.deceleration_m_s2)
    accel = scene.tilt_speed_m_s / scene.cylinder_ramp_time_s
    tilt = Trapezoid(rack - level, scene.tilt_speed_m_s, accel, accel, crowd.duration_s)
    duration = max(crowd.duration_s + scene.break_out_s, tilt.end_s)
    tau = np.linspace(0.0, duration, int(math.ceil(duration / _STEP_S)) + 1)
    advance = crowd.evaluate(tau)[0]
    tilt_moved_m, tilt_speed_m_s, _ = tilt.evaluate(tau)
    tilt_m = level + tilt_moved_m
    # The full cut while crowding (the bucket stays on the ground until the surface is that far above
    # the edge), then out to the surface.
    break_out = np.clip((tau - crowd.duration_s) / scene.break_out_s, 0.0, 1.0)
    cut = scene.dig_cut_depth_m * (1.0 - break_out)
    wanted = [_lift_for_cut(machine, pile, a, t, c) for a, t, c in zip(advance, tilt_m, cut, strict=True)]
    # The operator moves the lift no faster than the scene's raise and lower speeds, and while racking
    # back raises it only with the flow the tilt leaves of the pump's (at high idle, 10 % kept for
    # steering); where the surface rises faster the cut runs deeper for a while.
    raise_m_s = np.minimum(scene.lift_raise_speed_m_s, _spare_lift_speed_m_s(machine, tilt_speed_m_s))
    lift = np.zeros_like(tau)
    for k in range(1, tau.size):
        dt = tau[k] - tau[k - 1]
        lift[k] = np.clip(wanted[k], lift[k - 1] - scene.lift_lower_speed_m_s * dt, lift[k - 1] + raise_m_s[k] * dt)
    reach = machine.geometry.bucket_reach_m
    tip = np.array([tip_pose_m(machine, lf, t) for lf, t in zip(lift, tilt_m, strict=True)])
    area = fill_area_m2(pile.profile, (advance + tip[:, 0] - reach).tolist(), tip[:, 1].tolist())
    return PileDig(crowd, SampledMove(tau, lift), tilt, duration, float(lift[-1]), area)


def pile_dig(scene: BaselineScene, machine: MachineParams, pile: PilePlacement) -> PileDig:
    """The dig whose crowd cuts the payload's cross-section (found by bisection on the crowd's length)."""
    needed = scene.payload_kg / (pile.bulk_density_kg_m3 * machine.geometry.bucket_width_m)
    low, high = 0.05, machine.geometry.bucket_reach_m
    if _dig(scene, machine, pile, high).fill_area_m2 < needed:
        raise ScenarioError(
            f"a {scene.dig_cut_depth_m:g} m cut over {high:g} m of crowd takes less than the "
            f"{needed:.2f} m^2 the {scene.payload_kg:g} kg payload needs from this pile"
        )
    for _ in range(14):  # 4 m / 2^14: a quarter of a millimetre of crowd
        mid = 0.5 * (low + high)
        if _dig(scene, machine, pile, mid).fill_area_m2 < needed:
            low = mid
        else:
            high = mid
    return _dig(scene, machine, pile, high)
