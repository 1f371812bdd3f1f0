"""The combined short loading cycle (report sec. 2.2.3, eq. 92-173): six stages, one NLP.

Stages (the report's names), all over :func:`~worksite_engine.vehicle.loading_cycle_model.loading_cycle_model`:

1. ``transport_reverse_1``: from the dump pose, back out to a free stop (bucket lowering);
2. ``transport_forward_1``: drive to the approach pose facing the pile, bucket at carry height;
3. ``bucket_loading_1``: drive into the pile while digging, until the machine stops;
4. ``bucket_loading_2``: dig standing still until the bucket holds the payload and its tip is on
   the pile's surface (eq. 125);
5. ``transport_reverse_2``: back out of the pile to a free stop, lifting;
6. ``transport_forward_2``: drive to the dump pose with the bucket at dump height.

Only the conditions the report pins are pinned; the rest of each transition (speeds, engine
speed, where the machine stops, how deep it drives in) is left to the optimizer. The bound
tables of eq. 128-171 are garbled (both columns labelled max or min); how each was rebuilt is
in docs/model-decisions.md (#52-#58). The cost is eq. 118: time and fuel normalized by a human
cycle's, weighted 0.35 / 0.65 by default.

The same stage machinery (:class:`~worksite_engine.optimal_control.problem.MultiStageProblem`)
solves the digging phase alone (eq. 79-91): one stationary stage, minimum fuel, T <= 3 s.
"""

from __future__ import annotations

import dataclasses
import json
import math
import time
from collections.abc import Mapping
from dataclasses import dataclass, field
from functools import cache

import casadi as ca
import numpy as np

from api_schemas.cycle_scenario import CycleScenario
from worksite_engine.errors import ScenarioError
from worksite_engine.optimal_control.gears import CumulativeIterations, StageGears, solve_in_gears
from worksite_engine.optimal_control.problem import (
    EndValue,
    IterationListener,
    MultiStageProblem,
    RawSolve,
    SolverSettings,
    StageValues,
)
from worksite_engine.optimal_control.reachability import (
    Leg,
    MotionLimits,
    PlanarPose,
    check_reachable,
    min_turning_radius_m,
)
from worksite_engine.optimal_control.solution import STOPPED_STATUSES, CycleSolution, SolveRung
from worksite_engine.optimal_control.stage import Interval, Stage
from worksite_engine.optimal_control.transport import initial_guess as transport_guess
from worksite_engine.optimal_control.transport import (
    interval_from_bound,
    machine_limits,
    nearest_equivalent_heading_rad,
    position_bounds,
)
from worksite_engine.optimal_control.verification import judged_solution
from worksite_engine.soil.errors import SoilInputError
from worksite_engine.soil.materials import load_material
from worksite_engine.soil.pile_profiles import PileProfile, pile_profile_from_spec
from worksite_engine.soil.resistance import PileResistance, pile_resistance
from worksite_engine.vehicle.bucket_pose import rack_back_limit, tip_reach_polynomial
from worksite_engine.vehicle.control_models import ControlModel, min_lift_accel_m_s2
from worksite_engine.vehicle.loading_cycle_model import (
    CYCLE_PARAMETER_NAMES,
    PileSetting,
    loading_cycle_model,
    pile_parameter_values,
)
from worksite_engine.vehicle.params import MachineParams, load_machine

STAGE_NAMES = (
    "transport_reverse_1",
    "transport_forward_1",
    "bucket_loading_1",
    "bucket_loading_2",
    "transport_reverse_2",
    "transport_forward_2",
)
DIGGING_STAGES = ("bucket_loading_1", "bucket_loading_2")
# The bucket's cutting face at entry, for the FEE: 45 deg above the horizontal with the floor level
# (a GP bucket's back-wall-to-edge chord is 40-50 deg); see docs/model-decisions.md.
FEE_RAKE_ANGLE_RAD = math.pi / 4
# Lift-cylinder extension with the bucket at carry/dig height (the baseline's carry, 10 % of stroke).
CARRY_LIFT_CYLINDER_M = 0.09
# The machine meets the pile and drives into it at most this fast (#76): the FEE is quasi-static (it has
# no inertial term), and without a limit the plan rammed the pile at 2.2 m/s for 100 kN on the edge
# (measured before the rack-back stop was added).
DIGGING_MAX_SPEED_M_S = 1.0
# The guessed dig (_crowd_path) curls the bucket up to this pitch, or to the rack-back stop if that comes first.
CURL_PITCH_RAD = 1.3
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
# The control-increment penalty of the problem (see problem.py), for a cost of order one.
CYCLE_CONTROL_SMOOTHING = 1e-4
# Decision #78: each reversing stage ends at least this far behind the dump pose along the dump heading.
# At the dump the reference point stands 3 m short of the truck's centre line (the baseline's standoff),
# its bucket over the truck's side; unconstrained, the optimum backed straight into the dump pose from the
# pile through the truck, and left it driving forward into it. 2 m puts the bucket's edge (about 1.8 m ahead
# of the reference point) behind the truck's side before the loader turns (judgement; report sec. 2.2.3
# draws the V without distances).
DUMP_CLEARANCE_M = 2.0
# The guessed Vs' legs are at least this long, so the guess already backs clear of the truck.
GUESS_MIN_LEG_M = DUMP_CLEARANCE_M + 1.0
# The reversing stages' extra solve parameters: the dump pose, in the solve's frame.
DUMP_PARAMETERS = ("dump_x_m", "dump_y_m", "dump_heading_rad")
# The digging phase alone (eq. 86-91): report start engine speed, time limit, fill area.
DIGGING_START_ENGINE_SPEED_RAD_S = 95.0
DIGGING_MAX_TIME_S = 3.0
DIGGING_MIN_FILL_AREA_M2 = 1.0


@dataclass(frozen=True)
class CycleLayout:
    """Where the scene puts the machine: the pile frame, the approach pose, the fill area needed."""

    pile_x_m: float
    pile_y_m: float
    pile_heading_rad: float
    approach_x_m: float
    approach_y_m: float
    required_fill_area_m2: float


def _pile_profile(scenario: CycleScenario) -> PileProfile:
    try:
        return pile_profile_from_spec(scenario.pile.profile_spec())
    except SoilInputError as exc:
        raise ScenarioError(f"pile: {exc}") from exc


def pile_heights_m(scenario: CycleScenario, depths_m: np.ndarray) -> np.ndarray:
    """The scenario's pile surface height (m) at ``depths_m`` into the pile from its toe."""
    return np.asarray(_pile_profile(scenario).height_m(depths_m), dtype=float)


def pile_setting(scenario: CycleScenario, machine: MachineParams) -> PileSetting:
    try:
        resistance, bulk_density = _resistance(scenario.material, scenario.moisture, scenario.resistance, machine)
    except SoilInputError as exc:
        raise ScenarioError(str(exc)) from exc
    return PileSetting(_pile_profile(scenario), resistance, bulk_density)


@cache
def _resistance(material_id: str, moisture: str, model: str, machine: MachineParams) -> tuple[PileResistance, float]:
    """The pile's resistance and the material's bulk density, kg/m^3, memoized: the FEE fit costs about
    20 ms, which a warm re-solve of the same pile should not pay again."""
    material = load_material(material_id, moisture)
    resistance = pile_resistance(
        model, material=material, width_m=machine.geometry.bucket_width_m, rake_angle_rad=FEE_RAKE_ANGLE_RAD
    )
    return resistance, material.bulk_density_kg_m3


def layout(scenario: CycleScenario, machine: MachineParams, setting: PileSetting) -> CycleLayout:
    heading = scenario.pile.heading_rad
    reach = machine.geometry.bucket_reach_m
    area = scenario.payload_kg / (setting.bulk_density_kg_m3 * machine.geometry.bucket_width_m)
    return CycleLayout(
        pile_x_m=scenario.pile.x_m,
        pile_y_m=scenario.pile.y_m,
        pile_heading_rad=heading,
        approach_x_m=scenario.pile.x_m - reach * math.cos(heading),
        approach_y_m=scenario.pile.y_m - reach * math.sin(heading),
        required_fill_area_m2=area,
    )


def scenario_machine(scenario: CycleScenario) -> MachineParams:
    """The scenario's machine, on the scenario's ground (its rolling resistance, where it gives one)."""
    machine = load_machine(scenario.machine)
    if scenario.rolling_resistance is None:
        return machine
    ground = dataclasses.replace(machine.driveline, rolling_resistance_coefficient=scenario.rolling_resistance)
    return dataclasses.replace(machine, driveline=ground)


def check_cycle_scenario(scenario: CycleScenario) -> tuple[MachineParams, PileSetting, CycleLayout]:
    """Refuse, with a sentence, cycles that are impossible before any solve."""
    machine = scenario_machine(scenario)
    setting = pile_setting(scenario, machine)
    where = layout(scenario, machine, setting)
    rated = machine.mass.rated_payload_kg
    if scenario.payload_kg > rated:
        raise ScenarioError(
            f"payload {scenario.payload_kg:g} kg is more than the bucket of {machine.model_id} holds "
            f"({rated:g} kg rated); split the load or choose a larger machine"
        )
    if where.required_fill_area_m2 > MAX_FILL_AREA_M2:
        raise ScenarioError(
            f"payload {scenario.payload_kg:g} kg of {scenario.material} needs a cross-section of "
            f"{where.required_fill_area_m2:.2f} m^2 across the {machine.geometry.bucket_width_m:g} m bucket, more than "
            f"its {MAX_FILL_AREA_M2:g} m^2; lower the payload"
        )
    # The bucket must be able to cut the needed area out of the pile within its reach.
    reachable = _fill_area_within_m2(setting.profile, machine.geometry.bucket_reach_m)
    if reachable < where.required_fill_area_m2:
        raise ScenarioError(
            f"the pile's cross-section within the bucket's reach ({machine.geometry.bucket_reach_m:g} m into it) is "
            f"{reachable:.2f} m^2, less than the {where.required_fill_area_m2:.2f} m^2 the payload needs; "
            "the pile is too small for this payload"
        )
    x_bounds, y_bounds = site_bounds(scenario)
    for label, x, y in (
        ("dump", scenario.dump.x_m, scenario.dump.y_m),
        ("pile approach", where.approach_x_m, where.approach_y_m),
    ):
        if not (x_bounds[0] <= x <= x_bounds[1] and y_bounds[0] <= y <= y_bounds[1]):
            raise ScenarioError(
                f"the {label} point ({x:.1f}, {y:.1f}) m is outside the site bounds; widen bounds.x_m / bounds.y_m"
            )
    if math.hypot(scenario.dump.x_m - where.approach_x_m, scenario.dump.y_m - where.approach_y_m) < 2.0:
        raise ScenarioError("the dump pose is on top of the pile's approach; move the truck away from the pile")
    _check_transport_reach(scenario, machine, where, (x_bounds, y_bounds))
    return machine, setting, where


def _check_transport_reach(
    scenario: CycleScenario, machine: MachineParams, where: CycleLayout, box: tuple[Interval, Interval]
) -> None:
    """Both Vs of the cycle (dump to the pile's approach, approach to the dump) pass the reachability check."""
    longest_s = interval_from_bound(scenario.bounds.transport_stage_duration_s)[1]
    top_speed_m_s = FORWARD_FINAL_DRIVE_RAD_S[1] * machine.wheel_radius_per_final_drive_m
    reverse_speed_m_s = -REVERSE_FINAL_DRIVE_RAD_S[0] * machine.wheel_radius_per_final_drive_m
    limits = MotionLimits(
        min_turning_radius_m(machine.geometry.wheelbase_m, machine.steering.max_articulation_angle_rad),
        (Leg("reverse", longest_s, reverse_speed_m_s), Leg("forward", longest_s, top_speed_m_s)),
        *box,
    )
    dump = PlanarPose(scenario.dump.x_m, scenario.dump.y_m, scenario.dump.heading_rad)
    approach = PlanarPose(where.approach_x_m, where.approach_y_m, where.pile_heading_rad)
    check_reachable(dump, approach, limits, label="pile's approach pose")
    check_reachable(approach, dump, limits, label="dump pose")


def _fill_area_within_m2(profile: PileProfile, depth_m: float) -> float:
    x = np.linspace(0.0, depth_m, 400)
    heights = np.asarray(profile.height_m(x), dtype=float)
    return float(np.sum(0.5 * (heights[1:] + heights[:-1]) * np.diff(x)))


def site_bounds(scenario: CycleScenario) -> tuple[Interval, Interval]:
    """The position bounds: as given, or (null) POSITION_MARGIN_M around the pile and the dump."""
    points = ((scenario.pile.x_m, scenario.pile.y_m), (scenario.dump.x_m, scenario.dump.y_m))
    return position_bounds(scenario.bounds.x_m, scenario.bounds.y_m, points)


def cycle_stages(model: ControlModel, scenario: CycleScenario, profile: PileProfile) -> list[Stage]:
    machine = model.machine
    limits = {name: interval_from_bound(bound) for name, bound in machine_limits(machine).items()}
    x_bounds, y_bounds = site_bounds(scenario)
    # Controls a stage does not use are fixed at zero. States it does not move are left unbounded: their
    # zero derivative and continuity already fix them, and a bound as well would make the constraints
    # degenerate (IPOPT then regularizes every factorization, which made solves ~5x slower).
    frozen: Interval = (0.0, 0.0)
    transport_duration = interval_from_bound(scenario.bounds.transport_stage_duration_s)
    digging_duration = interval_from_bound(scenario.bounds.digging_stage_duration_s)
    n_transport = scenario.mesh.transport_intervals_per_stage
    n_digging = scenario.mesh.digging_intervals_per_stage
    stroke = machine.lift.lift_cylinder_stroke_m
    # The pile's shape, fixed in these stages; a built problem takes it per solve (see _cycle_problem).
    shape_values = dict(zip(profile.parameter_names(), profile.parameter_values(), strict=True))
    peak = float(np.max(profile.height_m(np.linspace(0.0, machine.geometry.bucket_reach_m, 200))))
    digging_states = {
        "tip_x_m": (0.0, machine.geometry.bucket_reach_m),
        "tip_z_m": (0.0, peak + 0.5),
        "bucket_angle_rad": BUCKET_ANGLE_RAD,
        "fill_area_m2": (0.0, MAX_FILL_AREA_M2),
    }
    common_states = {
        "engine_speed_rad_s": limits["engine_speed_rad_s"],
        "x_m": x_bounds,
        "y_m": y_bounds,
        "lift_cylinder_m": (0.0, stroke),
        **digging_states,
    }

    # Backing away from the truck (decision #78): the reversing stage beside the dump ends this far behind the
    # dump pose along its heading, so the loader leaves and meets the truck driving straight at it.
    # Its solve parameters are the gear ratio and then the dump pose (x, y, heading).
    p_end, q = ca.SX.sym("x_end", model.state_count), ca.SX.sym("solve", 1 + len(DUMP_PARAMETERS))
    behind = (p_end[model.index("x_m")] - q[1]) * ca.cos(q[3]) + (p_end[model.index("y_m")] - q[2]) * ca.sin(q[3])
    clear_of_truck = ca.Function("clear_of_truck", [p_end, q], [behind + DUMP_CLEARANCE_M])

    def transport(name: str, direction: float, lifting: bool, pinned: tuple[str, ...], payload: bool) -> Stage:
        parameters = {"gear_direction": direction, "lift_pumping": 1.0 if lifting else 0.0, **shape_values}
        parameters.update(digging=0.0, vehicle_moving=1.0, linkage_coupled=0.0)
        if not payload:
            parameters["payload_kg"] = 0.0
        return Stage(
            name=name,
            model=model,
            model_parameters=parameters,
            intervals=n_transport,
            duration_bounds_s=transport_duration,
            state_bounds={
                **common_states,
                "final_drive_speed_rad_s": REVERSE_FINAL_DRIVE_RAD_S if direction < 0 else FORWARD_FINAL_DRIVE_RAD_S,
                "steering_rad": limits["steering_rad"],  # the machine's stops (eq. 128-131's 40 deg, #65)
                "lift_cylinder_speed_m_s": (0.0, 5.0) if lifting else (-5.0, 0.0),
            },
            control_bounds={
                "fuel_injection_mg_per_cycle": limits["fuel_injection_mg_per_cycle"],
                "brake_torque_n_m": limits["brake_torque_n_m"],
                "steering_rate_rad_s": STEERING_RATE_RAD_S,
                "lift_cylinder_accel_m_s2": (max(LIFT_ACCEL_M_S2[0], min_lift_accel_m_s2(machine)), LIFT_ACCEL_M_S2[1])
                if lifting
                else LIFT_ACCEL_M_S2,
                "bucket_accel_m_s2": frozen,
                "bucket_angular_accel_rad_s2": frozen,
            },
            end_pinned_states=pinned,
            solve_parameters=("gear_ratio", *DUMP_PARAMETERS) if direction < 0 else ("gear_ratio",),
            end_inequality=clear_of_truck if direction < 0 else None,
        )

    # Eq. 125: the tip ends on the pile's surface, whose shape is among the model's parameters.
    x_end, p_model = ca.SX.sym("x_end", model.state_count), ca.SX.sym("p", len(model.parameter_names))
    shape = ca.vertsplit(p_model)[len(CYCLE_PARAMETER_NAMES) :]
    surface_m = profile.parametric_height_ca(x_end[model.index("tip_x_m")], shape)
    on_surface = ca.Function("tip_on_pile_surface", [x_end, p_model], [x_end[model.index("tip_z_m")] - surface_m])

    def digging(name: str, moving: bool, pinned: tuple[str, ...], end: ca.Function | None) -> Stage:
        return Stage(
            name=name,
            model=model,
            model_parameters={
                # Standing, the loader declutches (transmission cut-off on the brake, standard on wheel
                # loaders): the engine's power goes to the bucket rather than a stalled converter.
                "gear_direction": 1.0 if moving else 0.0,
                "lift_pumping": 0.0,
                "digging": 1.0,
                "vehicle_moving": 1.0 if moving else 0.0,
                "linkage_coupled": 1.0,  # the tip follows the linkage (#76)
                "payload_kg": 0.0,
                **shape_values,
                # In neutral no gear is engaged and the ratio has no effect; moving, the gear is chosen per solve.
                **({} if moving else {"gear_ratio": machine.driveline.turbine_to_final_drive_ratio}),
            },
            intervals=n_digging,
            duration_bounds_s=digging_duration,
            state_bounds={
                **common_states,
                "final_drive_speed_rad_s": (0.0, DIGGING_MAX_SPEED_M_S / machine.wheel_radius_per_final_drive_m),
                "bucket_speed_m_s": BUCKET_SPEED_M_S,
                "bucket_rate_rad_s": BUCKET_RATE_RAD_S,
            },
            control_bounds={
                "fuel_injection_mg_per_cycle": limits["fuel_injection_mg_per_cycle"],
                "brake_torque_n_m": limits["brake_torque_n_m"],
                "steering_rate_rad_s": frozen,
                "lift_cylinder_accel_m_s2": frozen,
                "bucket_accel_m_s2": BUCKET_ACCEL_M_S2,
                "bucket_angular_accel_rad_s2": BUCKET_ANGULAR_ACCEL_RAD_S2,
            },
            end_pinned_states=pinned,
            end_constraint=end,
            solve_parameters=("gear_ratio",) if moving else (),
        )

    approach = ("x_m", "y_m", "heading_rad", "steering_rad", "lift_cylinder_m", "lift_cylinder_speed_m_s")
    dump = ("final_drive_speed_rad_s", "x_m", "y_m", "heading_rad", "lift_cylinder_m", "lift_cylinder_speed_m_s")
    return [
        transport(STAGE_NAMES[0], -1.0, False, ("final_drive_speed_rad_s",), payload=False),
        transport(STAGE_NAMES[1], 1.0, False, approach, payload=False),
        digging(STAGE_NAMES[2], True, ("final_drive_speed_rad_s",), None),
        digging(STAGE_NAMES[3], False, ("bucket_speed_m_s", "bucket_rate_rad_s", "fill_area_m2"), on_surface),
        transport(STAGE_NAMES[4], -1.0, True, ("final_drive_speed_rad_s",), payload=True),
        transport(STAGE_NAMES[5], 1.0, True, dump, payload=True),
    ]


def problem_structure_key(scenario: CycleScenario) -> str:
    """What fixes the NLP's structure: machine, material, resistance, mesh, solver, and the pile's structure
    (its kind, and a polyline's point count; never its numbers).

    Poses, payload, weights, bounds and the pile's shape enter as bounds and parameters, so moving the pile,
    adding payload or digging another face of the same structure re-solves the same built problem.
    """
    fixed = scenario.model_dump(
        mode="json", include={"machine", "material", "moisture", "resistance", "rolling_resistance", "mesh", "solver"}
    )
    fixed["pile_structure"] = _pile_profile(scenario).structure_key()
    return json.dumps(fixed, sort_keys=True)


@dataclass(frozen=True)
class BuiltCycleProblem:
    """One built six-stage NLP and its model, shared by every scenario of its structure in this process."""

    problem: MultiStageProblem
    model: ControlModel
    _phases: dict[tuple[int, int], MultiStageProblem] = field(default_factory=dict)

    def phase(self, first: int, last: int) -> MultiStageProblem:
        """Stages ``first:last`` as a problem of their own (the same stages and settings), built on first use."""
        if (first, last) not in self._phases:
            self._phases[first, last] = MultiStageProblem(
                self.problem.stages[first:last],
                self.problem.collocation_degree,
                self.problem.settings,
                shared_parameters=self.problem.shared_parameters,
            )
        return self._phases[first, last]


# Built problems of this process, by problem_structure_key (the first scenario of a structure builds it).
_BUILT: dict[str, BuiltCycleProblem] = {}
# How many problems this process has built, for tests that assert piles share one.
build_count = 0


def cycle_problem(scenario: CycleScenario) -> tuple[BuiltCycleProblem, bool]:
    """The built NLP for ``scenario``'s structure, and whether this call built it."""
    global build_count
    key = problem_structure_key(scenario)
    known = _BUILT.get(key)
    if known is not None:
        return known, False
    machine = scenario_machine(scenario)
    setting = pile_setting(scenario, machine)
    model = loading_cycle_model(machine, setting)
    settings = SolverSettings(
        max_iterations=scenario.solver.max_iterations,
        tolerance=scenario.solver.tolerance,
        max_wall_time_s=scenario.solver.max_wall_time_s,
        control_smoothing=CYCLE_CONTROL_SMOOTHING,
        # Monotone (decision #79): with the truck clearance (#78) the adaptive update circled a degenerate
        # optimum for 500 iterations on the report's own scene; over 9 geometries monotone took 39 s in all
        # and never failed, adaptive 121 s with two failed starts.
        mu_strategy="monotone",
    )
    # The stages of this scenario with the pile's shape left to each solve: what the built problem holds
    # is the structure alone, which is what lets every face of a site share it.
    shape = setting.profile.parameter_names()
    stages = [stage.supplying(shape) for stage in cycle_stages(model, scenario, setting.profile)]
    problem = MultiStageProblem(stages, scenario.mesh.collocation_degree, settings, shared_parameters=shape)
    built = BuiltCycleProblem(problem, model)
    _BUILT[key] = built
    build_count += 1
    return built, True


def build_cycle_problem(scenario: CycleScenario) -> MultiStageProblem:
    """The built NLP that solving ``scenario`` will use, built now if this process has not built it yet."""
    return cycle_problem(scenario)[0].problem


# The cycle's phases as stage ranges: transport after dumping, bucket loading, transport with lifting.
PHASES: tuple[tuple[int, int], ...] = ((0, 2), (2, 4), (4, 6))


def solved_phases(
    built: BuiltCycleProblem,
    stages: list[Stage],
    start: dict[str, float],
    ends: list[dict[str, EndValue]],
    guess: list[StageValues],
    parameters: dict[str, float],
    gears: StageGears,
    listener: IterationListener | None = None,
) -> tuple[list[StageValues], RawSolve | None]:
    """Each phase solved on its own, from where the previous one ended, starting from ``guess``: the
    starting point the report uses for the combined problem (sec. 2.2.3). A phase that does not
    converge still hands on its last iterate; only the combined solve is judged. A phase that was
    stopped (cancelled, or by the wall-clock safety net) ends the walk: it is handed back second, and
    the phases after it keep ``guess``, since a start built on it would depend on the machine's load."""
    names = stages[0].model.state_names
    values: list[StageValues] = []
    state = dict(start)
    for first, last in PHASES:
        raw = built.phase(first, last).solve(
            state,
            ends[first:last],
            parameters,
            guess[first:last],
            on_iteration=listener,
            bounds_from=stages[first:last],
            stage_parameters=gears[first:last],
        )
        values += raw.stages
        if raw.return_status in STOPPED_STATUSES:
            return values + list(guess[last:]), raw
        state = dict(zip(names, (float(v) for v in raw.stages[-1].states[-1]), strict=True))
    return values, None


def boundary_conditions(
    scenario: CycleScenario, where: CycleLayout
) -> tuple[dict[str, float], list[dict[str, EndValue]]]:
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
    ends: list[dict[str, EndValue]] = [
        {"final_drive_speed_rad_s": 0.0},
        {
            "x_m": where.approach_x_m,
            "y_m": where.approach_y_m,
            "heading_rad": pile_heading,
            "steering_rad": 0.0,
            "lift_cylinder_m": CARRY_LIFT_CYLINDER_M,
            "lift_cylinder_speed_m_s": 0.0,
        },
        {"final_drive_speed_rad_s": 0.0},
        {
            "bucket_speed_m_s": 0.0,
            "bucket_rate_rad_s": 0.0,
            "fill_area_m2": (where.required_fill_area_m2, MAX_FILL_AREA_M2),
        },
        {"final_drive_speed_rad_s": 0.0},
        {
            "final_drive_speed_rad_s": 0.0,
            "x_m": scenario.dump.x_m,
            "y_m": scenario.dump.y_m,
            "heading_rad": nearest_equivalent_heading_rad(dump_heading, pile_heading),
            "lift_cylinder_m": scenario.dump.lift_cylinder_m,
            "lift_cylinder_speed_m_s": 0.0,
        },
    ]
    return start, ends


def _cut_area_m2(profile: PileProfile, x_m: np.ndarray, z_m: np.ndarray) -> np.ndarray:
    """Cumulative cross-section a tip path cuts below the pile's surface (trapezoids of max(h - z, 0) over x)."""
    depth = np.maximum(np.asarray(profile.height_m(x_m), dtype=float) - z_m, 0.0)
    return np.concatenate([[0.0], np.cumsum(0.5 * (depth[1:] + depth[:-1]) * np.diff(x_m))])


def _digging_path(
    profile: PileProfile, required_area_m2: float, reach_m: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The digging phase alone's guessed tip path (x, z, fill area on 2 * 200 points), in the report's
    kinematics, ending on the surface with ~10 % spare fill."""
    tau = np.linspace(0.0, 1.0, 401)

    def path(end_x: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        x = end_x * tau
        z = float(profile.height_m(end_x)) * tau**3
        return x, z, _cut_area_m2(profile, x, z)

    low, high = 0.05, reach_m
    for _ in range(40):
        mid = 0.5 * (low + high)
        if path(mid)[2][-1] < 1.1 * required_area_m2:
            low = mid
        else:
            high = mid
    return path(high)


def _crowd_path(
    machine: MachineParams, profile: PileProfile, required_area_m2: float
) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray]]:
    """A guessed dig for the linkage-coupled stages: (driving in, standing), each with the tip's x, z,
    pitch and fill and the machine's travel. Driving in, the bucket lies flat on the ground until its
    edge has cut ~10 % more than the payload's cross-section; standing, it curls up to the surface
    within the rack-back stop. The tip is where the linkage puts it: travel + reach(z, p) - reach(0, 0).
    (Riding the edge a fixed depth below the surface instead climbed steep piles past the reach fit's
    2 m and left a 3.7 t silty-sand cycle unsolved in 500 iterations.)"""
    reach, stop = tip_reach_polynomial(machine), rack_back_limit(machine)
    start_reach = float(reach(0.0, 0.0))
    x = np.linspace(0.0, machine.geometry.bucket_reach_m, 801)
    cut = _cut_area_m2(profile, x, np.zeros_like(x))
    end = max(int(np.searchsorted(cut, 1.1 * required_area_m2)), 10)
    flat = np.zeros(end + 1)
    driving = {"x_m": x[: end + 1], "z_m": flat, "angle_rad": flat, "fill_m2": cut[: end + 1], "moved_m": x[: end + 1]}
    moved = np.full(50, x[end])
    end_z = 0.0
    for _ in range(20):  # where the curled tip meets the surface
        end_pitch = min(CURL_PITCH_RAD, 0.9 * float(stop(end_z)))
        end_z = float(profile.height_m(moved[-1] + float(reach(end_z, end_pitch)) - start_reach))
    z = np.linspace(0.0, end_z, 50)
    pitch = np.maximum.accumulate(np.clip(np.minimum(np.linspace(0.0, CURL_PITCH_RAD, 50), 0.9 * stop(z)), 0.0, None))
    x_curl = moved + reach(z, pitch) - start_reach
    standing = {
        "x_m": x_curl,
        "z_m": z,
        "angle_rad": pitch,
        "fill_m2": float(cut[end]) + _cut_area_m2(profile, x_curl, z),
        "moved_m": moved,
    }
    return driving, standing


def initial_guess(
    stages: list[Stage],
    start: dict[str, float],
    ends: list[dict[str, EndValue]],
    where: CycleLayout,
    profile: PileProfile,
) -> list[StageValues]:
    """A geometric cycle: a V from the dump to the approach, a digging path into the pile, a V back."""
    model = stages[0].model
    machine = model.machine
    approach = {
        **start,
        **{k: float(v) for k, v in ends[1].items() if not isinstance(v, tuple)},
        "lift_cylinder_m": CARRY_LIFT_CYLINDER_M,
    }
    out = transport_guess(stages[:2], start, approach, min_leg_m=GUESS_MIN_LEG_M)
    heading = float(approach["heading_rad"])
    meters_per_rad = machine.wheel_radius_per_final_drive_m
    index = {name: i for i, name in enumerate(model.state_names)}
    path = _crowd_path(machine, profile, where.required_fill_area_m2)
    durations = (1.5, 3.0)  # driving in, standing: the converged digs drive in briefly and lift out longer
    for k, (stage, duration) in enumerate(zip(stages[2:4], durations, strict=True)):
        n = stage.intervals
        tau = np.linspace(0.0, 1.0, n + 1)
        part = {name: np.interp(tau, np.linspace(0.0, 1.0, len(values)), values) for name, values in path[k].items()}
        moved = part["moved_m"]
        speed = np.gradient(moved, tau * duration) if k == 0 else np.zeros(n + 1)
        speed[[0, -1]] = 0.0
        states = np.zeros((n + 1, model.state_count))
        rate = np.gradient(part["angle_rad"], tau * duration)
        columns = {
            "engine_speed_rad_s": np.full(n + 1, 150.0),
            "final_drive_speed_rad_s": speed / meters_per_rad,
            "x_m": approach["x_m"] + moved * math.cos(heading),
            "y_m": approach["y_m"] + moved * math.sin(heading),
            "heading_rad": np.full(n + 1, heading),
            "lift_cylinder_m": np.full(n + 1, CARRY_LIFT_CYLINDER_M),
            "tip_x_m": part["x_m"],
            "tip_z_m": part["z_m"],
            "bucket_angle_rad": part["angle_rad"],
            "bucket_speed_m_s": np.full(n + 1, 0.1),
            "bucket_rate_rad_s": rate,
            "fill_area_m2": part["fill_m2"],
        }
        if k == 1:
            columns["bucket_speed_m_s"][-1] = 0.0
            columns["bucket_rate_rad_s"][-1] = 0.0
        for name, values in columns.items():
            states[:, index[name]] = values
        controls = np.zeros((n, model.control_count))
        controls[:, model.control_names.index("fuel_injection_mg_per_cycle")] = 60.0
        out.append(StageValues(states=states, controls=controls, duration_s=duration))
    dug = out[-1].states[-1]
    leave = {name: float(dug[i]) for name, i in index.items()}
    leave.update(final_drive_speed_rad_s=0.0, engine_speed_rad_s=120.0)
    dump = {**leave, **{k: float(v) for k, v in ends[5].items() if not isinstance(v, tuple)}}
    back = transport_guess(stages[4:], leave, dump, min_leg_m=GUESS_MIN_LEG_M)
    for values in back:
        for name in ("tip_x_m", "tip_z_m", "bucket_angle_rad", "fill_area_m2"):
            values.states[:, index[name]] = leave[name]
    return out + back


def cycle_parameters(scenario: CycleScenario) -> dict[str, float]:
    """Eq. 118: each term normalized by the human cycle's, as the problem's per-second and per-gram weights."""
    return {
        "payload_kg": scenario.payload_kg,
        "weight_time": scenario.weights.time / scenario.human_reference.cycle_time_s,
        "weight_fuel": scenario.weights.fuel / scenario.human_reference.fuel_g,
    }


def solve_cycle_in_frame(
    scenario: CycleScenario,
    warm_start: CycleSolution | None = None,
    on_iteration: IterationListener | None = None,
    fall_back: bool = True,
    seed: CycleSolution | None = None,
) -> CycleSolution:
    """Build (or reuse) the six-stage problem for ``scenario``, solve it, judge it and verify it: the
    direct starts of the solve ladder (:func:`~worksite_engine.optimal_control.cycle_ladder.solve_cycle`,
    which callers use), in whatever frame ``scenario`` is written. ``warm_start`` is trusted with its
    multipliers; ``seed``, a solved neighbour (another face or dump), gives only its point, as a primal
    start tried before the geometric guess. With ``fall_back`` False a failed warm start is only restarted
    monotone from its own iterate, never cold (a continuation step, which the ladder halves instead)."""
    started = time.perf_counter()
    _machine, setting, where = check_cycle_scenario(scenario)
    built, built_now = cycle_problem(scenario)
    problem, model = built.problem, built.model
    construction_time_s = problem.construction_time_s if built_now else 0.0
    stages = cycle_stages(model, scenario, setting.profile)
    start, ends = boundary_conditions(scenario, where)
    guesses: list[list[StageValues]] = []

    def guess() -> list[StageValues]:
        """The geometric guess, made on first use (a warm re-solve that succeeds needs none)."""
        if not guesses:
            guesses.append(initial_guess(stages, start, ends, where, setting.profile))
        return guesses[0]

    listener = CumulativeIterations(on_iteration) if on_iteration is not None else None

    parameters = {**cycle_parameters(scenario), **pile_parameter_values(setting)}
    dump = dict(zip(DUMP_PARAMETERS, (scenario.dump.x_m, scenario.dump.y_m, scenario.dump.heading_rad), strict=True))

    def with_dump(gears: StageGears) -> StageGears:
        """The gears with the dump pose added for the stages that keep clear of the truck."""
        return [
            {**g, **dump} if DUMP_PARAMETERS[0] in s.solve_parameters else g for s, g in zip(stages, gears, strict=True)
        ]

    def run(
        gears: StageGears, initial: list[StageValues], previous: RawSolve | None, rescue: bool = False
    ) -> CycleSolution:
        raw = problem.solve(
            start,
            ends,
            parameters,
            initial,
            warm_start=previous,
            on_iteration=listener,
            bounds_from=stages,
            stage_parameters=with_dump(gears),
            rescue=rescue,
        )
        return judged_solution(stages, raw, scenario.payload_kg, construction_time_s, started, restart_each_stage=True)

    def restarted(gears: StageGears, failed: CycleSolution) -> CycleSolution:
        """A warm restart from ``failed``'s last iterate with the monotone barrier update (decision #79)."""
        rescued = run(gears, [], failed.raw, rescue=True)
        rescued.rung = SolveRung.MONOTONE_RESTART
        if rescued.verified:
            rescued.message = f"{rescued.message} on a monotone restart from its last iterate ({failed.message})"
        else:
            rescued.message = f"{failed.message}; a monotone restart: {rescued.message}"
        return rescued

    def solve_with(gears: StageGears, warm: CycleSolution | None) -> CycleSolution:
        """From ``warm`` if given, restarting monotone from where it got to if that fails, and no more when
        ``fall_back`` is False; else cold from the geometric guess, restarting monotone from its iterate,
        then from the separately solved phases (or from those phases at once, with
        ``initial_guess: "solved_phases"``)."""
        if warm is not None and warm.ok:
            warmed = run(gears, [], warm.raw)
            warmed.rung = SolveRung.WARM_START
            if warmed.verified or warmed.stopped:
                return warmed
            if not fall_back:  # a continuation step, which the ladder halves if this fails too
                return restarted(gears, warmed)
        neighbour = problem.primal_from(seed.raw) if seed is not None and seed.verified else None
        if neighbour is not None:
            seeded = run(gears, [], neighbour)
            seeded.rung = SolveRung.NEIGHBOUR
            if seeded.verified or seeded.stopped:
                return seeded
        first = run(gears, guess(), None) if scenario.initial_guess == "geometric" else None
        if first is not None:
            first.rung = SolveRung.GEOMETRIC_GUESS
        if first is not None and (first.verified or first.stopped):
            return first
        if first is not None and not first.ok:  # it may be circling a degenerate optimum
            rescued = restarted(gears, first)
            if rescued.verified or rescued.stopped:
                return rescued
        phases, halted = solved_phases(built, stages, start, ends, guess(), parameters, with_dump(gears), listener)
        if halted is not None:  # not judged as the cycle's own solve: it says why the phase was stopped
            stop = dataclasses.replace(
                problem.primal_start(start, ends, phases, stages),
                return_status=halted.return_status,
                message=f"a separately solved phase was stopped: {halted.message}",
            )
            return judged_solution(stages, stop, scenario.payload_kg, construction_time_s, started)
        second = run(gears, phases, problem.primal_start(start, ends, phases, stages))
        second.rung = SolveRung.SOLVED_PHASES
        if first is not None and second.ok:
            second.message = (
                f"{second.message} after restarting from the separately solved phases "
                f"(from the geometric guess {first.message})"
            )
        elif first is not None:
            second.message = f"{first.message}; restarted from the separately solved phases: {second.message}"
        return second

    return solve_in_gears(
        scenario.gear_selection, model.machine, stages, solve_with, scenario.payload_kg, warm_start, started
    )


@dataclass(frozen=True)
class DiggingResult:
    """The digging phase alone (eq. 79-91): the solution and the constraints it was held to."""

    solution: CycleSolution
    fill_area_m2: float
    surface_residual_m: float
    required_fill_area_m2: float
    max_time_s: float


def solve_digging(
    machine_id: str = "reference-midsize",
    material_id: str = "gravel",
    resistance: str = "constant_15kN",
    pile: Mapping[str, object] | None = None,
    intervals: int = 30,
) -> DiggingResult:
    """The report's stationary digging problem on the cycle's machinery: one bucket-loading stage.

    Minimum fuel (eq. 79), the vehicle held still, the bucket starting at the pile's toe pitched
    45 deg up (eq. 86: alpha = 0.75 pi), ending at rest (eq. 87) on the pile's surface with at
    least 1 m^2 of cross-section cut, within 3 s; the report's constant 15 kN resistance by default.
    Bounds from eq. 88-91 in this model's convention (docs/model-decisions.md).
    """
    spec: dict[str, object] = {"profile": "parabola", "x_m": 0.0, "y_m": 0.0, "heading_rad": 0.0}
    spec.update(pile or {})
    scenario = CycleScenario.model_validate(
        {
            "kind": "cycle",
            "machine": machine_id,
            "payload_kg": 1.0,
            "material": material_id,
            "resistance": resistance,
            "pile": spec,
            "dump": {"x_m": 10.0, "y_m": 0.0, "heading_rad": 0.0},
        }
    )
    machine = load_machine(machine_id)
    setting = pile_setting(scenario, machine)
    model = loading_cycle_model(machine, setting)
    bucket_loading = cycle_stages(model, scenario, setting.profile)[3]
    limits = {name: interval_from_bound(bound) for name, bound in machine_limits(machine).items()}
    stage = Stage(
        name="digging",
        model=model,
        model_parameters={**bucket_loading.model_parameters, "linkage_coupled": 0.0},
        intervals=intervals,
        duration_bounds_s=(0.2, DIGGING_MAX_TIME_S),
        state_bounds={
            **bucket_loading.state_bounds,
            "engine_speed_rad_s": limits["engine_speed_rad_s"],
            "bucket_speed_m_s": (0.0, 2.0),  # eq. 88-89: v_L in [0, 2]
            "bucket_rate_rad_s": (-5.0, 5.0),  # eq. 88-89: |omega_t| <= 5
        },
        control_bounds={
            **bucket_loading.control_bounds,
            "bucket_accel_m_s2": (-2.0, 2.0),  # eq. 90-91
            "bucket_angular_accel_rad_s2": (-5.0, 5.0),
        },
        end_pinned_states=bucket_loading.end_pinned_states,
        end_constraint=bucket_loading.end_constraint,
    )
    settings = SolverSettings(control_smoothing=CYCLE_CONTROL_SMOOTHING)
    started = time.perf_counter()
    problem = MultiStageProblem([stage], 3, settings)
    start = {name: 0.0 for name in model.state_names}
    start.update(engine_speed_rad_s=DIGGING_START_ENGINE_SPEED_RAD_S, bucket_angle_rad=math.pi / 4)
    ends: list[dict[str, EndValue]] = [
        {
            "bucket_speed_m_s": 0.0,
            "bucket_rate_rad_s": 0.0,
            "fill_area_m2": (DIGGING_MIN_FILL_AREA_M2, MAX_FILL_AREA_M2),
        }
    ]
    tip_x, tip_z, area = _digging_path(setting.profile, DIGGING_MIN_FILL_AREA_M2, machine.geometry.bucket_reach_m)
    picks = np.linspace(0, 400, intervals + 1).round().astype(int)
    states = np.zeros((intervals + 1, model.state_count))
    guess_columns = {
        "engine_speed_rad_s": np.full(intervals + 1, 150.0),
        "tip_x_m": tip_x[picks],
        "tip_z_m": tip_z[picks],
        "bucket_angle_rad": math.pi / 4 + 0.8 * (picks / 400.0),
        "bucket_speed_m_s": np.full(intervals + 1, 0.5),
        "bucket_rate_rad_s": np.full(intervals + 1, 0.3),
        "fill_area_m2": area[picks],
    }
    for name, values in guess_columns.items():
        states[:, model.index(name)] = values
    controls = np.zeros((intervals, model.control_count))
    controls[:, model.control_names.index("fuel_injection_mg_per_cycle")] = 60.0
    guess = [StageValues(states=states, controls=controls, duration_s=2.5)]
    parameters = {"payload_kg": 0.0, "weight_time": 0.0, "weight_fuel": 1.0}  # eq. 79: fuel alone
    raw = problem.solve(start, ends, parameters, guess)
    solution = judged_solution([stage], raw, 0.0, problem.construction_time_s, started)
    last = raw.stages[0].states[-1]
    residual = float(setting.profile.surface_residual_m(last[model.index("tip_x_m")], last[model.index("tip_z_m")]))
    return DiggingResult(
        solution=solution,
        fill_area_m2=float(last[model.index("fill_area_m2")]),
        surface_residual_m=residual,
        required_fill_area_m2=DIGGING_MIN_FILL_AREA_M2,
        max_time_s=DIGGING_MAX_TIME_S,
    )
