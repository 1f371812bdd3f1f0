"""Control-oriented models the optimizer uses, as CasADi functions f(x, u, p).

The transport model is the report's simplified model (eq. 29-48, fuel rate
eq. 51), in SI units throughout. The same CasADi function is used by the
optimizer's transcription and, evaluated numerically, by the independent
simulator in :mod:`worksite_engine.optimal_control.verification`.

Resolved gaps of the report (see docs/model-decisions.md for the full list):

* Units of eq. 33-35. The text labels pump and turbine speed in rpm while
  eq. 29 and 37 integrate them in rad/s. We use rad/s everywhere; the Kotwicki
  coefficients in the machine files are in N*m/(rad/s)^2 (a coefficient fitted
  in rpm converts by (60/2pi)^2, :func:`worksite_engine.units.rpm2_coefficient_to_rad_s2`).
  The bounds of eq. 57-64 (engine 90-250, final drive -120..100) are only
  plausible in rad/s (250 rad/s = 2387 rpm, 100 rad/s = 12.8 km/h), which
  confirms the choice.
* Gears. The report's eq. 34/38 fix one gear, ratio 2.184. Here the ratio k is
  the parameter ``gear_ratio``, given per stage (the machine's planning ratio, or
  one its gear search tries; docs/model-decisions.md #66). A reversing loader
  engages a reverse gear: the turbine still turns forwards while the final drive
  turns backwards. The parameter ``gear_direction`` d (+1 forward, -1 reverse)
  gives w_t = d * k * w_f and T_drive = d * k * T_t. With the forward gear
  and w_f < 0 (rolling back) the turbine is driven backwards, speed ratio < 0,
  and the converter-mode quadratic then gives the rising pump torque of a
  converter braking its turbine.
* Resistances. Eq. 40 has no sign; rolling resistance and the service brake
  oppose motion. Each transport stage moves one way only (its final-drive
  speed bounds keep w_f on one side of zero), so the resistances act against
  the gear's direction d, which equals sign(w_f) wherever the stage's bounds
  hold. The model is valid only there. A smooth sign, tanh(w_f / 0.5 rad/s),
  was tried first: near standstill it turns the 1500 N*m service brake into a
  damper with a time constant under 10 ms, and IPOPT stalled at every stop.
* Lift power (eq. 36). m_load (g + u_p) v_l / (eta w_e) with the cylinder
  velocity v_l ignores the linkage's lever: the bucket rises about 4 m per
  metre of cylinder travel. We use the power balance at the bucket,
  P = m_lift * r * (g + r * u_p) * v_l / eta with r the linkage ratio. The
  formula holds while the pump lifts (P >= 0): stages using this model bound
  v_l >= 0 and u_p >= -g / r (see :func:`min_lift_accel_m_s2`); a smooth
  positive part instead put a curvature of ~1e8 W/(m/s)^2 at v_l = 0 and
  stalled IPOPT. A stage that lowers the bucket (v_l <= 0) sets the parameter
  ``lift_pumping`` to 0: the bucket falls under gravity through the lift valve
  and the pump does no lifting work (its standby torque is left out, as in
  eq. 29's constant brake-pump term).
* u_s is a steering *rate* (rad/s), since eq. 44 integrates it once; the
  report's "rad/s^2" label is a slip.
* Steering's pump load (not in eq. 29-48, which price no steering). The
  steering unit draws on the main pump through the priority valve; the full
  model's steering cylinders meet a damping B_s (seal friction and the tyres'
  rate-dependent scrub) and a Coulomb friction f_s (eq. 19). In steady
  articulation the pump delivers the cylinders' flow A_s |r u_s| / eta_wv at
  their line pressure (B_s |r u_s| + f_s) / A_s plus its load-sensing margin
  (:func:`steering_pump_power_w`). The power grows with the square of the rate:
  at the 0.436 rad/s bound it is 8 kW (7.4 MPa across the pistons, 0.75 L/s).
  The full model's steady turns at 0.22 and 0.36 rad/s give the same pressure
  difference and flow to 1 % (tests/vehicle/test_steering.py). Left out: the
  frames' inertia (0.6 kJ per swing), the steering valve's return path (it
  holds the outlet line ~5 bar above tank, against 38-62 bar across the
  pistons in those turns), and the pressure the steering forces
  on a lift or tilt function running at the same time (the pump then delivers
  their flow at the higher of the two pressures; lowering the empty bucket
  while steering hard costs the full model up to 20 kW).
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum

import casadi as ca

from worksite_engine.units import STANDARD_GRAVITY_M_S2
from worksite_engine.vehicle.params import MachineParams
from worksite_engine.vehicle.powertrain import blended_converter_torques_n_m, engine_torque_n_m, fuel_rate_g_s

TRANSPORT_STATE_NAMES: tuple[str, ...] = (
    "engine_speed_rad_s",
    "final_drive_speed_rad_s",
    "x_m",
    "y_m",
    "heading_rad",
    "steering_rad",
    "lift_cylinder_m",
    "lift_cylinder_speed_m_s",
)
TRANSPORT_CONTROL_NAMES: tuple[str, ...] = (
    "fuel_injection_mg_per_cycle",
    "steering_rate_rad_s",
    "lift_cylinder_accel_m_s2",
    "brake_torque_n_m",
)
# gear_ratio: the engaged gear's turbine-to-final-drive ratio (its magnitude; gear_direction gives the sign).
TRANSPORT_PARAMETER_NAMES: tuple[str, ...] = ("payload_kg", "gear_direction", "lift_pumping", "gear_ratio")
# Typical magnitudes, used to scale the optimizer's decision variables to order one.
TRANSPORT_STATE_SCALE: tuple[float, ...] = (100.0, 100.0, 10.0, 10.0, 1.0, 1.0, 1.0, 1.0)
TRANSPORT_CONTROL_SCALE: tuple[float, ...] = (100.0, 1.0, 1.0, 1000.0)
# Steering-cylinder speed over which |v| is rounded in the steering's pump power (0.004 rad/s of articulation).
STEERING_SPEED_SMOOTHING_M_S = 1e-3
TRANSPORT_OUTPUT_NAMES: tuple[str, ...] = (
    "speed_m_s",
    "fuel_rate_g_s",
    "engine_torque_n_m",
    "converter_pump_torque_n_m",
    "converter_turbine_torque_n_m",
    "main_pump_torque_n_m",
    "load_torque_n_m",
    "speed_ratio",
    "steering_pump_torque_n_m",
)


class Gear(Enum):
    """The engaged gear's direction, the model parameter ``gear_direction`` (its value)."""

    REVERSE = -1.0
    NEUTRAL = 0.0  # declutched: no gear engaged (a standing loader digging on the brake)
    FORWARD = 1.0


class Lift(Enum):
    """What the main pump does for the lift, the model parameter ``lift_pumping`` (its value)."""

    RAISING = 1.0  # the pump lifts: the lift power of eq. 36 (module docstring)
    UNPUMPED = 0.0  # lowering under gravity through the lift valve, or held: no lifting work


@dataclass(frozen=True)
class TransportMode:
    """A stage's mode of the transport model: its gear and its lift, as the model's parameters."""

    gear: Gear
    lift: Lift

    def model_parameters(self) -> dict[str, float]:
        return {"gear_direction": self.gear.value, "lift_pumping": self.lift.value}


def steering_pump_power_w(machine: MachineParams, steering_rate_rad_s: ca.SX) -> ca.SX:
    """Main-pump power the steering circuit draws to articulate at ``steering_rate_rad_s`` (see the module docstring).

    The steering cylinders' speed v = r * rate meets the full model's damping B_s and seal friction f_s
    (eq. 19, :mod:`~worksite_engine.vehicle.steering`), so the line pressure is (B_s |v| + f_s) / A_s. The
    load-sensing pump delivers the steering unit's flow A_s |v| / eta_wv at that pressure plus its margin.
    """
    steer, pump = machine.steering, machine.main_pump
    area_m2 = steer.cylinder_effective_area_m2
    # |v|, rounded over STEERING_SPEED_SMOOTHING_M_S so the cost stays smooth at a standstill of the steering.
    speed_m_s = ca.sqrt((steer.articulation_lever_arm_m * steering_rate_rad_s) ** 2 + STEERING_SPEED_SMOOTHING_M_S**2)
    line_pa = (steer.cylinder_viscous_damping_n_s_m * speed_m_s + steer.cylinder_coulomb_friction_n) / area_m2
    flow_m3_s = area_m2 * speed_m_s / steer.gerotor_volumetric_efficiency
    pump_efficiency = pump.volumetric_efficiency * pump.mechanical_efficiency
    return (line_pa + pump.load_sensing_margin_pa) * flow_m3_s / pump_efficiency


def min_lift_accel_m_s2(machine: MachineParams) -> float:
    """Lowest lift-cylinder acceleration for which the lift power formula holds (bucket at most in free fall)."""
    return -STANDARD_GRAVITY_M_S2 / machine.lift.lift_linkage_ratio


@dataclass(frozen=True)
class ControlModel:
    """A control-oriented model: named signals and CasADi functions over them."""

    machine: MachineParams
    state_names: tuple[str, ...]
    control_names: tuple[str, ...]
    parameter_names: tuple[str, ...]
    state_scale: tuple[float, ...]
    control_scale: tuple[float, ...]
    output_names: tuple[str, ...]
    dynamics: ca.Function  # (x, u, p) -> dx/dt
    fuel_rate_g_s: ca.Function  # (x, u, p) -> fuel mass flow, g/s
    outputs: ca.Function  # (x, u, p) -> named outputs
    # (x, u, p) -> h, held at h <= 0 at every node (limits the dynamics alone do not express), if any.
    path_constraints: ca.Function | None = None

    @property
    def state_count(self) -> int:
        return len(self.state_names)

    @property
    def control_count(self) -> int:
        return len(self.control_names)

    def index(self, state_name: str) -> int:
        return self.state_names.index(state_name)


@dataclass(frozen=True)
class DriveTerms:
    """The transport model's right-hand side terms, shared by every model built on it."""

    d_engine_speed: ca.SX
    d_final_drive_speed: ca.SX
    kinematics: ca.SX  # d/dt of (x, y, heading)
    speed_m_s: ca.SX
    fuel_rate_g_s: ca.SX
    outputs: ca.SX  # TRANSPORT_OUTPUT_NAMES


def drive_terms(
    machine: MachineParams,
    state: dict[str, ca.SX],
    control: dict[str, ca.SX],
    payload_kg: ca.SX,
    gear_direction: ca.SX,
    lift_pumping: ca.SX,
    gear_ratio: ca.SX,
    work_pump_torque_n_m: ca.SX | float = 0.0,
    resistance_torque_n_m: ca.SX | float = 0.0,
) -> DriveTerms:
    """Engine, converter, driveline and kinematics (eq. 29-44, 51), with two hooks for the digging stages:
    ``work_pump_torque_n_m`` (main-pump torque for bucket work other than transport lifting, eq. 117) and
    ``resistance_torque_n_m`` (pile resistance on the final drive, eq. 110-111, acting against motion)."""
    w_e, w_f = state["engine_speed_rad_s"], state["final_drive_speed_rad_s"]
    heading, steering, lift_speed = state["heading_rad"], state["steering_rad"], state["lift_cylinder_speed_m_s"]
    fuel_mg, lift_accel, brake_torque = (
        control["fuel_injection_mg_per_cycle"],
        control["lift_cylinder_accel_m_s2"],
        control["brake_torque_n_m"],
    )
    engine, driveline, lift = machine.engine, machine.driveline, machine.lift
    meters_per_rad = machine.wheel_radius_per_final_drive_m
    vehicle_mass_kg = machine.mass.operating_mass_kg + payload_kg
    lift_mass_kg = machine.mass.bucket_mass_kg + payload_kg

    # Engine, eq. 29-32, 36.
    t_engine = engine_torque_n_m(engine, fuel_mg, w_e)
    w_turbine = gear_direction * gear_ratio * w_f  # eq. 34, with the gear's direction
    t_pump, t_turbine = blended_converter_torques_n_m(machine.torque_converter, w_e, w_turbine, ca.tanh)  # eq. 33, 39
    # Neutral (gear_direction 0, the transmission cut-off a standing loader uses while digging): the
    # turbine spins free with the pump, so the converter loads the engine with nothing.
    t_pump = t_pump * gear_direction**2
    lift_power_w = (
        lift_mass_kg
        * lift.lift_linkage_ratio
        * (STANDARD_GRAVITY_M_S2 + lift.lift_linkage_ratio * lift_accel)
        * lift_speed
    )
    t_main_pump = lift_pumping * lift_power_w / (lift.lift_system_efficiency * w_e)  # eq. 36, see module docstring
    t_steering_pump = steering_pump_power_w(machine, control["steering_rate_rad_s"]) / w_e
    t_main_pump = t_main_pump + work_pump_torque_n_m + t_steering_pump
    d_w_e = (t_engine - t_pump - t_main_pump - engine.brake_pump_torque_n_m) / engine.lumped_inertia_kg_m2

    # Driveline, eq. 37-40 (and 110-111).
    motion_sign = gear_direction  # see the module docstring: valid while sign(w_f) = d
    t_drive = gear_direction * gear_ratio * t_turbine
    t_load = meters_per_rad * driveline.rolling_resistance_coefficient * vehicle_mass_kg * STANDARD_GRAVITY_M_S2
    inertia_final_drive = (
        driveline.driveshaft_inertia_kg_m2
        + vehicle_mass_kg * meters_per_rad**2
        + driveline.wheel_inertia_total_kg_m2 / driveline.final_drive_ratio**2
    )
    d_w_f = (t_drive - (t_load + brake_torque + resistance_torque_n_m) * motion_sign) / inertia_final_drive

    # Kinematics and steering of the articulated frame, eq. 41-43.
    speed_m_s = meters_per_rad * w_f
    kinematics = ca.vertcat(
        speed_m_s * ca.cos(heading),
        speed_m_s * ca.sin(heading),
        2.0 * speed_m_s * ca.tan(steering / 2.0) / machine.geometry.wheelbase_m,
    )
    fuel = fuel_rate_g_s(engine, fuel_mg, w_e)
    outputs = ca.vertcat(
        speed_m_s,
        fuel,
        t_engine,
        t_pump,
        t_turbine,
        t_main_pump,
        t_load * motion_sign,
        w_turbine / w_e,
        t_steering_pump,
    )
    return DriveTerms(d_w_e, d_w_f, kinematics, speed_m_s, fuel, outputs)


def transport_model(machine: MachineParams) -> ControlModel:
    """The report's simplified transport model, eq. 29-48 and 51, for one machine."""
    x = ca.SX.sym("x", len(TRANSPORT_STATE_NAMES))
    u = ca.SX.sym("u", len(TRANSPORT_CONTROL_NAMES))
    p = ca.SX.sym("p", len(TRANSPORT_PARAMETER_NAMES))
    state = dict(zip(TRANSPORT_STATE_NAMES, ca.vertsplit(x), strict=True))
    control = dict(zip(TRANSPORT_CONTROL_NAMES, ca.vertsplit(u), strict=True))
    payload_kg, gear_direction, lift_pumping, gear_ratio = ca.vertsplit(p)
    terms = drive_terms(machine, state, control, payload_kg, gear_direction, lift_pumping, gear_ratio)
    # Steering, eq. 44; lifting, eq. 45-46.
    x_dot = ca.vertcat(
        terms.d_engine_speed,
        terms.d_final_drive_speed,
        terms.kinematics,
        control["steering_rate_rad_s"],
        state["lift_cylinder_speed_m_s"],
        control["lift_cylinder_accel_m_s2"],
    )
    return ControlModel(
        machine=machine,
        state_names=TRANSPORT_STATE_NAMES,
        control_names=TRANSPORT_CONTROL_NAMES,
        parameter_names=TRANSPORT_PARAMETER_NAMES,
        state_scale=TRANSPORT_STATE_SCALE,
        control_scale=TRANSPORT_CONTROL_SCALE,
        output_names=TRANSPORT_OUTPUT_NAMES,
        dynamics=ca.Function("transport_dynamics", [x, u, p], [x_dot], ["x", "u", "p"], ["x_dot"]),
        fuel_rate_g_s=ca.Function(
            "transport_fuel_rate_g_s", [x, u, p], [terms.fuel_rate_g_s], ["x", "u", "p"], ["fuel_rate_g_s"]
        ),
        outputs=ca.Function("transport_outputs", [x, u, p], [terms.outputs], ["x", "u", "p"], ["outputs"]),
    )
