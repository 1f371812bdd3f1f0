"""The cycle model's digging kinematics: the report's (eq. 112-116) and the linkage-coupled ones (#76)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from worksite_engine import api
from worksite_engine.optimal_control.cycle_scene import pile_setting
from worksite_engine.units import STANDARD_GRAVITY_M_S2
from worksite_engine.vehicle.bucket_pose import cylinders_for_tip, level_tilt_cylinder_m, tip_ahead_m
from worksite_engine.vehicle.loading_cycle_model import loading_cycle_model, pile_parameter_values
from worksite_engine.vehicle.params import load_machine

SCENARIO = Path(__file__).resolve().parents[2] / "scenarios" / "cycle_reference.json"
MACHINE = load_machine("reference-midsize")
SETTING = pile_setting(api.load_scenario(SCENARIO), MACHINE)  # type: ignore[arg-type]
MODEL = loading_cycle_model(MACHINE, SETTING)


def _evaluate(state: dict[str, float], coupled: float, vehicle_moving: float = 0.0) -> tuple[dict, dict]:
    x = np.zeros(MODEL.state_count)
    for name, value in {"engine_speed_rad_s": 150.0, **state}.items():
        x[MODEL.index(name)] = value
    u = np.zeros(MODEL.control_count)
    parameters = dict(
        payload_kg=0.0,
        gear_direction=0.0 if vehicle_moving == 0.0 else 1.0,
        lift_pumping=0.0,
        gear_ratio=MACHINE.driveline.turbine_to_final_drive_ratio,
        digging=1.0,
        vehicle_moving=vehicle_moving,
        linkage_coupled=coupled,
        **pile_parameter_values(SETTING),
    )
    p = np.array([parameters[name] for name in MODEL.parameter_names])
    x_dot = np.asarray(MODEL.dynamics(x, u, p)).ravel()
    outputs = np.asarray(MODEL.outputs(x, u, p)).ravel()
    return dict(zip(MODEL.state_names, x_dot, strict=True)), dict(zip(MODEL.output_names, outputs, strict=True))


# Tip states (height, pitch, translation speed, pitch rate) across a dig: crowding, lifting, curling (poses
# the linkage reaches: at 1 m the tilt stroke ends at a pitch of 0.66 rad).
POSES = [(0.2, 0.1, 0.3, 0.1), (0.6, 0.4, 0.4, 0.3), (1.0, 0.6, 0.2, 0.5)]


@pytest.mark.parametrize(("z", "pitch", "speed", "rate"), POSES)
def test_coupled_tip_moves_as_the_linkage_moves_it(z: float, pitch: float, speed: float, rate: float) -> None:
    state = {"tip_x_m": 0.5, "tip_z_m": z, "bucket_angle_rad": pitch, "bucket_speed_m_s": speed}
    state["bucket_rate_rad_s"] = rate
    x_dot, _ = _evaluate(state, coupled=1.0)
    relative = speed + MACHINE.geometry.bucket_tip_radius_m * rate
    assert x_dot["tip_z_m"] == pytest.approx(relative * math.sin(pitch), rel=1e-12)  # eq. 116 either way
    # The linkage itself: the cylinders for the pose now and a moment later, and how far the tip moved ahead.
    dt = 1e-3
    before = cylinders_for_tip(MACHINE, z, pitch, (0.3, level_tilt_cylinder_m(MACHINE)))
    after = cylinders_for_tip(MACHINE, z + x_dot["tip_z_m"] * dt, pitch + rate * dt, before)
    linkage_rate = (tip_ahead_m(MACHINE, *after) - tip_ahead_m(MACHINE, *before)) / dt
    assert x_dot["tip_x_m"] == pytest.approx(linkage_rate, abs=0.02 * max(abs(linkage_rate), relative))


def test_report_kinematics_move_the_tip_along_its_pitch() -> None:
    state = {"tip_x_m": 0.5, "tip_z_m": 0.6, "bucket_angle_rad": 0.4, "bucket_speed_m_s": 0.4, "bucket_rate_rad_s": 0.3}
    x_dot, _ = _evaluate(state, coupled=0.0)
    relative = 0.4 + MACHINE.geometry.bucket_tip_radius_m * 0.3
    assert x_dot["tip_x_m"] == pytest.approx(relative * math.cos(0.4), rel=1e-12)  # eq. 112, standing


def test_curling_up_pulls_the_coupled_tip_back_and_the_pump_is_not_paid_for_it() -> None:
    # Standing, the bucket curled past ~0.8 rad: curling further swings the tip up and back toward the machine.
    state = {"tip_x_m": 0.8, "tip_z_m": 0.5, "bucket_angle_rad": 1.0, "bucket_speed_m_s": 0.0, "bucket_rate_rad_s": 0.8}
    x_dot, out = _evaluate(state, coupled=1.0)
    assert x_dot["tip_x_m"] < 0.0
    # Digging power: F^H only on forward motion (none here), (F^N + weight) on the rise.
    rise = MACHINE.geometry.bucket_tip_radius_m * 0.8 * math.sin(1.0)
    bucket_kg = MACHINE.mass.bucket_mass_kg
    power = (out["pile_normal_force_n"] + bucket_kg * STANDARD_GRAVITY_M_S2) * rise
    expected = power / (MACHINE.lift.lift_system_efficiency * 150.0)
    assert out["digging_pump_torque_n_m"] == pytest.approx(expected, rel=2e-3)
