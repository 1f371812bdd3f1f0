"""A received plan driven on the reduced-order model: what ``worksite vehicle`` does in place of a machine.

The setpoints become the reference of the baseline's closed-loop operator (speed, position, lift and
tilt loops, steering on articulation), which then drives the reduced-order model through the existing
simulator. The vehicle reports the simulated machine, not the plan: its pose, speeds and fuel rate.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from scipy.optimize import brentq

from worksite_engine.baseline.forward_simulation import (
    APPROACH_POSITION_GAIN_PER_S,
    STANDING_M_S,
    BaselineOperator,
    start_state_at,
)
from worksite_engine.baseline.profiles import PHASE_NAMES, BaselineProfile
from worksite_engine.bridge.setpoints import Setpoint
from worksite_engine.evaluation.plan_replay import plan_engine_speed
from worksite_engine.scheduling.instance import DIESEL_DENSITY_KG_PER_L
from worksite_engine.vehicle.bucket_pose import bucket_pitch_rad
from worksite_engine.vehicle.machine_assembly import machine_model
from worksite_engine.vehicle.machine_simulation import MachineTrace, simulate_machine
from worksite_engine.vehicle.machine_state import tilt_stroke_m
from worksite_engine.vehicle.params import MachineParams

# Phases the operator drives with position feedback (APPROACH_PHASES), by direction of travel; a standing
# spell is the dump phase (no position loop, the machine held on the brake).
_FORWARD, _REVERSE, _STANDING = PHASE_NAMES[5], PHASE_NAMES[2], PHASE_NAMES[3]
MAX_ARTICULATION_RAD = 0.7  # ~40 degrees: a mid-size loader's steering stop


def _tilt_for_pitch(machine: MachineParams, lift_m: float, pitch_rad: float) -> float:
    """The tilt cylinder's stroke that gives the bucket ``pitch_rad`` at lift ``lift_m`` (clamped to its stroke)."""
    stroke = tilt_stroke_m(machine)
    low, high = (bucket_pitch_rad(machine, lift_m, x) - pitch_rad for x in (0.0, stroke))
    if low * high > 0.0:
        return 0.0 if abs(low) < abs(high) else stroke
    return float(brentq(lambda x: bucket_pitch_rad(machine, lift_m, x) - pitch_rad, 0.0, stroke, xtol=1e-6))


def setpoint_profile(machine: MachineParams, setpoints: Sequence[Setpoint], rate_hz: int) -> BaselineProfile:
    t = np.array([sp.sample_index for sp in setpoints], dtype=float) / rate_hz
    speed = np.array([sp.speed_m_s for sp in setpoints])
    heading = np.unwrap([sp.heading_rad for sp in setpoints])
    lift = np.array([sp.lift_cylinder_m for sp in setpoints])
    tilt = np.array([_tilt_for_pitch(machine, sp.lift_cylinder_m, sp.bucket_angle_rad) for sp in setpoints])
    # Articulation from the yaw rate, inverting heading_rate = 2 v tan(a / 2) / wheelbase; held while standing.
    yaw_rate = np.gradient(heading, t)
    articulation = np.zeros_like(t)
    for k in range(len(t)):
        moving = abs(speed[k]) > STANDING_M_S
        articulation[k] = (
            2.0 * math.atan(yaw_rate[k] * machine.geometry.wheelbase_m / (2.0 * speed[k]))
            if moving
            else (articulation[k - 1] if k else 0.0)
        )
    articulation = np.clip(articulation, -MAX_ARTICULATION_RAD, MAX_ARTICULATION_RAD)
    phase = tuple(_FORWARD if v > STANDING_M_S else _REVERSE if v < -STANDING_M_S else _STANDING for v in speed)
    bounds, start = [], 0
    for k in range(1, len(phase) + 1):
        if k == len(phase) or phase[k] != phase[start]:
            bounds.append((phase[start], float(t[start]), float(t[min(k, len(t) - 1)])))
            start = k
    return BaselineProfile(
        time_s=t,
        phase=phase,
        phase_bounds_s=tuple(bounds),
        vehicle_speed_m_s=speed,
        vehicle_accel_m_s2=np.gradient(speed, t),
        articulation_rad=articulation,
        articulation_rate_rad_s=np.gradient(articulation, t),
        lift_cylinder_speed_m_s=np.gradient(lift, t),
        lift_cylinder_m=lift,
        tilt_cylinder_speed_m_s=np.gradient(tilt, t),
        tilt_cylinder_m=tilt,
        payload_kg=np.zeros_like(t),  # the plan does not say what the bucket holds
        x_m=np.array([sp.x_m for sp in setpoints]),
        y_m=np.array([sp.y_m for sp in setpoints]),
        heading_rad=heading,
        dump_lift_cylinder_m=math.nan,
        dump_x_m=math.nan,
        dump_y_m=math.nan,
    )


def drive_plan(machine: MachineParams, setpoints: Sequence[Setpoint], rate_hz: int) -> MachineTrace:
    """Simulate the reduced-order model driven by the operator along the setpoints, from the plan's start."""
    profile = setpoint_profile(machine, setpoints, rate_hz)
    estimate = plan_engine_speed({"engine_speed_rad_s": np.array([sp.engine_speed_rad_s for sp in setpoints])})
    operator = BaselineOperator(machine, profile, estimate, position_gain_per_s=APPROACH_POSITION_GAIN_PER_S)
    model = machine_model(machine, "reduced")
    start = start_state_at(model, profile, operator.initial_commands())
    return simulate_machine(model, operator, initial_state=start)


def trace_sample(trace: MachineTrace, machine: MachineParams, t_s: float) -> dict[str, float]:
    """The simulated machine at ``t_s`` (held at the end): the telemetry's values, in their units."""
    k = min(int(np.searchsorted(trace.t_s, t_s, side="right")) - 1, len(trace.t_s) - 1)
    k = max(k, 0)
    lift, tilt = float(trace.signal("lift_cylinder_m")[k]), float(trace.signal("tilt_cylinder_m")[k])
    fuel_kg_h = float(trace.signal("fuel_rate_g_s")[k]) * 3600.0 / 1000.0
    return {
        "x_m": float(trace.signal("x_m")[k]),
        "y_m": float(trace.signal("y_m")[k]),
        "heading_rad": float(trace.signal("heading_rad")[k]),
        "lift_cylinder_m": lift,
        "bucket_angle_rad": float(bucket_pitch_rad(machine, lift, tilt)),
        "engine_speed_rad_s": float(trace.signal("engine_speed_rad_s")[k]),
        "speed_m_s": float(trace.signal("vehicle_speed_m_s")[k]),
        "fuel_rate_l_h": fuel_kg_h / DIESEL_DENSITY_KG_PER_L,
    }
