"""Assembly of the full- and reduced-order wheel-loader models from the subsystem modules.

One function builds both, so the two share every equation except the three
reductions of report sec. 2.1.2, each switched by ``order``:

=====================  ==========================================  ==========================================
subsystem              full order                                  reduced order
=====================  ==========================================  ==========================================
driveline              3: engine, final drive, shift transient     2: the transient in closed form (an input)
supply                 3: pump pressure, priority spool x and v    1: pump pressure; spool quasi-static
working hydraulics     8: 2 x (position, speed, head p, rod p)     6: 2 x (position, speed, load pressure)
steering               9 (see :mod:`steering`)                     6 (see :mod:`steering`)
=====================  ==========================================  ==========================================

The report counts driveline + working hydraulics + steering: 20 -> 14. With
the supply states the models have 23 and 15 (35 % fewer). Four bookkeeping
integrals (x, y, heading, fuel) are in both and are not counted.
"""

from __future__ import annotations

from typing import Literal

import casadi as ca
import numpy as np

from worksite_engine.vehicle import steering
from worksite_engine.vehicle.driveline import DrivelineInputs, driveline_rates
from worksite_engine.vehicle.hydraulics import (
    CylinderCircuit,
    anti_cavitation_flow_m3_s,
    cylinder_areas_m2,
    cylinder_full,
    cylinder_reduced,
    excess_flow_area_m2,
    main_pump,
    pressure_rate_pa_s,
    priority_spool_accel_m_s2,
    priority_spool_equilibrium_m,
    smooth_max_pa,
)
from worksite_engine.vehicle.linkage import bucket_pin_height_m, linkage_dynamics
from worksite_engine.vehicle.linkage_table import tabulated_linkage_accel
from worksite_engine.vehicle.machine_simulation import MODEL_INPUT_NAMES, MachineModel, shift_transient_ratio
from worksite_engine.vehicle.machine_state import (
    KINEMATIC_STATE_NAMES,
    OUTPUT_NAMES,
    heading_rate_rad_s,
    initial_work_state,
    lift_stroke_m,
    tilt_stroke_m,
)
from worksite_engine.vehicle.params import MachineParams

SUBSYSTEMS: tuple[str, ...] = ("driveline", "supply", "working_hydraulics", "steering")
Order = Literal["full", "reduced"]
CYLINDER_STATE_NAMES = ("lift_cylinder_m", "lift_cylinder_speed_m_s", "tilt_cylinder_m", "tilt_cylinder_speed_m_s")


def state_names_for(reduced: frozenset[str]) -> tuple[str, ...]:
    """State names of a model whose subsystems in ``reduced`` take their reduced form."""
    driveline: tuple[str, ...] = ("engine_speed_rad_s", "final_drive_speed_rad_s")
    if "driveline" not in reduced:
        driveline += ("gear_ratio",)
    supply: tuple[str, ...] = ("pump_pressure_pa",)
    if "supply" not in reduced:
        supply += ("priority_spool_m", "priority_spool_speed_m_s")
    if "working_hydraulics" in reduced:
        pressures: tuple[str, ...] = ("lift_load_pressure_pa", "tilt_load_pressure_pa")
    else:
        pressures = ("lift_head_pressure_pa", "lift_rod_pressure_pa", "tilt_head_pressure_pa", "tilt_rod_pressure_pa")
    steer = steering.REDUCED_STEERING_STATE_NAMES if "steering" in reduced else steering.FULL_STEERING_STATE_NAMES
    return driveline + supply + CYLINDER_STATE_NAMES + pressures + steer + KINEMATIC_STATE_NAMES


FULL_STATE_NAMES = state_names_for(frozenset())
REDUCED_STATE_NAMES = state_names_for(frozenset(SUBSYSTEMS))


def _steering(
    machine: MachineParams, full: bool, x: ca.SX, wheel_speed: ca.SX, supply_pa: ca.SX, tank_pa: float
) -> tuple[ca.SX, dict[str, ca.SX]]:
    """The steering circuit fed from pump pressure (the CF path is open whenever steering draws flow).

    No external steering resistance is applied (tyre scrub is not modelled).
    """
    rhs = steering.full_steering_rhs if full else steering.reduced_steering_rhs
    x_dot, y = rhs(machine.steering, x, ca.vertcat(wheel_speed, supply_pa, tank_pa, 0.0))
    out = dict(zip(steering.STEERING_OUTPUT_NAMES, ca.vertsplit(y), strict=True))
    return x_dot, {
        "supply_flow_m3_s": out["supply_flow_m3_s"],
        "load_sense_pa": out["load_sensing_pressure_pa"],
        "articulation_rad": out["articulation_angle_rad"],
    }


def machine_model(machine: MachineParams, order: Order, converter: str = "kotwicki") -> MachineModel:
    """Build the full- or reduced-order model of ``machine`` with the chosen converter method."""
    return subsystem_model(machine, frozenset() if order == "full" else frozenset(SUBSYSTEMS), converter)


def subsystem_model(
    machine: MachineParams, reduced: frozenset[str], converter: str = "kotwicki", exact_linkage: bool = False
) -> MachineModel:
    """A model with the subsystems in ``reduced`` in reduced form and the others in full (for per-subsystem studies).

    ``exact_linkage`` evaluates the symbolic Lagrangian linkage model instead of its tables
    (about 4x slower; used to check what the tables cost in accuracy).
    """
    unknown = sorted(reduced - set(SUBSYSTEMS))
    if unknown:
        raise ValueError(f"unknown subsystem(s) {', '.join(unknown)}; known: {', '.join(SUBSYSTEMS)}")
    state_names = state_names_for(reduced)
    full_steering = "steering" not in reduced
    steering_names = steering.FULL_STEERING_STATE_NAMES if full_steering else steering.REDUCED_STEERING_STATE_NAMES
    x = ca.SX.sym("x", len(state_names))
    u = ca.SX.sym("u", len(MODEL_INPUT_NAMES))
    s = dict(zip(state_names, ca.vertsplit(x), strict=True))
    c = dict(zip(MODEL_INPUT_NAMES, ca.vertsplit(u), strict=True))
    pump_params, work, link = machine.main_pump, machine.work_hydraulics, machine.linkage
    tank = pump_params.tank_pressure_pa
    beta = pump_params.bulk_modulus_pa
    count = work.lift_cylinder_count

    # Steering first: it has priority and sets the LS pressure the priority valve sees.
    steer_dot, steer = _steering(
        machine, full_steering, ca.vertcat(*[s[name] for name in steering_names]), c["steering_wheel_speed_rad_s"],
        s["pump_pressure_pa"], tank,
    )  # fmt: skip
    if "supply" not in reduced:
        spool = s["priority_spool_m"]
    else:
        spool = priority_spool_equilibrium_m(machine.priority_valve, s["pump_pressure_pa"], steer["load_sense_pa"])
    ef_area = excess_flow_area_m2(machine.priority_valve, spool)
    lift_areas = cylinder_areas_m2(work.lift_bore_m, work.lift_rod_m, count)
    tilt_areas = cylinder_areas_m2(work.tilt_bore_m, work.tilt_rod_m, 1.0)
    functions = {
        "lift": (lift_areas, lift_stroke_m(machine), count, work.lift_valve_area_max_m2),
        "tilt": (tilt_areas, tilt_stroke_m(machine), 1.0, work.tilt_valve_area_max_m2),
    }
    cylinders = {}
    for name, (areas, stroke, n, area_max) in functions.items():
        circuit = CylinderCircuit(
            work, beta, areas, stroke, n, area_max, c[f"{name}_valve"], ef_area, s["pump_pressure_pa"], tank
        )
        motion = (s[f"{name}_cylinder_m"], s[f"{name}_cylinder_speed_m_s"])
        if "working_hydraulics" not in reduced:
            pressures = (s[f"{name}_head_pressure_pa"], s[f"{name}_rod_pressure_pa"])
            cylinders[name] = cylinder_full(circuit, *motion, *pressures)
        else:
            cylinders[name] = cylinder_reduced(circuit, *motion, s[f"{name}_load_pressure_pa"])
    lift, tilt = cylinders["lift"], cylinders["tilt"]
    # The LS shuttle valves pass the highest load pressure; smoothed over 1 bar, which keeps the
    # integrator from stepping down every time the highest load changes hands.
    work_ls = smooth_max_pa(lift["load_sense_pa"], tilt["load_sense_pa"])
    load_sense = smooth_max_pa(work_ls, steer["load_sense_pa"])
    pump_flow, pump_torque = main_pump(pump_params, s["engine_speed_rad_s"], s["pump_pressure_pa"], load_sense)
    ef_flow = lift["supply_flow_m3_s"] + tilt["supply_flow_m3_s"]
    pump_pressure_rate = pressure_rate_pa_s(
        beta,
        pump_params.outlet_volume_m3,
        pump_flow
        - steer["supply_flow_m3_s"]
        - ef_flow
        - pump_params.leakage_m3_s_pa * (s["pump_pressure_pa"] - tank)
        # When the steering unit draws more than the pump gives, the line falls to tank and oil is drawn in
        # (cavitation), as at the cylinder ports; without it the pressure ran to -81 MPa and motored the engine.
        + anti_cavitation_flow_m3_s(work, s["pump_pressure_pa"], tank),
    )  # eq. 11

    q = ca.vertcat(
        s["lift_cylinder_m"] + link.lift_cylinder_min_length_m, s["tilt_cylinder_m"] + link.tilt_cylinder_min_length_m
    )
    qdot = ca.vertcat(s["lift_cylinder_speed_m_s"], s["tilt_cylinder_speed_m_s"])
    linkage_forces = (lift["force_n"], tilt["force_n"], c["soil_force_x_n"], c["soil_force_y_n"])
    if exact_linkage:
        # eq. 20-21 with these coordinates: the generalized lift force is the two cylinders' total.
        qddot = linkage_dynamics(link)(q, qdot, lift["force_n"] / count, *linkage_forces[1:], c["payload_kg"])
    else:
        qddot = tabulated_linkage_accel(link, q, qdot, *linkage_forces, c["payload_kg"])

    drive = driveline_rates(
        machine,
        converter,
        s["engine_speed_rad_s"],
        s["final_drive_speed_rad_s"],
        DrivelineInputs(
            throttle=c["throttle"],
            brake=c["brake"],
            gear_ratio=shift_transient_ratio(
                machine, c["gear_ratio_at_step_start"], c["gear_ratio_command"], c["time_in_step_s"]
            )
            if "driveline" in reduced
            else s["gear_ratio"],
            clutch_engaged=c["clutch_engaged"],
            bucket_thrust_n=c["bucket_thrust_n"],
            payload_kg=c["payload_kg"],
            hydraulic_torque_n_m=pump_torque,
        ),
    )
    speed = drive["vehicle_speed_m_s"]
    rates = {
        "engine_speed_rad_s": drive["engine_accel_rad_s2"],
        "final_drive_speed_rad_s": drive["final_drive_accel_rad_s2"],
        "pump_pressure_pa": pump_pressure_rate,
        "lift_cylinder_m": s["lift_cylinder_speed_m_s"],
        "lift_cylinder_speed_m_s": qddot[0],
        "tilt_cylinder_m": s["tilt_cylinder_speed_m_s"],
        "tilt_cylinder_speed_m_s": qddot[1],
        "x_m": speed * ca.cos(s["heading_rad"]),
        "y_m": speed * ca.sin(s["heading_rad"]),
        "heading_rad": heading_rate_rad_s(machine, speed, steer["articulation_rad"]),
        "fuel_g": drive["fuel_rate_g_s"],
    }
    rates.update(dict(zip(steering_names, ca.vertsplit(steer_dot), strict=True)))
    if "driveline" not in reduced:
        rates["gear_ratio"] = (c["gear_ratio_command"] - s["gear_ratio"]) / machine.transmission.shift_time_constant_s
    if "supply" not in reduced:
        rates["priority_spool_m"] = s["priority_spool_speed_m_s"]
        rates["priority_spool_speed_m_s"] = priority_spool_accel_m_s2(
            machine.priority_valve, spool, s["priority_spool_speed_m_s"], s["pump_pressure_pa"], steer["load_sense_pa"]
        )
    if "working_hydraulics" not in reduced:
        for name in ("lift", "tilt"):
            rates[f"{name}_head_pressure_pa"] = cylinders[name]["head_pressure_rate_pa_s"]
            rates[f"{name}_rod_pressure_pa"] = cylinders[name]["rod_pressure_rate_pa_s"]
    else:
        for name in ("lift", "tilt"):
            rates[f"{name}_load_pressure_pa"] = cylinders[name]["load_pressure_rate_pa_s"]
    outputs = {
        "engine_torque_n_m": drive["engine_torque_n_m"],
        "vehicle_speed_m_s": speed,
        "fuel_rate_g_s": drive["fuel_rate_g_s"],
        "converter_pump_torque_n_m": drive["converter_pump_torque_n_m"],
        "turbine_torque_n_m": drive["turbine_torque_n_m"],
        "main_pump_torque_n_m": pump_torque,
        "brake_pump_torque_n_m": ca.SX(machine.engine.brake_pump_torque_n_m),
        "pump_flow_m3_s": pump_flow,
        "load_sense_pressure_pa": load_sense,
        "steering_flow_m3_s": steer["supply_flow_m3_s"],
        "articulation_rad": steer["articulation_rad"],
        "bucket_pin_height_m": bucket_pin_height_m(link, q[0]),
        "lift_force_n": lift["force_n"],
    }
    x_dot = ca.vertcat(*[rates[name] for name in state_names])
    y = ca.vertcat(*[outputs[name] for name in OUTPUT_NAMES])

    def initial_state(commands: dict[str, float]) -> np.ndarray:
        values = initial_work_state(machine, commands["payload_kg"])
        rest = steering.rest_state(machine.steering, reduced=not full_steering, tank_pressure_pa=tank)
        values.update(zip(steering_names, rest.tolist(), strict=True))
        values.update(
            engine_speed_rad_s=machine.engine.low_idle_speed_rad_s,
            final_drive_speed_rad_s=0.0,
            gear_ratio=0.0,
            pump_pressure_pa=pump_params.load_sensing_margin_pa + tank,
            priority_spool_m=0.0,
            priority_spool_speed_m_s=0.0,
            x_m=0.0,
            y_m=0.0,
            heading_rad=0.0,
            fuel_g=0.0,
        )
        return np.array([values[name] for name in state_names])

    name = (
        "full-order"
        if not reduced
        else "reduced-order"
        if reduced == set(SUBSYSTEMS)
        else "reduced-" + "-".join(sorted(reduced))
    )
    return MachineModel(
        name=name,
        machine=machine,
        state_names=state_names,
        output_names=OUTPUT_NAMES,
        rhs=ca.Function("machine_rhs", [x, u], [x_dot]),
        outputs=ca.Function("machine_outputs", [x, u], [y]),
        initial_state=initial_state,
    )
