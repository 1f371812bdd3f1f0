"""Hydrostatic steering (report eq. 10, 13, 16-19; reduction of sec. 2.1.2 item 3): physical sanity checks.

Expected values are hand calculations from the machine file's steering parameters (gerotor displacement,
cylinder bore and rod, lever arm, relief setting), never numbers copied from running the code under test.
The models are integrated with SUNDIALS CVODES through CasADi, with the inputs held piecewise constant and
the integrator restarted at every switch.

Test conditions: the priority valve's CF port is held at 150 bar (a pump well above the steering
pressures here), the tank line at 2 bar. Where a steering script is "realistic", the operator reaches
the commanded wheel speed through a 0.2 s lag and the tyres resist articulation with a scrub torque
T_scrub * tanh(rate / 0.05 rad/s), which is how a vehicle model would drive the resistance-torque input.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, fields, replace
from functools import cache

import casadi as ca
import numpy as np
import pytest

from worksite_engine.errors import MachineModelError
from worksite_engine.vehicle.control_models import steering_pump_power_w
from worksite_engine.vehicle.params import available_machines, load_machine
from worksite_engine.vehicle.steering import (
    FULL_STEERING_STATE_NAMES,
    REDUCED_STEERING_STATE_NAMES,
    RELIEF_CORNER_PA,
    STEERING_INPUT_NAMES,
    STEERING_OUTPUT_NAMES,
    SteeringModel,
    SteeringParams,
    full_steering_rhs,
    reduced_state_from_full,
    reduced_steering_rhs,
    rest_state,
    steering_model,
)

REFERENCE = "reference-midsize"
SUPPLY_PA = 150.0e5
TANK_PA = 2.0e5
WHEEL_SPEED_RAD_S = 2.0 * math.pi * 0.75  # a brisk 0.75 rev/s
OPERATOR_LAG_S = 0.2
SCRUB_RATE_RAD_S = 0.05
SCRUB_TORQUE_N_M = 8.0e3
MODELS = pytest.mark.parametrize("reduced", [False, True], ids=["full", "reduced"])
UNIT_SUFFIXES = ("_rad", "_rad_s", "_pa", "_m", "_m_s", "_m3_s", "_n_m")


@pytest.fixture(scope="module")
def params() -> SteeringParams:
    return load_machine(REFERENCE).steering


# --- hand calculations from the parameters -------------------------------------------------------------------------


def effective_area_m2(p: SteeringParams) -> float:
    """Piston side of one cylinder plus rod side of the other (the pair is cross-connected)."""
    bore, rod = p.cylinder_bore_m, p.cylinder_rod_diameter_m
    return math.pi / 4.0 * bore**2 + math.pi / 4.0 * (bore**2 - rod**2)


def displacement_m3_rad(p: SteeringParams) -> float:
    return p.gerotor_displacement_m3_rev / (2.0 * math.pi)


def articulation_per_wheel_angle(p: SteeringParams) -> float:
    """Gerotor delivery per wheel radian / cylinder area -> cylinder travel; / lever arm -> articulation."""
    travel_m_per_rad = p.gerotor_volumetric_efficiency * displacement_m3_rad(p) / effective_area_m2(p)
    return travel_m_per_rad / p.articulation_lever_arm_m


def lock_to_lock_turns(p: SteeringParams) -> float:
    return 2.0 * p.max_articulation_angle_rad / articulation_per_wheel_angle(p) / (2.0 * math.pi)


# --- simulation harness ----------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Segment:
    """Inputs held for ``duration_s``."""

    duration_s: float
    wheel_speed_rad_s: float
    scrub_torque_n_m: float = 0.0  # amplitude of the tyre scrub, which resists the articulation rate
    external_torque_n_m: float = 0.0  # constant signed torque; positive resists a left (positive) turn
    supply_pressure_pa: float = SUPPLY_PA


@dataclass
class Run:
    model: SteeringModel
    t_s: np.ndarray
    states: np.ndarray  # (samples, nx)
    outputs: np.ndarray  # (samples, ny)
    elapsed_s: float  # integration only

    def state(self, name: str) -> np.ndarray:
        return self.states[:, self.model.index(name)]

    def output(self, name: str) -> np.ndarray:
        return self.outputs[:, self.model.output_index(name)]

    def window(self, start_s: float, end_s: float) -> np.ndarray:
        return (self.t_s >= start_s - 1e-9) & (self.t_s <= end_s + 1e-9)


class Simulator:
    """CVODES on normalised segment time; the operator's wheel speed is an extra (lag) state."""

    def __init__(self, model: SteeringModel, operator_lag_s: float | None, samples_per_segment: int) -> None:
        self.model, self.samples = model, samples_per_segment
        nx = model.state_count
        scale = ca.DM(model.state_scale)
        z = ca.SX.sym("z", nx + 1)
        c = ca.SX.sym("c", 5)  # wheel command, scrub, external torque, supply, duration
        x, wheel = z[:nx] * scale, z[nx]
        wheel_input = c[0] if operator_lag_s is None else wheel
        rate = x[model.index("cylinder_velocity_m_s")] / model.params.articulation_lever_arm_m
        torque = c[1] * ca.tanh(rate / SCRUB_RATE_RAD_S) + c[2]
        u = ca.vertcat(wheel_input, c[3], TANK_PA, torque)
        wheel_rate = 0.0 if operator_lag_s is None else (c[0] - wheel) / operator_lag_s
        ode = c[4] * ca.vertcat(model.dynamics(x, u) / scale, wheel_rate)
        grid = [k / samples_per_segment for k in range(1, samples_per_segment + 1)]
        options = {"abstol": 1e-9, "reltol": 1e-9, "max_num_steps": 200_000}
        self.integrator = ca.integrator("steering", "cvodes", {"x": z, "p": c, "ode": ode}, 0.0, grid, options)
        self.output_function = ca.Function("y", [z, c], [model.outputs(x, u)])
        self.scale = np.append(np.asarray(model.state_scale), 1.0)

    def run(self, x0: np.ndarray, segments: list[Segment]) -> Run:
        z = np.append(np.asarray(x0, dtype=float), 0.0) / self.scale
        times, rows, params_rows, t = [0.0], [z], [self._parameters(segments[0])], 0.0
        elapsed = 0.0
        for segment in segments:
            c = self._parameters(segment)
            tic = time.perf_counter()
            block = np.asarray(self.integrator(x0=z, p=c)["xf"])
            elapsed += time.perf_counter() - tic
            for k in range(self.samples):
                times.append(t + segment.duration_s * (k + 1) / self.samples)
                rows.append(block[:, k])
                params_rows.append(c)
            z, t = block[:, -1], t + segment.duration_s
        zs = np.array(rows)
        pairs = zip(zs, params_rows, strict=True)
        outputs = np.array([np.asarray(self.output_function(zk, ck)).ravel() for zk, ck in pairs])
        states = zs[:, :-1] * self.scale[:-1]
        assert np.all(np.isfinite(states)), "the steering simulation produced a non-finite state"
        return Run(self.model, np.array(times), states, outputs, elapsed)

    @staticmethod
    def _parameters(s: Segment) -> np.ndarray:
        return np.array(
            [s.wheel_speed_rad_s, s.scrub_torque_n_m, s.external_torque_n_m, s.supply_pressure_pa, s.duration_s]
        )


@cache
def _simulator(reduced: bool, operator_lag_s: float | None, samples_per_segment: int) -> Simulator:
    model = steering_model(load_machine(REFERENCE).steering, reduced=reduced)
    return Simulator(model, operator_lag_s, samples_per_segment)


def simulate(
    p: SteeringParams,
    segments: list[Segment],
    *,
    reduced: bool,
    operator_lag_s: float | None = None,
    samples_per_segment: int = 50,
) -> Run:
    x0 = rest_state(p, reduced=reduced, tank_pressure_pa=TANK_PA)
    return _simulator(reduced, operator_lag_s, samples_per_segment).run(x0, segments)


# --- declarations and parameters -----------------------------------------------------------------------------------


def test_signal_names_are_declared_once_with_units() -> None:
    assert len(FULL_STEERING_STATE_NAMES) == 9
    assert len(REDUCED_STEERING_STATE_NAMES) == 6
    assert len(STEERING_INPUT_NAMES) == 4
    for names in (FULL_STEERING_STATE_NAMES, REDUCED_STEERING_STATE_NAMES, STEERING_INPUT_NAMES, STEERING_OUTPUT_NAMES):
        assert len(set(names)) == len(names)
        assert all(name.endswith(UNIT_SUFFIXES) for name in names), names
    # The reduction keeps the spool, sleeve and piston states and replaces the two pressure pairs by differences.
    kept = set(FULL_STEERING_STATE_NAMES) & set(REDUCED_STEERING_STATE_NAMES)
    assert kept == {"spool_angle_rad", "sleeve_angle_rad", "cylinder_displacement_m", "cylinder_velocity_m_s"}
    for name in ("supply_flow_m3_s", "load_sensing_pressure_pa", "articulation_angle_rad", "articulation_rate_rad_s"):
        assert name in STEERING_OUTPUT_NAMES


def test_every_parameter_is_a_float_with_a_physical_range(params: SteeringParams) -> None:
    assert isinstance(params, SteeringParams)
    for f in fields(SteeringParams):
        assert {"low", "high", "low_open"} <= set(f.metadata), f.name
        value = getattr(params, f.name)
        assert isinstance(value, float), f.name
        assert f.metadata["low"] <= value <= f.metadata["high"], f.name
    # The report's orifice constants (sec. 2.1.1.3).
    assert params.discharge_coefficient == 0.62
    assert params.oil_density_kg_m3 == 850.0


def test_relations_between_fields_are_refused(params: SteeringParams) -> None:
    with pytest.raises(MachineModelError, match="rod"):
        replace(params, cylinder_rod_diameter_m=params.cylinder_bore_m)
    with pytest.raises(MachineModelError, match="dead_band"):
        replace(params, valve_supply_dead_band_rad=params.valve_full_open_angle_rad)


@pytest.mark.parametrize("model_id", available_machines())
def test_bundled_steering_is_in_its_class(model_id: str) -> None:
    p = load_machine(model_id).steering
    # Orbitrol range 40-1000 cm^3/rev; 3-5 steering-wheel turns lock to lock (steering-unit makers' sizing).
    assert 40e-6 <= p.gerotor_displacement_m3_rev <= 1000e-6
    assert 3.0 <= lock_to_lock_turns(p) <= 5.5
    # Steering torque at full valve opening 1-3 N*m; relief 170-210 bar; cylinders stroke within the frame.
    assert 1.0 <= p.centering_spring_stiffness_n_m_rad * p.valve_full_open_angle_rad <= 3.0
    assert 170e5 <= p.relief_pressure_pa <= 210e5
    assert math.radians(30.0) <= p.max_articulation_angle_rad <= math.radians(45.0)


# --- evaluation on floats and symbols ----------------------------------------------------------------------------


@MODELS
def test_right_hand_sides_evaluate_on_floats_and_symbols(params: SteeringParams, reduced: bool) -> None:
    rhs = reduced_steering_rhs if reduced else full_steering_rhs
    names = REDUCED_STEERING_STATE_NAMES if reduced else FULL_STEERING_STATE_NAMES
    x = rest_state(params, reduced=reduced, tank_pressure_pa=TANK_PA) + 0.01 * np.arange(len(names))
    u = [1.0, SUPPLY_PA, TANK_PA, 1000.0]
    x_dot, y = rhs(params, x, u)
    assert isinstance(x_dot, ca.DM) and x_dot.shape == (len(names), 1)
    assert y.shape == (len(STEERING_OUTPUT_NAMES), 1)
    xs, us = ca.SX.sym("x", len(names)), ca.SX.sym("u", 4)
    x_dot_sym, _ = rhs(params, xs, us)
    assert isinstance(x_dot_sym, ca.SX)
    model = steering_model(params, reduced=reduced)
    np.testing.assert_allclose(np.asarray(model.dynamics(x, u)), np.asarray(x_dot), rtol=1e-12, atol=0.0)


def test_reduced_state_replaces_pressure_pairs_by_differences() -> None:
    full = np.array([0.1, 0.05, 2.0, 90e5, 89e5, 0.02, 0.03, 80e5, 10e5])
    np.testing.assert_allclose(reduced_state_from_full(full), [0.1, 0.05, 1e5, 0.02, 0.03, 70e5])


# --- at rest -----------------------------------------------------------------------------------------------------


@MODELS
def test_circuit_at_rest_stays_at_rest(params: SteeringParams, reduced: bool) -> None:
    """No steering input, no load: the closed-centre valve is shut and nothing moves, exactly."""
    x0 = rest_state(params, reduced=reduced, tank_pressure_pa=TANK_PA)
    rhs = reduced_steering_rhs if reduced else full_steering_rhs
    x_dot, _ = rhs(params, x0, [0.0, SUPPLY_PA, TANK_PA, 0.0])
    assert np.all(np.asarray(x_dot) == 0.0)
    run = simulate(params, [Segment(5.0, 0.0)], reduced=reduced)
    assert np.max(np.abs(run.output("articulation_angle_rad"))) < 1e-9
    assert np.max(np.abs(run.output("supply_flow_m3_s"))) < 1e-12
    assert np.all(run.output("load_sensing_pressure_pa") == pytest.approx(TANK_PA, abs=1.0))


@MODELS
def test_held_load_deflects_by_the_oil_compliance_and_does_not_drift(params: SteeringParams, reduced: bool) -> None:
    """A tyre torque applied in neutral compresses the trapped line, then the frame stays put.

    The torque (ramped in over 1 s) pushes the frame right, which compresses line 1 until it carries the
    load, while the anti-cavitation valve keeps the expanding line 2 at tank. The deflection is therefore
    dx = V_1 * dp_1 / (beta * A_s) with dp_1 = T / (r * A_s) and V_1 the line-1 volume at mid-stroke.
    """
    torque = 10.0e3
    ramp = [Segment(0.05, 0.0, external_torque_n_m=torque * (k + 1) / 20) for k in range(20)]
    script = [*ramp, Segment(4.0, 0.0, external_torque_n_m=torque)]
    run = simulate(params, script, reduced=reduced, samples_per_segment=5)
    area, r = effective_area_m2(params), params.articulation_lever_arm_m
    half_stroke = r * params.max_articulation_angle_rad
    line_1_volume = params.cylinder_line_volume_m3 + area * half_stroke
    load_pressure = torque / (r * area)
    expected_deflection_rad = line_1_volume * load_pressure / (params.bulk_modulus_pa * area) / r
    angle = run.output("articulation_angle_rad")
    assert angle[-1] < 0.0  # pushed to the right, against a left turn
    assert -angle[-1] == pytest.approx(expected_deflection_rad, rel=0.05)
    settled = run.window(3.0, 5.0)
    assert np.ptp(angle[settled]) < 1e-3 * expected_deflection_rad  # no drift over the last 2 s
    difference = run.output("chamber_1_pressure_pa")[-1] - run.output("chamber_2_pressure_pa")[-1]
    assert difference == pytest.approx(load_pressure, rel=0.02)
    assert np.max(np.abs(run.output("supply_flow_m3_s"))) < 1e-12


# --- steering response -----------------------------------------------------------------------------------------


@MODELS
@pytest.mark.parametrize("direction", [1.0, -1.0], ids=["left", "right"])
def test_wheel_speed_step_articulates_in_the_commanded_direction(
    params: SteeringParams, reduced: bool, direction: float
) -> None:
    run = simulate(params, [Segment(1.0, direction * WHEEL_SPEED_RAD_S)], reduced=reduced)
    angle = run.output("articulation_angle_rad")
    hand_angle = articulation_per_wheel_angle(params) * WHEEL_SPEED_RAD_S * 1.0
    assert direction * angle[-1] > 0.5 * hand_angle  # well on its way, allowing for the valve lag
    assert direction * angle[-1] < 1.05 * hand_angle
    assert direction * np.mean(run.output("gerotor_flow_m3_s")) > 0.0
    assert np.all(run.output("supply_flow_m3_s") >= -1e-9)  # the unit only draws from the CF port


def _steady_turn(params: SteeringParams, reduced: bool) -> tuple[Run, np.ndarray]:
    run = simulate(params, [Segment(3.0, WHEEL_SPEED_RAD_S, scrub_torque_n_m=SCRUB_TORQUE_N_M)], reduced=reduced)
    return run, run.window(2.0, 3.0)


@MODELS
def test_steady_turning_ratio_matches_the_hand_calculation(params: SteeringParams, reduced: bool) -> None:
    run, steady = _steady_turn(params, reduced)
    angle, spool = run.output("articulation_angle_rad")[steady], run.state("spool_angle_rad")[steady]
    ratio = (angle[-1] - angle[0]) / (spool[-1] - spool[0])
    hand = articulation_per_wheel_angle(params)  # eta_wv * D_p / (A_s * r), ~0.29 rad per wheel turn
    assert ratio == pytest.approx(hand, rel=0.02)
    assert np.mean(run.output("articulation_rate_rad_s")[steady]) == pytest.approx(hand * WHEEL_SPEED_RAD_S, rel=0.02)


@MODELS
def test_flow_continuity_in_steady_turning(params: SteeringParams, reduced: bool) -> None:
    """Supply flow = gerotor flow / eta_wv = displacement x wheel speed; cylinder flow = gerotor flow."""
    run, steady = _steady_turn(params, reduced)
    supply = np.mean(run.output("supply_flow_m3_s")[steady])
    gerotor = np.mean(run.output("gerotor_flow_m3_s")[steady])
    cylinder = effective_area_m2(params) * np.mean(run.state("cylinder_velocity_m_s")[steady])
    eta = params.gerotor_volumetric_efficiency
    assert supply == pytest.approx(displacement_m3_rad(params) * WHEEL_SPEED_RAD_S, rel=0.01)
    assert supply == pytest.approx(gerotor / eta, rel=0.01)
    assert cylinder == pytest.approx(gerotor, rel=0.01)
    # Everything drawn returns to tank: the return passage, plus the gerotor's volumetric loss.
    assert np.mean(run.output("tank_flow_m3_s")[steady]) == pytest.approx(supply, rel=0.01)


@MODELS
def test_load_sensing_reports_the_working_line(params: SteeringParams, reduced: bool) -> None:
    left = simulate(params, [Segment(2.0, WHEEL_SPEED_RAD_S, scrub_torque_n_m=SCRUB_TORQUE_N_M)], reduced=reduced)
    right = simulate(params, [Segment(2.0, -WHEEL_SPEED_RAD_S, scrub_torque_n_m=SCRUB_TORQUE_N_M)], reduced=reduced)
    for run, line in ((left, "chamber_1_pressure_pa"), (right, "chamber_2_pressure_pa")):
        steady = run.window(1.5, 2.0)
        ls, working = run.output("load_sensing_pressure_pa")[steady], run.output(line)[steady]
        np.testing.assert_allclose(ls, working, rtol=0.01)
        # The working line carries at least the scrub torque: T / (A_s r) above tank.
        scrub_pa = SCRUB_TORQUE_N_M / (effective_area_m2(params) * params.articulation_lever_arm_m)
        assert np.all(working - TANK_PA > scrub_pa)


# --- full against reduced order ------------------------------------------------------------------------------------


def test_full_and_reduced_models_agree_on_a_steering_script(params: SteeringParams) -> None:
    """Turn left 2 s, hold 1 s, turn right 2 s: articulation and supply flow within 1 % (RMS over range)."""
    script = [
        Segment(2.0, WHEEL_SPEED_RAD_S, scrub_torque_n_m=SCRUB_TORQUE_N_M),
        Segment(1.0, 0.0, scrub_torque_n_m=SCRUB_TORQUE_N_M),
        Segment(2.0, -WHEEL_SPEED_RAD_S, scrub_torque_n_m=SCRUB_TORQUE_N_M),
    ]
    full = simulate(params, script, reduced=False, operator_lag_s=OPERATOR_LAG_S)
    reduced = simulate(params, script, reduced=True, operator_lag_s=OPERATOR_LAG_S)
    errors = {}
    for name in ("articulation_angle_rad", "supply_flow_m3_s", "articulation_rate_rad_s", "load_sensing_pressure_pa"):
        reference = full.output(name)
        errors[name] = np.sqrt(np.mean((reduced.output(name) - reference) ** 2)) / np.ptp(reference)
    # Runtime is measured by benchmarks/model_reduction.py, not asserted in a unit test.
    assert errors["articulation_angle_rad"] < 0.01
    assert errors["supply_flow_m3_s"] < 0.01
    # The script does steer: left by ~0.6 rad of wheel per second for 2 s, then back.
    assert np.max(full.output("articulation_angle_rad")) > 0.5 * articulation_per_wheel_angle(params) * 2 * math.pi


# --- relief -----------------------------------------------------------------------------------------------------


@MODELS
def test_relief_valve_limits_the_chamber_pressure(params: SteeringParams, reduced: bool) -> None:
    """Steering left into a tyre torque twice what the cylinders can hold at the relief setting.

    The frame yields to the right stop while line 1 sits on its relief valve. Hand bounds:
    * while yielding, the speed is at most (F_load - p_relief A_s) / B_s, so the relief passes at most
      A_s v + eta_wv D_p w and the pressure stays below p_relief + that / k_relief (+ half the corner);
    * on the stop, the relief passes the gerotor's delivery eta_wv Q_CF and p_1 = p_T + p_relief +
      eta_wv Q_CF / k_relief + corner / 2.
    Without the valve the load alone would raise line 1 to 2 p_relief.
    """
    area, r = effective_area_m2(params), params.articulation_lever_arm_m
    relief, gain = params.relief_pressure_pa, params.relief_flow_gain_m3_s_pa
    wheel = 2.0 * math.pi * 0.5
    torque = 2.0 * relief * area * r
    run = simulate(params, [Segment(2.0, wheel, external_torque_n_m=torque, supply_pressure_pa=230e5)], reduced=reduced)
    p_1 = run.output("chamber_1_pressure_pa") - TANK_PA
    eta = params.gerotor_volumetric_efficiency
    max_yield_speed = (torque / r - relief * area) / params.cylinder_viscous_damping_n_s_m
    bound = relief + RELIEF_CORNER_PA / 2 + (area * max_yield_speed + eta * displacement_m3_rad(params) * wheel) / gain
    assert np.max(p_1) <= bound
    assert np.max(p_1) < 1.2 * relief < 2.0 * relief
    assert run.output("articulation_angle_rad")[-1] < -0.95 * params.max_articulation_angle_rad  # on the right stop
    on_stop = run.window(1.5, 2.0)
    q_cf = run.output("supply_flow_m3_s")[on_stop]
    expected = relief + RELIEF_CORNER_PA / 2 + eta * q_cf / gain
    np.testing.assert_allclose(p_1[on_stop], expected, rtol=0.005)
    assert np.all(np.abs(p_1[on_stop] / relief - 1.0) < 0.03)  # near the setting


# --- the control-oriented steering load ------------------------------------------------------------------------------


@MODELS
# (wheel speed, how long it turns): the frame rings on its oil columns (~4 Hz, damping ratio ~0.1) for about
# a second; at 1.25 rev/s (0.36 rad/s) it reaches its stop after about 2 s.
@pytest.mark.parametrize(("wheel_rev_s", "duration_s"), [(0.75, 3.0), (1.25, 1.8)])
def test_control_model_steering_power_matches_a_steady_turn(
    reduced: bool, wheel_rev_s: float, duration_s: float
) -> None:
    """The optimizer's steering pump power (control_models.steering_pump_power_w) against this circuit turning
    steadily: the cylinders' pressure difference from the damping and friction, the supply flow from their speed.
    The control model leaves out the return path's drop (line 2 above tank), which is checked to be small."""
    machine = load_machine("reference-midsize")
    run = simulate(machine.steering, [Segment(duration_s, 2.0 * math.pi * wheel_rev_s)], reduced=reduced)
    steady = run.window(duration_s - 0.5, duration_s)
    rate = float(np.mean(run.output("articulation_rate_rad_s")[steady]))
    line_1, line_2 = (
        float(np.mean(run.output(name)[steady])) for name in ("chamber_1_pressure_pa", "chamber_2_pressure_pa")
    )
    flow = float(np.mean(run.output("supply_flow_m3_s")[steady]))
    assert rate == pytest.approx(0.29 * wheel_rev_s, rel=0.03)  # 0.22 and 0.36 rad/s of articulation
    pump = machine.main_pump
    circuit_w = (
        (line_1 - line_2 + pump.load_sensing_margin_pa)
        * flow
        / (pump.volumetric_efficiency * pump.mechanical_efficiency)
    )
    assert float(steering_pump_power_w(machine, rate)) == pytest.approx(circuit_w, rel=0.01)
    # What it leaves out: the return path holds line 2 some 5 bar above tank, against 38-61 bar across the pistons.
    assert line_2 - TANK_PA < 0.15 * (line_1 - line_2)
