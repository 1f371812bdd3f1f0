"""The combined loading cycle's control-oriented model (report eq. 92-117), as one CasADi f(x, u, p).

One state vector serves all six stages of the cycle, so stages join by plain continuity:
the transport states of :func:`~worksite_engine.vehicle.control_models.transport_model`
plus the bucket tip's digging states. Parameters switch what each stage does (:class:`CycleMode`
names them, so a stage is built from a mode rather than from these floats):

* ``digging`` (0/1): the bucket tip moves relative to the machine (eq. 112-116), fills
  (fill area A), and the pile resists (F^H, F^N from :mod:`worksite_engine.soil.resistance`);
  with 0 the digging states are frozen (their derivatives vanish), as in the report's transport
  stages, which carry no bucket-tip states;
* ``vehicle_moving`` (0/1): with 0 (bucket loading 2, the stationary stage) the driveline is
  held by the brake and not integrated (the report's stationary model, eq. 65-70, has no
  driveline); the converter then runs at stall and absorbs engine torque (eq. 74);
* ``linkage_coupled`` (0/1): with 1 (the cycle's digging stages) the tip's distance ahead of the
  machine follows the linkage, as described below; with 0 (the digging phase alone, the report's
  problem of eq. 79-91) the report's kinematics;
* ``gear_direction``, ``lift_pumping``, ``gear_ratio``, ``payload_kg`` as in the transport model;
* the pile's shape, its profile's ``parameter_names()`` after those (a parabola's crest, a polyline's
  points): the model is one expression per profile structure, so all the faces of a site share it.

Digging model (report eq. 65-69 and 112-117, in the pile's own frame: ``tip_x_m`` is the
distance from the pile's toe along the loader's heading into the pile, ``tip_z_m`` the height):

* the tip moves along the bucket's pitch ``bucket_angle_rad`` (0 = flat, pointing into the pile,
  positive = curled up) at the translation speed ``bucket_speed_m_s`` (driven by the lift
  cylinder, the report's v_L) plus R * ``bucket_rate_rad_s`` from the tilt (the report's
  R * omega_t), plus the vehicle's own speed in x (eq. 112);
* the report's angle alpha runs from pi/2 to pi with 0.75 pi at the start; ours is pi - alpha,
  in [0, pi/2], so "curling up" is positive. The tip's hydraulic speed v_rel is held >= 0 (a path
  constraint), which keeps the pump's power non-negative (a pump cannot regenerate; see below);
* the lift's translation speed is limited by the pump's flow at the engine's speed (a path
  constraint; without it P / (eta w_e) is a constant-power load with an unstable equilibrium);
* fill area A grows by max(h(x) - z, 0) * dx/dt (the material the tip passes under; the positive
  part is smoothed over 2 cm, see ``DEPTH_SMOOTHING_M``);
* main-pump power (eq. 117): the tip's hydraulic velocity against the soil and the weight of
  bucket plus the material it holds, (F^H cos p + (F^N + m g) sin p) * v_rel / eta;
* pile resistance on the driveline, R_wh / k_f * F^H (eq. 110-111), while the vehicle moves.

Linkage-coupled kinematics (``linkage_coupled`` 1, docs/model-decisions.md #76). The report's tip
moves relative to the machine only forward and up, along its pitch (eq. 112-116), so a standing
machine could push its tip 1.4 m into the pile on the hydraulics, while the linkage reaches at
most 0.7 m further. A real linkage fixes the tip's place once its height and pitch fix both
cylinders: its distance ahead of the machine is reach(z, p)
(:func:`~worksite_engine.vehicle.bucket_pose.tip_reach_polynomial`, a cubic fit of the linkage's own
poses). Coupled, the tip's x-speed relative to the machine is d reach / dt = dreach/dz * z' +
dreach/dp * p' (it can be negative: curling the bucket up pulls the tip back), with z' = v_rel sin p
as in eq. 116, plus the vehicle's speed; the pump's digging power is F^H times the tip's forward
relative speed (its positive part, rounded over ``FORWARD_SPEED_SMOOTHING_M_S``) plus (F^N + m g) z',
over the lift system's efficiency. The pitch is held within the linkage's rack-back stop at the tip's
height (:func:`~worksite_engine.vehicle.bucket_pose.rack_back_limit`, a path constraint): racking
back raises the tip, so near the ground the stop comes early. The fill area still grows by depth
times the tip's x-speed, so a tip moving back under the surface nets fill out (conservative: the
plan must cut more than it keeps).

The lift-cylinder states are those of the transport model. While digging they are held (the
tip's own states carry the motion); transport after loading lifts from the approach (carry)
position to the dump height. That counts the lift work done while digging once, in the digging
stages, and the rest once, in transport.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Enum

import casadi as ca

from worksite_engine.soil.pile_profiles import PileProfile
from worksite_engine.soil.resistance import PileResistance
from worksite_engine.units import STANDARD_GRAVITY_M_S2
from worksite_engine.vehicle.bucket_pose import rack_back_limit, tip_reach_polynomial
from worksite_engine.vehicle.control_models import (
    TRANSPORT_CONTROL_NAMES,
    TRANSPORT_CONTROL_SCALE,
    TRANSPORT_OUTPUT_NAMES,
    TRANSPORT_STATE_NAMES,
    TRANSPORT_STATE_SCALE,
    ControlModel,
    Gear,
    Lift,
    TransportMode,
    drive_terms,
)
from worksite_engine.vehicle.params import MachineParams

DIGGING_STATE_NAMES: tuple[str, ...] = (
    "tip_x_m",
    "tip_z_m",
    "bucket_angle_rad",
    "bucket_speed_m_s",
    "bucket_rate_rad_s",
    "fill_area_m2",
)
CYCLE_STATE_NAMES = TRANSPORT_STATE_NAMES + DIGGING_STATE_NAMES
CYCLE_CONTROL_NAMES = TRANSPORT_CONTROL_NAMES + ("bucket_accel_m_s2", "bucket_angular_accel_rad_s2")
CYCLE_PARAMETER_NAMES: tuple[str, ...] = (
    "payload_kg",
    "gear_direction",
    "lift_pumping",
    "gear_ratio",
    "digging",
    "vehicle_moving",
    "linkage_coupled",
)
CYCLE_STATE_SCALE = TRANSPORT_STATE_SCALE + (1.0, 1.0, 1.0, 1.0, 1.0, 1.0)
CYCLE_CONTROL_SCALE = TRANSPORT_CONTROL_SCALE + (1.0, 1.0)
# Tip speed over which the positive part of the tip's forward relative speed is rounded (coupled kinematics).
FORWARD_SPEED_SMOOTHING_M_S = 1e-3
# Width of the smoothed corner of the cutting depth at the surface, m.
DEPTH_SMOOTHING_M = 0.02
CYCLE_OUTPUT_NAMES = TRANSPORT_OUTPUT_NAMES + (
    "cutting_depth_m",
    "pile_horizontal_force_n",
    "pile_normal_force_n",
    "digging_pump_torque_n_m",
)


class Bucket(Enum):
    """What the bucket tip does in a stage: the model parameters ``digging`` and ``linkage_coupled``."""

    HELD = "held"  # its digging states frozen (transport)
    REPORT_KINEMATICS = "report kinematics"  # digging, moving as eq. 112-116 say (the digging phase alone)
    LINKAGE = "linkage"  # digging, its reach following the linkage (the cycle's digging stages, #76)


@dataclass(frozen=True)
class CycleMode:
    """A stage's mode of the cycle model: gear, lift, bucket, and whether the driveline moves (with False
    the brake holds it and it is not integrated)."""

    gear: Gear
    lift: Lift
    bucket: Bucket
    vehicle_moving: bool = True

    def model_parameters(self) -> dict[str, float]:
        return {
            **TransportMode(self.gear, self.lift).model_parameters(),
            "digging": 0.0 if self.bucket is Bucket.HELD else 1.0,
            "vehicle_moving": 1.0 if self.vehicle_moving else 0.0,
            "linkage_coupled": 1.0 if self.bucket is Bucket.LINKAGE else 0.0,
        }


@dataclass(frozen=True)
class PileSetting:
    """What the digging stages need to know of the pile: its profile, its resistance, its material."""

    profile: PileProfile
    resistance: PileResistance
    bulk_density_kg_m3: float


def cycle_parameter_names(pile: PileSetting) -> tuple[str, ...]:
    """The cycle model's parameters: the switches and gear of CYCLE_PARAMETER_NAMES, then the pile's shape."""
    return CYCLE_PARAMETER_NAMES + pile.profile.parameter_names()


def pile_parameter_values(pile: PileSetting) -> dict[str, float]:
    """The pile's shape as the cycle model's parameter values, by name."""
    profile = pile.profile
    return dict(zip(profile.parameter_names(), profile.parameter_values(), strict=True))


def loading_cycle_model(machine: MachineParams, pile: PileSetting) -> ControlModel:
    """The six-stage cycle's model for one machine, material and resistance model, and one pile structure:
    the pile's shape (``pile.profile``'s values) enters as parameters, so any pile of the same
    ``structure_key()`` is the same model with other parameter values."""
    names = cycle_parameter_names(pile)
    x = ca.SX.sym("x", len(CYCLE_STATE_NAMES))
    u = ca.SX.sym("u", len(CYCLE_CONTROL_NAMES))
    p = ca.SX.sym("p", len(names))
    state = dict(zip(CYCLE_STATE_NAMES, ca.vertsplit(x), strict=True))
    control = dict(zip(CYCLE_CONTROL_NAMES, ca.vertsplit(u), strict=True))
    switches, shape = ca.vertsplit(p)[: len(CYCLE_PARAMETER_NAMES)], ca.vertsplit(p)[len(CYCLE_PARAMETER_NAMES) :]
    payload_kg, gear_direction, lift_pumping, gear_ratio, digging, vehicle_moving, coupled = switches
    geometry = machine.geometry

    tip_x, tip_z, angle = state["tip_x_m"], state["tip_z_m"], state["bucket_angle_rad"]
    bucket_speed, bucket_rate = state["bucket_speed_m_s"], state["bucket_rate_rad_s"]
    relative_speed = bucket_speed + geometry.bucket_tip_radius_m * bucket_rate  # eq. 68-69: v_L + R omega_t
    # Cutting depth max(h(x) - z, 0), smoothed over DEPTH_SMOOTHING_M: a hard kink where the tip meets
    # the surface made the resistance switch on and off and the verifying integrator chatter there.
    below = pile.profile.parametric_height_ca(tip_x, shape) - tip_z
    depth = 0.5 * (below + ca.sqrt(below**2 + DEPTH_SMOOTHING_M**2))
    force_h, force_n = pile.resistance.forces_ca(depth)
    force_h, force_n = digging * force_h, digging * force_n
    material_kg = pile.bulk_density_kg_m3 * state["fill_area_m2"] * geometry.bucket_width_m
    bucket_kg = machine.mass.bucket_mass_kg + material_kg
    report_power_w = (
        force_h * ca.cos(angle) + (force_n + bucket_kg * STANDARD_GRAVITY_M_S2) * ca.sin(angle)
    ) * relative_speed
    # Coupled to the linkage (see the module docstring): the tip's height and pitch fix its reach.
    rise_rate = relative_speed * ca.sin(angle)  # eq. 116
    reach = tip_reach_polynomial(machine)(tip_z, angle)
    linkage_x_rate = ca.jacobian(reach, tip_z) * rise_rate + ca.jacobian(reach, angle) * bucket_rate
    forward_rate = 0.5 * (linkage_x_rate + ca.sqrt(linkage_x_rate**2 + FORWARD_SPEED_SMOOTHING_M_S**2))
    linkage_power_w = force_h * forward_rate + (force_n + bucket_kg * STANDARD_GRAVITY_M_S2) * rise_rate
    dig_power_w = (1.0 - coupled) * report_power_w + coupled * linkage_power_w
    relative_x_rate = (1.0 - coupled) * relative_speed * ca.cos(angle) + coupled * linkage_x_rate
    dig_pump_torque = digging * dig_power_w / (machine.lift.lift_system_efficiency * state["engine_speed_rad_s"])
    resistance_torque = vehicle_moving * machine.wheel_radius_per_final_drive_m * force_h  # eq. 111

    terms = drive_terms(
        machine,
        state,
        control,
        payload_kg,
        gear_direction,
        lift_pumping,
        gear_ratio,
        work_pump_torque_n_m=dig_pump_torque,
        resistance_torque_n_m=resistance_torque,
    )
    tip_x_rate = digging * (relative_x_rate + vehicle_moving * terms.speed_m_s)  # eq. 112, or the linkage (coupled)
    x_dot = ca.vertcat(
        terms.d_engine_speed,
        vehicle_moving * terms.d_final_drive_speed,
        vehicle_moving * terms.kinematics,
        control["steering_rate_rad_s"],
        state["lift_cylinder_speed_m_s"],
        control["lift_cylinder_accel_m_s2"],
        tip_x_rate,
        digging * relative_speed * ca.sin(angle),  # eq. 116
        digging * bucket_rate,  # eq. 113
        digging * control["bucket_accel_m_s2"],  # eq. 115
        digging * control["bucket_angular_accel_rad_s2"],  # eq. 114
        depth * tip_x_rate,  # fill area: the material the tip passes under
    )
    outputs = ca.vertcat(terms.outputs, depth, force_h, force_n, dig_pump_torque)
    # The pump's flow limit: at full displacement the lift cylinders, and through the linkage the tip's
    # translation, move at most this fast per rad/s of engine speed (the tilt's smaller flow is left
    # unlimited). Without it the pump's torque P / (eta w_e) is a constant-power load, and the optimizer
    # rode an unstable equilibrium at the engine-speed floor that no replay could follow.
    flow_limit = digging * (bucket_speed - tip_speed_per_engine_rad(machine) * state["engine_speed_rad_s"])
    # The tip moves forward relative to the machine (v_rel >= 0): the pump then does work, never takes it.
    pumping = -digging * relative_speed
    # Coupled, the bucket racks back no further than the linkage's stop allows at the tip's height.
    rack_back = digging * coupled * (angle - rack_back_limit(machine)(tip_z))
    arguments = ["x", "u", "p"]
    return ControlModel(
        machine=machine,
        state_names=CYCLE_STATE_NAMES,
        control_names=CYCLE_CONTROL_NAMES,
        parameter_names=names,
        state_scale=CYCLE_STATE_SCALE,
        control_scale=CYCLE_CONTROL_SCALE,
        output_names=CYCLE_OUTPUT_NAMES,
        dynamics=ca.Function("cycle_dynamics", [x, u, p], [x_dot], arguments, ["x_dot"]),
        fuel_rate_g_s=ca.Function("cycle_fuel_rate_g_s", [x, u, p], [terms.fuel_rate_g_s], arguments, ["fuel"]),
        outputs=ca.Function("cycle_outputs", [x, u, p], [outputs], arguments, ["outputs"]),
        path_constraints=ca.Function(
            "cycle_path_limits", [x, u, p], [ca.vertcat(flow_limit, pumping, rack_back)], arguments, ["h"]
        ),
    )


def tip_speed_per_engine_rad(machine: MachineParams) -> float:
    """Bucket-tip speed (m/s) the main pump's full displacement gives per rad/s of engine speed."""
    pump, work = machine.main_pump, machine.work_hydraulics
    area_m2 = work.lift_cylinder_count * math.pi / 4 * work.lift_bore_m**2
    cylinder_m_s = pump.displacement_m3_per_rad * pump.volumetric_efficiency / area_m2
    return machine.lift.lift_linkage_ratio * cylinder_m_s
