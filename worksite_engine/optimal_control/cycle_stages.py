"""The loading cycle's six stages (report sec. 2.2.3, eq. 92-173), one entry each in CYCLE_STAGES.

Stages (the report's names), all over :func:`~worksite_engine.vehicle.loading_cycle_model.loading_cycle_model`:

1. ``transport_reverse_1``: from the dump pose, back out to a free stop (bucket lowering);
2. ``transport_forward_1``: drive to the approach pose facing the pile, bucket at carry height;
3. ``bucket_loading_1``: drive into the pile while digging, until the machine stops;
4. ``bucket_loading_2``: dig standing still until the bucket holds the payload and its tip is on
   the pile's surface (eq. 125);
5. ``transport_reverse_2``: back out of the pile to a free stop, lifting;
6. ``transport_forward_2``: drive to the dump pose with the bucket at dump height.

An entry (:class:`CycleStageSpec`) gives a stage's name, its phase, its factory (a typed mode of the
model, its bounds, its costs and constraints) and its end pins with their values; nothing else
addresses a stage by its place. Phases are runs of stages with the same phase: each is solved on its
own for the report's starting point, and has one guess (:mod:`~worksite_engine.optimal_control.cycle_guess`).

Only the conditions the report pins are pinned; the rest of each transition (speeds, engine
speed, where the machine stops, how deep it drives in) is left to the optimizer. The bound
tables of eq. 128-171 are garbled (both columns labelled max or min); how each was rebuilt is
in docs/model-decisions.md (#52-#58). The cost is eq. 118: time and fuel normalized by a human
cycle's, weighted 0.35 / 0.65 by default.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from enum import StrEnum

import casadi as ca
import numpy as np

from api_schemas.cycle_scenario import CycleScenario
from worksite_engine.optimal_control.cycle_scene import CycleLayout, site_bounds
from worksite_engine.optimal_control.problem import EndValue
from worksite_engine.optimal_control.scenario_bounds import (
    interval_from_bound,
    machine_limits,
    nearest_equivalent_heading_rad,
)
from worksite_engine.optimal_control.stage import Interval, Stage
from worksite_engine.optimal_control.terms import EndConstraint, Holds
from worksite_engine.optimal_control.time_fuel import PAYLOAD, time_and_fuel, time_fuel_weights
from worksite_engine.soil.pile_profiles import PileProfile
from worksite_engine.vehicle.control_models import ControlModel, Gear, Lift, min_lift_accel_m_s2
from worksite_engine.vehicle.loading_cycle_model import CYCLE_PARAMETER_NAMES, Bucket, CycleMode

# Lift-cylinder extension with the bucket at carry/dig height (the baseline's carry, 10 % of stroke).
CARRY_LIFT_CYLINDER_M = 0.09
# The machine meets the pile and drives into it at most this fast (#76): the FEE is quasi-static (it has
# no inertial term), and without a limit the plan rammed the pile at 2.2 m/s for 100 kN on the edge
# (measured before the rack-back stop was added).
DIGGING_MAX_SPEED_M_S = 1.0
# Fill area the bucket can hold, m^2 (eq. 144: A <= 2).
MAX_FILL_AREA_M2 = 2.0
# Report eq. 144-147 / 152-155, in this model's convention (docs/model-decisions.md #54).
BUCKET_SPEED_M_S: Interval = (0.0, 1.0)
BUCKET_RATE_RAD_S: Interval = (-1.0, 1.0)
BUCKET_ANGLE_RAD: Interval = (0.0, math.pi / 2)
BUCKET_ACCEL_M_S2: Interval = (-1.0, 1.0)
BUCKET_ANGULAR_ACCEL_RAD_S2: Interval = (-1.0, 1.0)
# Transport-stage limits the report keeps across its tables (eq. 128-131, 57-64).
STEERING_RATE_RAD_S: Interval = (-5 * math.pi / 36, 5 * math.pi / 36)
REVERSE_FINAL_DRIVE_RAD_S: Interval = (-100.0, 0.0)
FORWARD_FINAL_DRIVE_RAD_S: Interval = (0.0, 100.0)
LIFT_ACCEL_M_S2: Interval = (-5.0, 5.0)
# Decision #78: each reversing stage ends at least this far behind the dump pose along the dump heading.
# At the dump the reference point stands 3 m short of the truck's centre line (the baseline's standoff),
# its bucket over the truck's side; unconstrained, the optimum backed straight into the dump pose from the
# pile through the truck, and left it driving forward into it. 2 m puts the bucket's edge (about 1.8 m ahead
# of the reference point) behind the truck's side before the loader turns (judgement; report sec. 2.2.3
# draws the V without distances).
DUMP_CLEARANCE_M = 2.0
# The reversing stages' extra solve parameters: the dump pose, in the solve's frame.
DUMP_PARAMETERS = ("dump_x_m", "dump_y_m", "dump_heading_rad")
GEAR = "gear_ratio"
# Controls a stage does not use are fixed at zero.
FROZEN: Interval = (0.0, 0.0)


class CyclePhase(StrEnum):
    """The cycle's phases, in order: each a run of stages solved on its own for the combined solve's start."""

    TRANSPORT_EMPTY = "transport after dumping"
    BUCKET_LOADING = "bucket loading"
    TRANSPORT_LOADED = "transport with lifting"


@dataclass(frozen=True)
class CycleScene:
    """What a stage's end values are drawn from: the scenario, its layout, and the headings the cycle meets."""

    scenario: CycleScenario
    where: CycleLayout
    pile_heading_rad: float  # the pile's heading, the equivalent nearest the dump's
    dump_heading_rad: float  # the dump's heading on return, the equivalent nearest the pile's


@dataclass(frozen=True)
class StageSetting:
    """What every stage factory reads: the model, the scenario's bounds and meshes, the shared end functions."""

    model: ControlModel
    limits: dict[str, Interval]
    common_states: dict[str, Interval]
    transport_duration_s: Interval
    digging_duration_s: Interval
    transport_intervals: int
    digging_intervals: int
    shape_values: dict[str, float]
    clear_of_truck: EndConstraint
    tip_on_surface: EndConstraint


StageFactory = Callable[[StageSetting, str, tuple[str, ...]], Stage]
EndValues = Callable[[CycleScene], dict[str, EndValue]]


@dataclass(frozen=True)
class CycleStageSpec:
    """One stage of the cycle: its name, phase, factory, the states it pins at its end and their values."""

    name: str
    phase: CyclePhase
    factory: StageFactory
    pinned: tuple[str, ...]
    end_values: EndValues

    def stage(self, setting: StageSetting) -> Stage:
        return self.factory(setting, self.name, self.pinned)

    def ends(self, scene: CycleScene) -> dict[str, EndValue]:
        values = self.end_values(scene)
        if tuple(values) != self.pinned:
            raise ValueError(f"stage {self.name}: end values for {tuple(values)}, pins {self.pinned}")
        return values


def transport_stage(gear: Gear, lift: Lift, carrying: bool) -> StageFactory:
    """A transport stage's factory: one way in ``gear``, the lift raising or not, the payload carried or not."""
    mode = CycleMode(gear, lift, Bucket.HELD)
    reversing = gear is Gear.REVERSE

    def build(setting: StageSetting, name: str, pinned: tuple[str, ...]) -> Stage:
        model, limits = setting.model, setting.limits
        lifting = lift is Lift.RAISING
        parameters = {**mode.model_parameters(), **setting.shape_values}
        if not carrying:
            parameters[PAYLOAD] = 0.0
        lowest_lift = max(LIFT_ACCEL_M_S2[0], min_lift_accel_m_s2(model.machine))
        return Stage(
            name=name,
            model=model,
            model_parameters=parameters,
            intervals=setting.transport_intervals,
            duration_bounds_s=setting.transport_duration_s,
            state_bounds={
                **setting.common_states,
                "final_drive_speed_rad_s": REVERSE_FINAL_DRIVE_RAD_S if reversing else FORWARD_FINAL_DRIVE_RAD_S,
                "steering_rad": limits["steering_rad"],  # the machine's stops (eq. 128-131's 40 deg, #65)
                "lift_cylinder_speed_m_s": (0.0, 5.0) if lifting else (-5.0, 0.0),
            },
            control_bounds={
                "fuel_injection_mg_per_cycle": limits["fuel_injection_mg_per_cycle"],
                "brake_torque_n_m": limits["brake_torque_n_m"],
                "steering_rate_rad_s": STEERING_RATE_RAD_S,
                "lift_cylinder_accel_m_s2": (lowest_lift, LIFT_ACCEL_M_S2[1]) if lifting else LIFT_ACCEL_M_S2,
                "bucket_accel_m_s2": FROZEN,
                "bucket_angular_accel_rad_s2": FROZEN,
            },
            end_pinned_states=pinned,
            solve_parameters=(GEAR, *DUMP_PARAMETERS) if reversing else (GEAR,),
            costs=time_and_fuel(model),
            end_constraints=(setting.clear_of_truck,) if reversing else (),
        )

    return build


def digging_stage(moving: bool, ends_on_surface: bool) -> StageFactory:
    """A bucket-loading stage's factory: driving into the pile in a forward gear, or standing declutched
    (transmission cut-off on the brake, standard on wheel loaders: the engine's power goes to the bucket
    rather than a stalled converter); the tip follows the linkage (#76)."""
    mode = CycleMode(Gear.FORWARD if moving else Gear.NEUTRAL, Lift.UNPUMPED, Bucket.LINKAGE, vehicle_moving=moving)

    def build(setting: StageSetting, name: str, pinned: tuple[str, ...]) -> Stage:
        model, limits = setting.model, setting.limits
        machine = model.machine
        return Stage(
            name=name,
            model=model,
            model_parameters={
                **mode.model_parameters(),
                PAYLOAD: 0.0,
                **setting.shape_values,
                # In neutral no gear is engaged and the ratio has no effect; moving, the gear is chosen per solve.
                **({} if moving else {GEAR: machine.driveline.turbine_to_final_drive_ratio}),
            },
            intervals=setting.digging_intervals,
            duration_bounds_s=setting.digging_duration_s,
            state_bounds={
                **setting.common_states,
                "final_drive_speed_rad_s": (0.0, DIGGING_MAX_SPEED_M_S / machine.wheel_radius_per_final_drive_m),
                "bucket_speed_m_s": BUCKET_SPEED_M_S,
                "bucket_rate_rad_s": BUCKET_RATE_RAD_S,
            },
            control_bounds={
                "fuel_injection_mg_per_cycle": limits["fuel_injection_mg_per_cycle"],
                "brake_torque_n_m": limits["brake_torque_n_m"],
                "steering_rate_rad_s": FROZEN,
                "lift_cylinder_accel_m_s2": FROZEN,
                "bucket_accel_m_s2": BUCKET_ACCEL_M_S2,
                "bucket_angular_accel_rad_s2": BUCKET_ANGULAR_ACCEL_RAD_S2,
            },
            end_pinned_states=pinned,
            solve_parameters=(GEAR,) if moving else (),
            costs=time_and_fuel(model),
            end_constraints=(setting.tip_on_surface,) if ends_on_surface else (),
        )

    return build


STOPPED = ("final_drive_speed_rad_s",)
APPROACH = ("x_m", "y_m", "heading_rad", "steering_rad", "lift_cylinder_m", "lift_cylinder_speed_m_s")
DUG = ("bucket_speed_m_s", "bucket_rate_rad_s", "fill_area_m2")
AT_DUMP = ("final_drive_speed_rad_s", "x_m", "y_m", "heading_rad", "lift_cylinder_m", "lift_cylinder_speed_m_s")


def _stopped(scene: CycleScene) -> dict[str, EndValue]:
    return {"final_drive_speed_rad_s": 0.0}


def _at_approach(scene: CycleScene) -> dict[str, EndValue]:
    where = scene.where
    return {
        "x_m": where.approach_x_m,
        "y_m": where.approach_y_m,
        "heading_rad": scene.pile_heading_rad,
        "steering_rad": 0.0,
        "lift_cylinder_m": CARRY_LIFT_CYLINDER_M,
        "lift_cylinder_speed_m_s": 0.0,
    }


def _dug(scene: CycleScene) -> dict[str, EndValue]:
    return {
        "bucket_speed_m_s": 0.0,
        "bucket_rate_rad_s": 0.0,
        "fill_area_m2": (scene.where.required_fill_area_m2, MAX_FILL_AREA_M2),
    }


def _at_dump(scene: CycleScene) -> dict[str, EndValue]:
    dump = scene.scenario.dump
    return {
        "final_drive_speed_rad_s": 0.0,
        "x_m": dump.x_m,
        "y_m": dump.y_m,
        "heading_rad": scene.dump_heading_rad,
        "lift_cylinder_m": dump.lift_cylinder_m,
        "lift_cylinder_speed_m_s": 0.0,
    }


EMPTY, LOADING, LOADED = CyclePhase.TRANSPORT_EMPTY, CyclePhase.BUCKET_LOADING, CyclePhase.TRANSPORT_LOADED
CYCLE_STAGES: tuple[CycleStageSpec, ...] = (
    CycleStageSpec(
        "transport_reverse_1", EMPTY, transport_stage(Gear.REVERSE, Lift.UNPUMPED, False), STOPPED, _stopped
    ),
    CycleStageSpec(
        "transport_forward_1", EMPTY, transport_stage(Gear.FORWARD, Lift.UNPUMPED, False), APPROACH, _at_approach
    ),
    CycleStageSpec("bucket_loading_1", LOADING, digging_stage(moving=True, ends_on_surface=False), STOPPED, _stopped),
    CycleStageSpec("bucket_loading_2", LOADING, digging_stage(moving=False, ends_on_surface=True), DUG, _dug),
    CycleStageSpec("transport_reverse_2", LOADED, transport_stage(Gear.REVERSE, Lift.RAISING, True), STOPPED, _stopped),
    CycleStageSpec("transport_forward_2", LOADED, transport_stage(Gear.FORWARD, Lift.RAISING, True), AT_DUMP, _at_dump),
)
STAGE_NAMES = tuple(spec.name for spec in CYCLE_STAGES)
DIGGING_STAGES = tuple(spec.name for spec in CYCLE_STAGES if spec.phase is LOADING)
# The phases in cycle order (each a contiguous run of CYCLE_STAGES).
PHASES: tuple[CyclePhase, ...] = tuple(dict.fromkeys(spec.phase for spec in CYCLE_STAGES))


def phase_stages(phase: CyclePhase) -> slice:
    """Where ``phase``'s stages sit in CYCLE_STAGES (and in any list of the cycle's stages)."""
    places = [k for k, spec in enumerate(CYCLE_STAGES) if spec.phase is phase]
    if places != list(range(places[0], places[-1] + 1)):
        raise ValueError(f"phase {phase} is not one run of stages")
    return slice(places[0], places[-1] + 1)


def stage_setting(model: ControlModel, scenario: CycleScenario, profile: PileProfile) -> StageSetting:
    """The bounds, meshes and end functions the scenario gives every stage of the cycle."""
    machine = model.machine
    limits = {name: interval_from_bound(bound) for name, bound in machine_limits(machine).items()}
    x_bounds, y_bounds = site_bounds(scenario)
    # States a stage does not move are left unbounded: their zero derivative and continuity already fix
    # them, and a bound as well would make the constraints degenerate (IPOPT then regularizes every
    # factorization, which made solves ~5x slower).
    stroke = machine.lift.lift_cylinder_stroke_m
    peak = float(np.max(profile.height_m(np.linspace(0.0, machine.geometry.bucket_reach_m, 200))))
    common_states = {
        "engine_speed_rad_s": limits["engine_speed_rad_s"],
        "x_m": x_bounds,
        "y_m": y_bounds,
        "lift_cylinder_m": (0.0, stroke),
        "tip_x_m": (0.0, machine.geometry.bucket_reach_m),
        "tip_z_m": (0.0, peak + 0.5),
        "bucket_angle_rad": BUCKET_ANGLE_RAD,
        "fill_area_m2": (0.0, MAX_FILL_AREA_M2),
    }
    # Backing away from the truck (decision #78): a reversing stage ends this far behind the dump pose along
    # its heading, so the loader leaves and meets the truck driving straight at it. The function takes the
    # stage's solve parameters, the gear ratio (unused) and then the dump pose: keeping the gear in its
    # vector keeps the NLP, and with it the solver cache's key, what it was before costs were data.
    p_end, q = ca.SX.sym("x_end", model.state_count), ca.SX.sym("solve", 1 + len(DUMP_PARAMETERS))
    behind = (p_end[model.index("x_m")] - q[1]) * ca.cos(q[3]) + (p_end[model.index("y_m")] - q[2]) * ca.sin(q[3])
    clear_of_truck = ca.Function("clear_of_truck", [p_end, q], [behind + DUMP_CLEARANCE_M])
    # Eq. 125: the tip ends on the pile's surface, whose shape is among the model's parameters.
    x_end, p_model = ca.SX.sym("x_end", model.state_count), ca.SX.sym("p", len(model.parameter_names))
    shape = ca.vertsplit(p_model)[len(CYCLE_PARAMETER_NAMES) :]
    surface_m = profile.parametric_height_ca(x_end[model.index("tip_x_m")], shape)
    on_surface = ca.Function("tip_on_pile_surface", [x_end, p_model], [x_end[model.index("tip_z_m")] - surface_m])
    return StageSetting(
        model=model,
        limits=limits,
        common_states=common_states,
        transport_duration_s=interval_from_bound(scenario.bounds.transport_stage_duration_s),
        digging_duration_s=interval_from_bound(scenario.bounds.digging_stage_duration_s),
        transport_intervals=scenario.mesh.transport_intervals_per_stage,
        digging_intervals=scenario.mesh.digging_intervals_per_stage,
        # The pile's shape, fixed in these stages; a built problem takes it per solve (loading_cycle.cycle_problem).
        shape_values=dict(zip(profile.parameter_names(), profile.parameter_values(), strict=True)),
        clear_of_truck=EndConstraint("clear_of_truck", clear_of_truck, (GEAR, *DUMP_PARAMETERS), Holds.AT_MOST_ZERO),
        tip_on_surface=EndConstraint("tip_on_pile_surface", on_surface, model.parameter_names),
    )


def cycle_stages(model: ControlModel, scenario: CycleScenario, profile: PileProfile) -> list[Stage]:
    """The scenario's six stages, CYCLE_STAGES in order."""
    setting = stage_setting(model, scenario, profile)
    return [spec.stage(setting) for spec in CYCLE_STAGES]


def stage_named(stages: list[Stage], name: str) -> Stage:
    """The stage called ``name``."""
    return next(stage for stage in stages if stage.name == name)


def boundary_conditions(
    scenario: CycleScenario, where: CycleLayout
) -> tuple[dict[str, float], list[dict[str, EndValue]]]:
    """The start state (at the dump, the bucket empty) and each stage's end values, CYCLE_STAGES in order."""
    dump_heading = scenario.dump.heading_rad
    start = {
        "engine_speed_rad_s": scenario.start_engine_speed_rad_s,
        "final_drive_speed_rad_s": 0.0,
        "x_m": scenario.dump.x_m,
        "y_m": scenario.dump.y_m,
        "heading_rad": dump_heading,
        "steering_rad": 0.0,
        "lift_cylinder_m": scenario.dump.lift_cylinder_m,
        "lift_cylinder_speed_m_s": 0.0,
        "tip_x_m": 0.0,
        "tip_z_m": 0.0,
        "bucket_angle_rad": 0.0,
        "bucket_speed_m_s": 0.0,
        "bucket_rate_rad_s": 0.0,
        "fill_area_m2": 0.0,
    }
    pile_heading = nearest_equivalent_heading_rad(where.pile_heading_rad, dump_heading)
    scene = CycleScene(scenario, where, pile_heading, nearest_equivalent_heading_rad(dump_heading, pile_heading))
    return start, [spec.ends(scene) for spec in CYCLE_STAGES]


def cycle_parameters(scenario: CycleScenario) -> dict[str, float]:
    """Eq. 118: each term normalized by the human cycle's, as the problem's per-second and per-gram weights."""
    return {
        PAYLOAD: scenario.payload_kg,
        **time_fuel_weights(
            scenario.weights.time / scenario.human_reference.cycle_time_s,
            scenario.weights.fuel / scenario.human_reference.fuel_g,
        ),
    }
