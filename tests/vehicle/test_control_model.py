"""The transport control model (eq. 29-48, 51): hand-checked dynamics, symmetry and energy.

Expected values are computed by hand from the machine parameters and the
report's equations, never copied from running the code under test.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from worksite_engine.units import STANDARD_GRAVITY_M_S2
from worksite_engine.vehicle import powertrain
from worksite_engine.vehicle.control_models import (
    TRANSPORT_CONTROL_NAMES,
    TRANSPORT_PARAMETER_NAMES,
    TRANSPORT_STATE_NAMES,
    ControlModel,
    min_lift_accel_m_s2,
    transport_model,
)
from worksite_engine.vehicle.params import MachineParams, load_machine
from worksite_engine.vehicle.simulation import InputSegment, simulate

G = STANDARD_GRAVITY_M_S2
FORWARD, REVERSE = 1.0, -1.0


@pytest.fixture(scope="module")
def machine() -> MachineParams:
    return load_machine("reference-midsize")


@pytest.fixture(scope="module")
def model(machine: MachineParams) -> ControlModel:
    return transport_model(machine)


def _state(
    engine_speed: float = 180.0,
    final_drive_speed: float = 30.0,
    x: float = 0.0,
    y: float = 0.0,
    heading: float = 0.0,
    steering: float = 0.0,
    lift: float = 0.0,
    lift_speed: float = 0.0,
) -> np.ndarray:
    return np.array([engine_speed, final_drive_speed, x, y, heading, steering, lift, lift_speed], dtype=float)


def _controls(
    fuel: float = 60.0, steering_rate: float = 0.0, lift_accel: float = 0.0, brake: float = 0.0
) -> np.ndarray:
    return np.array([fuel, steering_rate, lift_accel, brake], dtype=float)


PLANNING_GEAR_RATIO = load_machine("reference-midsize").driveline.turbine_to_final_drive_ratio


def _params(
    payload: float = 0.0, direction: float = FORWARD, lift_pumping: float = 1.0, gear_ratio: float = PLANNING_GEAR_RATIO
) -> np.ndarray:
    return np.array([payload, direction, lift_pumping, gear_ratio], dtype=float)


def _x_dot(model: ControlModel, x: np.ndarray, u: np.ndarray, p: np.ndarray) -> np.ndarray:
    return np.asarray(model.dynamics(x, u, p), dtype=float).ravel()


def _outputs(model: ControlModel, x: np.ndarray, u: np.ndarray, p: np.ndarray) -> dict[str, float]:
    values = np.asarray(model.outputs(x, u, p), dtype=float).ravel()
    return dict(zip(model.output_names, values, strict=True))


def _final_drive_inertia(machine: MachineParams, payload_kg: float) -> float:
    """Vehicle, wheels and driveshaft referred to the final drive (eq. 37-38)."""
    d = machine.driveline
    r = machine.geometry.tyre_loaded_radius_m / d.final_drive_ratio
    mass = machine.mass.operating_mass_kg + payload_kg
    return d.driveshaft_inertia_kg_m2 + mass * r**2 + d.wheel_inertia_total_kg_m2 / d.final_drive_ratio**2


def _rolling_torque(machine: MachineParams, payload_kg: float) -> float:
    """Rolling resistance c_rr * m * g at the tyre, referred to the final drive (eq. 40)."""
    r = machine.geometry.tyre_loaded_radius_m / machine.driveline.final_drive_ratio
    mass = machine.mass.operating_mass_kg + payload_kg
    return r * machine.driveline.rolling_resistance_coefficient * mass * G


# --- structure ---------------------------------------------------------------------------------


def test_signal_names_and_sizes(model: ControlModel) -> None:
    assert model.state_count == len(TRANSPORT_STATE_NAMES) == 8
    assert model.control_count == len(TRANSPORT_CONTROL_NAMES) == 4
    assert model.parameter_names == TRANSPORT_PARAMETER_NAMES
    assert len(model.state_scale) == model.state_count
    assert len(model.control_scale) == model.control_count
    assert model.index("final_drive_speed_rad_s") == 1
    assert model.dynamics.size1_out(0) == model.state_count


# --- kinematics, steering, lift ----------------------------------------------------------------


@pytest.mark.parametrize(("heading", "steering", "w_f"), [(0.3, 0.2, 40.0), (2.5, -0.4, 25.0), (-1.0, 0.6, -30.0)])
def test_kinematics_match_the_articulated_frame_by_hand(
    machine: MachineParams, model: ControlModel, heading: float, steering: float, w_f: float
) -> None:
    direction = FORWARD if w_f > 0 else REVERSE
    x = _state(final_drive_speed=w_f, x=5.0, y=-3.0, heading=heading, steering=steering, lift=0.3, lift_speed=0.15)
    u = _controls(steering_rate=0.07, lift_accel=0.4)
    x_dot = _x_dot(model, x, u, _params(direction=direction))

    speed = machine.geometry.tyre_loaded_radius_m / machine.driveline.final_drive_ratio * w_f
    assert x_dot[2] == pytest.approx(speed * math.cos(heading), rel=1e-12)
    assert x_dot[3] == pytest.approx(speed * math.sin(heading), rel=1e-12)
    assert x_dot[4] == pytest.approx(2.0 * speed * math.tan(steering / 2.0) / machine.geometry.wheelbase_m, rel=1e-12)
    assert x_dot[5] == pytest.approx(0.07, rel=1e-12)
    assert x_dot[6] == pytest.approx(0.15, rel=1e-12)
    assert x_dot[7] == pytest.approx(0.4, rel=1e-12)
    assert _outputs(model, x, u, _params(direction=direction))["speed_m_s"] == pytest.approx(speed, rel=1e-12)


def test_straight_ahead_gives_no_yaw(model: ControlModel) -> None:
    x_dot = _x_dot(model, _state(final_drive_speed=50.0, steering=0.0), _controls(), _params())
    assert x_dot[4] == 0.0


# --- powertrain dynamics by hand ---------------------------------------------------------------


def test_engine_and_final_drive_accelerations_match_eq_29_and_37_by_hand(
    machine: MachineParams, model: ControlModel
) -> None:
    payload, w_e, w_f, fuel, brake = 5000.0, 190.0, 45.0, 80.0, 300.0
    lift_speed, lift_accel = 0.2, 0.5
    x = _state(engine_speed=w_e, final_drive_speed=w_f, lift_speed=lift_speed)
    u = _controls(fuel=fuel, lift_accel=lift_accel, brake=brake)
    x_dot = _x_dot(model, x, u, _params(payload=payload))

    e, lift = machine.engine, machine.lift
    k = machine.driveline.turbine_to_final_drive_ratio
    # Eq. 30-32.
    t_indicated = (
        e.indicated_efficiency * e.fuel_lower_heating_value_j_kg * e.cylinder_count * fuel * 1e-6 / (4 * math.pi)
    )
    fmep_pa = 1e5 * (e.friction_c2_bar_per_rad_s2 * w_e**2 + e.friction_c1_bar_per_rad_s * w_e + e.friction_c0_bar)
    t_engine = t_indicated - fmep_pa * e.displacement_m3 / (4 * math.pi)
    # Eq. 33-34, 39: turbine at k * w_f; speed ratio 0.46 is well inside converter mode.
    tc = machine.torque_converter
    scale = tc.oil_density_kg_m3 * tc.diameter_m**5
    w_t = k * w_f
    t_pump = scale * (tc.pump_converter_0 * w_e**2 + tc.pump_converter_1 * w_e * w_t + tc.pump_converter_2 * w_t**2)
    t_turbine = scale * (
        tc.turbine_converter_0 * w_e**2 + tc.turbine_converter_1 * w_e * w_t + tc.turbine_converter_2 * w_t**2
    )
    # Eq. 36 with the linkage lever: bucket lifted at r * v_l with acceleration r * u_p.
    lift_mass = machine.mass.bucket_mass_kg + payload
    r = lift.lift_linkage_ratio
    t_main_pump = lift_mass * r * (G + r * lift_accel) * lift_speed / (lift.lift_system_efficiency * w_e)
    t_main_pump += _steering_pump_power_w(machine, 0.0) / w_e  # the steering at rest draws ~18 W
    d_w_e = (t_engine - t_pump - t_main_pump - e.brake_pump_torque_n_m) / e.lumped_inertia_kg_m2
    d_w_f = (k * t_turbine - _rolling_torque(machine, payload) - brake) / _final_drive_inertia(machine, payload)

    assert x_dot[0] == pytest.approx(d_w_e, rel=1e-6)
    assert x_dot[1] == pytest.approx(d_w_f, rel=1e-6)
    out = _outputs(model, x, u, _params(payload=payload))
    assert out["engine_torque_n_m"] == pytest.approx(t_engine, rel=1e-9)
    assert out["main_pump_torque_n_m"] == pytest.approx(t_main_pump, rel=1e-9)
    assert out["speed_ratio"] == pytest.approx(w_t / w_e, rel=1e-12)
    assert out["converter_pump_torque_n_m"] == pytest.approx(t_pump, rel=1e-6)
    assert out["converter_turbine_torque_n_m"] == pytest.approx(t_turbine, rel=1e-6)


def test_min_lift_accel_is_free_fall_of_the_bucket(machine: MachineParams) -> None:
    assert min_lift_accel_m_s2(machine) * machine.lift.lift_linkage_ratio == pytest.approx(-G, rel=1e-12)


@pytest.mark.parametrize(("w_e", "w", "fuel", "payload"), [(150.0, 20.0, 40.0, 0.0), (220.0, 60.0, 105.0, 5000.0)])
def test_reverse_mirrors_forward(model: ControlModel, w_e: float, w: float, fuel: float, payload: float) -> None:
    u = _controls(fuel=fuel, steering_rate=0.1)
    forward = _x_dot(model, _state(engine_speed=w_e, final_drive_speed=w), u, _params(payload, FORWARD))
    reverse = _x_dot(model, _state(engine_speed=w_e, final_drive_speed=-w), u, _params(payload, REVERSE))
    assert reverse[1] == pytest.approx(-forward[1], rel=1e-12)
    assert reverse[0] == pytest.approx(forward[0], rel=1e-12)
    # The turbine turns forwards in both cases: same speed ratio, same converter torques.
    out_f = _outputs(model, _state(engine_speed=w_e, final_drive_speed=w), u, _params(payload, FORWARD))
    out_r = _outputs(model, _state(engine_speed=w_e, final_drive_speed=-w), u, _params(payload, REVERSE))
    assert out_r["speed_ratio"] == pytest.approx(out_f["speed_ratio"], rel=1e-12)
    assert out_r["converter_turbine_torque_n_m"] == pytest.approx(out_f["converter_turbine_torque_n_m"], rel=1e-12)
    assert out_r["speed_m_s"] == pytest.approx(-out_f["speed_m_s"], rel=1e-12)


@pytest.mark.parametrize(("w_f", "direction"), [(30.0, FORWARD), (-30.0, REVERSE)])
def test_brake_opposes_motion_in_both_directions(
    machine: MachineParams, model: ControlModel, w_f: float, direction: float
) -> None:
    x = _state(engine_speed=170.0, final_drive_speed=w_f)
    p = _params(payload=2000.0, direction=direction)
    free = _x_dot(model, x, _controls(fuel=50.0, brake=0.0), p)[1]
    braked = _x_dot(model, x, _controls(fuel=50.0, brake=1000.0), p)[1]
    # 1000 N*m of brake decelerates |w_f| by 1000 / J_f.
    expected_change = -math.copysign(1000.0, w_f) / _final_drive_inertia(machine, 2000.0)
    assert braked - free == pytest.approx(expected_change, rel=1e-9)
    # Engine side is not affected by the service brake.
    assert _x_dot(model, x, _controls(fuel=50.0, brake=1000.0), p)[0] == pytest.approx(
        _x_dot(model, x, _controls(fuel=50.0), p)[0], rel=1e-12
    )


@pytest.mark.parametrize(("w_f", "direction"), [(40.0, FORWARD), (-40.0, REVERSE)])
def test_hard_braking_slows_the_vehicle_in_both_directions(model: ControlModel, w_f: float, direction: float) -> None:
    x = _state(engine_speed=120.0, final_drive_speed=w_f)
    d_w_f = _x_dot(model, x, _controls(fuel=0.0, brake=5000.0), _params(direction=direction))[1]
    assert math.copysign(1.0, w_f) * d_w_f < 0.0


@pytest.mark.parametrize(("w_f", "direction"), [(30.0, FORWARD), (-30.0, REVERSE)])
def test_rolling_resistance_opposes_motion_in_both_directions(
    machine: MachineParams, model: ControlModel, w_f: float, direction: float
) -> None:
    frictionless = replace(machine, driveline=replace(machine.driveline, rolling_resistance_coefficient=0.0))
    ideal = transport_model(frictionless)
    payload = 3000.0
    x, u, p = _state(engine_speed=160.0, final_drive_speed=w_f), _controls(fuel=40.0), _params(payload, direction)
    change = _x_dot(model, x, u, p)[1] - _x_dot(ideal, x, u, p)[1]
    expected = -math.copysign(_rolling_torque(machine, payload), w_f) / _final_drive_inertia(machine, payload)
    assert change == pytest.approx(expected, rel=1e-9)
    assert math.copysign(1.0, w_f) * change < 0.0
    load = _outputs(model, x, u, p)["load_torque_n_m"]
    assert load == pytest.approx(math.copysign(_rolling_torque(machine, payload), w_f), rel=1e-12)


# --- fuel rate, eq. 51 -------------------------------------------------------------------------


@pytest.mark.parametrize(("fuel_mg", "w_e"), [(0.0, 110.0), (30.0, 150.0), (105.0, 250.0)])
def test_fuel_rate_matches_eq_51_by_hand(
    machine: MachineParams, model: ControlModel, fuel_mg: float, w_e: float
) -> None:
    x, u, p = _state(engine_speed=w_e), _controls(fuel=fuel_mg), _params()
    expected_g_s = fuel_mg * machine.engine.cylinder_count * w_e / (4.0 * math.pi) * 1e-3
    assert float(model.fuel_rate_g_s(x, u, p)) == pytest.approx(expected_g_s, rel=1e-12, abs=1e-15)
    assert _outputs(model, x, u, p)["fuel_rate_g_s"] == pytest.approx(expected_g_s, rel=1e-12, abs=1e-15)


# --- energy, with the simulator ----------------------------------------------------------------


@pytest.fixture(scope="module")
def full_fuel_run(machine: MachineParams, model: ControlModel) -> tuple[np.ndarray, np.ndarray, float]:
    """5 s from rest in the forward gear at full fuel, no payload, states every 0.1 s."""
    e = machine.engine
    start = _state(engine_speed=e.low_idle_speed_rad_s, final_drive_speed=0.0)
    segment = InputSegment(
        duration_s=0.1, controls=_controls(fuel=e.max_fuel_injection_mg_per_cycle), model_parameters=_params()
    )
    result = simulate(model, start, [segment] * 50)
    assert result.t_s[-1] == pytest.approx(5.0)
    return result.t_s, result.states, float(result.fuel_g[-1])


def test_full_fuel_from_rest_accelerates_the_vehicle(full_fuel_run: tuple[np.ndarray, np.ndarray, float]) -> None:
    _t, states, fuel_g = full_fuel_run
    w_f = states[:, 1]
    assert np.all(np.diff(w_f) > 0.0)
    assert np.all(np.diff(states[:, 2]) > 0.0)  # x grows, heading stays 0
    assert np.allclose(states[:, 3:6], 0.0)
    assert fuel_g > 0.0


def test_fuel_energy_exceeds_kinetic_energy_plus_rolling_work(
    machine: MachineParams, full_fuel_run: tuple[np.ndarray, np.ndarray, float]
) -> None:
    t, states, fuel_g = full_fuel_run
    mass = machine.mass.operating_mass_kg
    speed = machine.wheel_radius_per_final_drive_m * states[:, 1]
    fuel_energy_j = fuel_g / 1000.0 * machine.engine.fuel_lower_heating_value_j_kg
    kinetic_j = 0.5 * mass * (speed[-1] ** 2 - speed[0] ** 2)
    distance_m = float(np.trapezoid(speed, t))
    assert distance_m == pytest.approx(states[-1, 2] - states[0, 2], rel=1e-3)
    rolling_j = machine.driveline.rolling_resistance_coefficient * mass * G * distance_m
    assert kinetic_j > 0.0
    assert fuel_energy_j > kinetic_j + rolling_j


def test_indicated_work_balances_every_sink(
    machine: MachineParams, full_fuel_run: tuple[np.ndarray, np.ndarray, float]
) -> None:
    """eta * fuel energy = engine and vehicle kinetic energy + friction + pumps + converter slip + rolling."""
    t, states, fuel_g = full_fuel_run
    e, k = machine.engine, machine.driveline.turbine_to_final_drive_ratio
    w_e, w_f = states[:, 0], states[:, 1]
    indicated_j = e.indicated_efficiency * fuel_g / 1000.0 * e.fuel_lower_heating_value_j_kg

    engine_kinetic_j = 0.5 * e.lumped_inertia_kg_m2 * (w_e[-1] ** 2 - w_e[0] ** 2)
    driveline_kinetic_j = 0.5 * _final_drive_inertia(machine, 0.0) * (w_f[-1] ** 2 - w_f[0] ** 2)
    friction_j = float(np.trapezoid(powertrain.friction_torque_n_m(e, w_e) * w_e, t))
    brake_pump_j = e.brake_pump_torque_n_m * float(np.trapezoid(w_e, t))
    rolling_j = _rolling_torque(machine, 0.0) * float(np.trapezoid(w_f, t))
    t_pump, t_turbine = powertrain.blended_converter_torques_n_m(machine.torque_converter, w_e, k * w_f, np.tanh)
    slip_power_w = t_pump * w_e - t_turbine * k * w_f
    assert np.all(slip_power_w >= 0.0)  # a converter cannot create power
    slip_j = float(np.trapezoid(slip_power_w, t))

    sinks_j = engine_kinetic_j + driveline_kinetic_j + friction_j + brake_pump_j + rolling_j + slip_j
    assert sinks_j == pytest.approx(indicated_j, rel=1e-3)


# --- torque converter --------------------------------------------------------------------------


def test_blended_converter_agrees_with_two_mode_away_from_the_coupling_point(machine: MachineParams) -> None:
    tc = machine.torque_converter
    ratios = np.concatenate([np.linspace(-0.3, 0.79, 110), np.linspace(1.01, 1.2, 20)])
    assert np.all(np.abs(ratios - tc.coupling_speed_ratio) > 0.1)
    for w_p in (110.0, 180.0, 250.0):
        wp = np.full_like(ratios, w_p)
        wt = ratios * w_p
        pump_ref, turbine_ref = powertrain.two_mode_converter_torques_n_m(tc, wp, wt)
        pump, turbine = powertrain.blended_converter_torques_n_m(tc, wp, wt, np.tanh)
        np.testing.assert_allclose(pump, pump_ref, rtol=0.01, atol=1e-3)
        np.testing.assert_allclose(turbine, turbine_ref, rtol=0.01, atol=1e-3)


def test_two_mode_converter_switches_mode_at_the_coupling_ratio(machine: MachineParams) -> None:
    tc = machine.torque_converter
    w_p = 200.0
    below, above = tc.coupling_speed_ratio - 0.05, tc.coupling_speed_ratio + 0.05
    pump, turbine = powertrain.two_mode_converter_torques_n_m(tc, np.array([w_p, w_p]), np.array([below, above]) * w_p)
    assert turbine[0] > pump[0]  # converter mode multiplies torque just below the coupling point
    assert turbine[1] == pump[1]  # fluid coupling: pump torque = turbine torque


@pytest.mark.parametrize("w_p", [110.0, 200.0, 250.0])
def test_stall_torque_ratio(machine: MachineParams, w_p: float) -> None:
    tc = machine.torque_converter
    expected = tc.turbine_converter_0 / tc.pump_converter_0
    assert 2.2 <= expected <= 3.0
    pump, turbine = powertrain.two_mode_converter_torques_n_m(tc, np.array([w_p]), np.array([0.0]))
    assert turbine[0] / pump[0] == pytest.approx(expected, rel=1e-12)
    pump_b, turbine_b = powertrain.blended_converter_torques_n_m(tc, w_p, 0.0, np.tanh)
    assert turbine_b / pump_b == pytest.approx(expected, rel=1e-9)
    # Stall pump torque is the pump capacity rho * D^5 * pi0 times w_p^2.
    assert pump_b == pytest.approx(tc.oil_density_kg_m3 * tc.diameter_m**5 * tc.pump_converter_0 * w_p**2, rel=1e-9)


@pytest.mark.parametrize("w_p", [110.0, 200.0, 250.0])
def test_no_torque_at_speed_ratio_one(machine: MachineParams, model: ControlModel, w_p: float) -> None:
    tc = machine.torque_converter
    stall_pump = tc.capacity_scale_kg_m2 * tc.pump_converter_0 * w_p**2
    pump, turbine = powertrain.two_mode_converter_torques_n_m(tc, np.array([w_p]), np.array([w_p]))
    assert abs(pump[0]) <= 1e-9 * stall_pump
    assert abs(turbine[0]) <= 1e-9 * stall_pump
    pump_b, turbine_b = powertrain.blended_converter_torques_n_m(tc, w_p, w_p, np.tanh)
    assert abs(pump_b) <= 1e-3 * stall_pump
    assert abs(turbine_b) <= 1e-3 * stall_pump
    # Same in the control model: the turbine at w_e when w_f = w_e / 2.184.
    w_f = w_p / machine.driveline.turbine_to_final_drive_ratio
    out = _outputs(model, _state(engine_speed=w_p, final_drive_speed=w_f), _controls(), _params())
    assert out["speed_ratio"] == pytest.approx(1.0, rel=1e-12)
    assert abs(out["converter_pump_torque_n_m"]) <= 1e-3 * stall_pump


def test_a_lowering_stage_does_no_lifting_work(model: ControlModel) -> None:
    x = _state(engine_speed=150.0, final_drive_speed=20.0, lift=0.5, lift_speed=-0.1)
    lowering = _outputs(model, x, _controls(fuel=30.0), _params(payload=0.0, lift_pumping=0.0))
    assert lowering["main_pump_torque_n_m"] == lowering["steering_pump_torque_n_m"]
    lifting = _outputs(model, _state(lift_speed=0.1), _controls(fuel=30.0), _params(payload=0.0))
    assert lifting["main_pump_torque_n_m"] > lifting["steering_pump_torque_n_m"]


def _steering_pump_power_w(machine: MachineParams, rate_rad_s: float) -> float:
    """The steering's pump power by hand: line pressure from B_s and f_s plus the LS margin, times the flow."""
    steer, pump = machine.steering, machine.main_pump
    area = math.pi / 4 * (2 * steer.cylinder_bore_m**2 - steer.cylinder_rod_diameter_m**2)
    speed = math.hypot(steer.articulation_lever_arm_m * rate_rad_s, 1e-3)  # |v| rounded over 1 mm/s
    line_pa = (steer.cylinder_viscous_damping_n_s_m * speed + steer.cylinder_coulomb_friction_n) / area
    flow = area * speed / steer.gerotor_volumetric_efficiency
    return (line_pa + pump.load_sensing_margin_pa) * flow / (pump.volumetric_efficiency * pump.mechanical_efficiency)


@pytest.mark.parametrize("rate_rad_s", [-0.436, 0.1, 0.3])
def test_steering_loads_the_pump_with_its_damping_and_the_margin(
    machine: MachineParams, model: ControlModel, rate_rad_s: float
) -> None:
    w_e = 150.0
    out = _outputs(model, _state(engine_speed=w_e), _controls(steering_rate=rate_rad_s), _params(lift_pumping=0.0))
    expected_w = _steering_pump_power_w(machine, rate_rad_s)
    assert out["steering_pump_torque_n_m"] * w_e == pytest.approx(expected_w, rel=1e-9)
    assert out["main_pump_torque_n_m"] == pytest.approx(out["steering_pump_torque_n_m"], rel=1e-12)
    # 0.3 rad/s by hand: v = 0.078 m/s, 5.15 MPa on 64.4 cm^2, 0.52 L/s at 7.15 MPa over 0.874: 4.24 kW.
    if rate_rad_s == 0.3:
        assert expected_w == pytest.approx(4240.0, rel=2e-3)
