"""The V-shape transport phase (report sec. 2.2.1, eq. 49-64) as a two-stage problem.

Stage ``reverse``: from the pile, in reverse gear, to a midpoint the optimizer
chooses, ending stopped (final-drive speed 0). Stage ``forward``: in forward
gear to the dump pose, ending stopped with the bucket at rest. Each stage has
its own free duration.

The position bounds default (``null``) to POSITION_MARGIN_M around the start
and end poses, as the loading cycle's do around the pile and the dump, so a
scenario can be written in site coordinates. A problem is built once per
structure (machine, mesh, solver settings, lift direction) and every solve
passes its scenario's bounds, so moving the poses, and with them the default
bounds, re-solves the same built problem.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from functools import cache

from api_schemas.scenario import Bound, TransportBounds, TransportScenario
from worksite_engine.errors import ScenarioError
from worksite_engine.optimal_control.gears import CumulativeIterations, StageGears, solve_in_gears
from worksite_engine.optimal_control.problem import IterationListener, MultiStageProblem, RawSolve, SolverSettings
from worksite_engine.optimal_control.reachability import PlanarPose, check_reachable, stage_motion_limits
from worksite_engine.optimal_control.scenario_bounds import (
    interval_from_bound,
    machine_limits,
    nearest_equivalent_heading_rad,
    position_bounds,
)
from worksite_engine.optimal_control.solution import CycleSolution
from worksite_engine.optimal_control.stage import Interval, Stage
from worksite_engine.optimal_control.time_fuel import PAYLOAD, PROBLEM_PARAMETERS, time_and_fuel, time_fuel_weights
from worksite_engine.optimal_control.transport_guess import v_stage_guess
from worksite_engine.optimal_control.verification import judged_solution
from worksite_engine.vehicle.control_models import (
    ControlModel,
    Gear,
    Lift,
    TransportMode,
    min_lift_accel_m_s2,
    transport_model,
)
from worksite_engine.vehicle.params import MachineParams, load_machine

REVERSE, FORWARD = "reverse", "forward"
# A loader carrying more than this multiple of its rated payload is refused as a tipping risk.
MAX_PAYLOAD_OVER_RATED = 1.5


def pose_points_m(scenario: TransportScenario) -> tuple[tuple[float, float], ...]:
    """The start and end positions (x, y), in m, that a null position bound is drawn around."""
    return (scenario.start.x_m, scenario.start.y_m), (scenario.end.x_m, scenario.end.y_m)


def transport_stages(
    model: ControlModel,
    bounds: TransportBounds,
    intervals: int,
    lift: str = "raise",
    points_m: Sequence[tuple[float, float]] = (),
) -> list[Stage]:
    """The reverse and forward stages with ``bounds``; a null position bound is POSITION_MARGIN_M
    around ``points_m`` (the scenario's poses: :func:`scenario_stages`), or unbounded without them."""
    machine = model.machine
    defaults = {**machine_limits(machine), "lift_cylinder_speed_m_s": (0.0, 5.0) if lift == "raise" else (-5.0, 0.0)}
    lift_mode = Lift.RAISING if lift == "raise" else Lift.UNPUMPED

    def bound(name: str) -> Interval:
        value = getattr(bounds, name)
        return interval_from_bound(defaults[name] if value is None else value)

    x_bounds, y_bounds = position_bounds(bounds.x_m, bounds.y_m, points_m)
    shared_states = {
        "engine_speed_rad_s": bound("engine_speed_rad_s"),
        "x_m": x_bounds,
        "y_m": y_bounds,
        "steering_rad": bound("steering_rad"),
        "lift_cylinder_m": (0.0, machine.lift.lift_cylinder_stroke_m),
        "lift_cylinder_speed_m_s": bound("lift_cylinder_speed_m_s"),
    }
    controls = {
        name: bound(name) if name in defaults else interval_from_bound(getattr(bounds, name))
        for name in model.control_names
    }
    low, high = controls["lift_cylinder_accel_m_s2"]
    controls["lift_cylinder_accel_m_s2"] = (max(low, min_lift_accel_m_s2(machine)), high)
    duration = interval_from_bound(bounds.stage_duration_s)

    def stage(name: str, gear: Gear, final_drive: Bound, pinned: tuple[str, ...]) -> Stage:
        return Stage(
            name=name,
            model=model,
            model_parameters=TransportMode(gear, lift_mode).model_parameters(),
            intervals=intervals,
            duration_bounds_s=duration,
            state_bounds={**shared_states, "final_drive_speed_rad_s": interval_from_bound(final_drive)},
            control_bounds=controls,
            end_pinned_states=pinned,
            solve_parameters=("gear_ratio",),
            costs=time_and_fuel(model),
        )

    return [
        stage(REVERSE, Gear.REVERSE, bounds.reverse_final_drive_speed_rad_s, ("final_drive_speed_rad_s",)),
        stage(
            FORWARD,
            Gear.FORWARD,
            bounds.forward_final_drive_speed_rad_s,
            ("final_drive_speed_rad_s", "x_m", "y_m", "heading_rad", "lift_cylinder_m", "lift_cylinder_speed_m_s"),
        ),
    ]


@cache
def machine_transport_model(machine_id: str) -> ControlModel:
    """The transport model of a bundled machine, memoized per process (the built problems share it)."""
    return transport_model(load_machine(machine_id))


def scenario_stages(model: ControlModel, scenario: TransportScenario) -> list[Stage]:
    """The scenario's two stages, with its bounds; null position bounds drawn around its poses."""
    return transport_stages(
        model, scenario.bounds, scenario.mesh.intervals_per_stage, scenario.lift, pose_points_m(scenario)
    )


@cache
def transport_problem(
    machine_id: str,
    intervals: int,
    collocation_degree: int,
    settings: SolverSettings,
    lift: str = "raise",
) -> MultiStageProblem:
    """A built transport NLP, memoized per process: re-solves with new poses and bounds reuse it.

    Bounds are no part of its structure: it is built with the default bounds and
    unbounded positions, and every solve passes its scenario's stages as
    ``bounds_from`` (:func:`solve_transport`).

    A built problem holds IPOPT solver objects, which are not safe to call from
    two threads at once; run concurrent solves in separate processes.
    """
    model = machine_transport_model(machine_id)
    stages = transport_stages(model, TransportBounds(), intervals, lift)
    return MultiStageProblem(stages, collocation_degree, settings, shared_parameters=PROBLEM_PARAMETERS)


def solver_settings(scenario: TransportScenario) -> SolverSettings:
    """The IPOPT settings the scenario asks for (part of the built problem's structure)."""
    return SolverSettings(
        max_iterations=scenario.solver.max_iterations,
        tolerance=scenario.solver.tolerance,
        max_wall_time_s=scenario.solver.max_wall_time_s,
    )


def build_transport_problem(scenario: TransportScenario) -> MultiStageProblem:
    """The built (memoized) problem that solving ``scenario`` uses: its machine, mesh, solver and lift.

    Any scenario of the same structure, whatever its poses and bounds, shares it.
    """
    return transport_problem(
        scenario.machine,
        scenario.mesh.intervals_per_stage,
        scenario.mesh.collocation_degree,
        solver_settings(scenario),
        scenario.lift,
    )


def boundary_conditions(scenario: TransportScenario) -> tuple[dict[str, float], list[dict[str, float]]]:
    start = {
        "engine_speed_rad_s": scenario.start.engine_speed_rad_s,
        "final_drive_speed_rad_s": 0.0,
        "x_m": scenario.start.x_m,
        "y_m": scenario.start.y_m,
        "heading_rad": scenario.start.heading_rad,
        "steering_rad": scenario.start.steering_rad,
        "lift_cylinder_m": scenario.start.lift_cylinder_m,
        "lift_cylinder_speed_m_s": 0.0,
    }
    end = {
        "final_drive_speed_rad_s": 0.0,
        "x_m": scenario.end.x_m,
        "y_m": scenario.end.y_m,
        "heading_rad": nearest_equivalent_heading_rad(scenario.end.heading_rad, scenario.start.heading_rad),
        "lift_cylinder_m": scenario.end.lift_cylinder_m,
        "lift_cylinder_speed_m_s": 0.0,
    }
    return start, [{"final_drive_speed_rad_s": 0.0}, end]


def check_scenario(scenario: TransportScenario, machine: MachineParams, stages: list[Stage]) -> None:
    """Refuse, with a sentence, scenarios that are impossible before any solve.

    ``stages`` carry the scenario's bounds (:func:`scenario_stages`). Besides the
    fields, the end pose must be reachable by the V at all
    (:mod:`~worksite_engine.optimal_control.reachability`), and the lift cylinder's
    speed bounds must let it travel from the start's extension to the end's.
    """
    rated = machine.mass.rated_payload_kg
    if scenario.payload_kg > MAX_PAYLOAD_OVER_RATED * rated:
        raise ScenarioError(
            f"payload {scenario.payload_kg:g} kg is more than {MAX_PAYLOAD_OVER_RATED:g} x the rated payload "
            f"({rated:g} kg) of machine {machine.model_id}; split the load or choose a larger machine"
        )
    stroke = machine.lift.lift_cylinder_stroke_m
    for pose_name, pose in (("start", scenario.start), ("end", scenario.end)):
        if not 0.0 <= pose.lift_cylinder_m <= stroke:
            raise ScenarioError(
                f"{pose_name}.lift_cylinder_m = {pose.lift_cylinder_m:g} m is outside the lift cylinder's "
                f"stroke of 0 to {stroke:g} m on machine {machine.model_id}"
            )
        for axis in ("x_m", "y_m"):
            low, high = stages[0].state_interval(axis)
            value = getattr(pose, axis)
            if not low <= value <= high:
                raise ScenarioError(
                    f"{pose_name}.{axis} = {value:g} is outside the site's position bounds [{low:g}, {high:g}]; "
                    f"move the pose or widen bounds.{axis}"
                )
    low, high = stages[0].state_interval("engine_speed_rad_s")
    if not low <= scenario.start.engine_speed_rad_s <= high:
        raise ScenarioError(
            f"start.engine_speed_rad_s = {scenario.start.engine_speed_rad_s:g} is outside the engine-speed "
            f"bounds [{low:g}, {high:g}] rad/s"
        )
    low, high = stages[0].state_interval("steering_rad")
    stop_rad = machine.steering.max_articulation_angle_rad
    if low < -stop_rad or high > stop_rad:
        raise ScenarioError(
            f"bounds.steering_rad [{low:g}, {high:g}] rad reaches past the articulation stops of machine "
            f"{machine.model_id} (+-{stop_rad:g} rad); narrow it or leave it null for the stops"
        )
    if not low <= scenario.start.steering_rad <= high:
        raise ScenarioError(f"start.steering_rad = {scenario.start.steering_rad:g} is outside [{low:g}, {high:g}] rad")
    _check_lift_travel(scenario, stages)
    start = PlanarPose(scenario.start.x_m, scenario.start.y_m, scenario.start.heading_rad)
    end = PlanarPose(scenario.end.x_m, scenario.end.y_m, scenario.end.heading_rad)
    limits = stage_motion_limits(stages, machine.geometry.wheelbase_m, machine.wheel_radius_per_final_drive_m)
    check_reachable(start, end, limits)


def _check_lift_travel(scenario: TransportScenario, stages: list[Stage]) -> None:
    """The lift cylinder moves at a bounded speed for at most the stages' longest durations."""
    low, high = stages[0].state_interval("lift_cylinder_speed_m_s")
    longest_s = sum(stage.duration_bounds_s[1] for stage in stages)
    travel_m = scenario.end.lift_cylinder_m - scenario.start.lift_cylinder_m
    reach_low = low * longest_s if low < 0.0 else 0.0
    reach_high = high * longest_s if high > 0.0 else 0.0
    if reach_low <= travel_m <= reach_high:
        return
    if travel_m < 0.0 and reach_low == 0.0:
        hint = '; they never lower the bucket: use "lift": "lower" or widen bounds.lift_cylinder_speed_m_s'
    elif travel_m > 0.0 and reach_high == 0.0:
        hint = '; they never raise the bucket: use "lift": "raise" or widen bounds.lift_cylinder_speed_m_s'
    else:
        hint = "; widen bounds.lift_cylinder_speed_m_s or bounds.stage_duration_s"
    raise ScenarioError(
        f"the end pose's lift_cylinder_m = {scenario.end.lift_cylinder_m:g} m cannot be reached from the start's "
        f"{scenario.start.lift_cylinder_m:g} m: lift-cylinder speeds of [{low:g}, {high:g}] m/s over at most "
        f"{longest_s:g} s move it by {reach_low:g} to {reach_high:g} m{hint}"
    )


def check_transport_scenario(scenario: TransportScenario) -> None:
    """:func:`check_scenario` without building the NLP (for refusing a scenario when it is stored)."""
    check_scenario(
        scenario, load_machine(scenario.machine), scenario_stages(machine_transport_model(scenario.machine), scenario)
    )


def solve_transport(
    scenario: TransportScenario,
    warm_start: CycleSolution | None = None,
    on_iteration: IterationListener | None = None,
) -> CycleSolution:
    """Build (or reuse) the V-shape problem for ``scenario``, solve it, judge it and verify it.

    ``on_iteration`` hears every IPOPT iteration (count) and may stop the solve by returning True.
    """
    started = time.perf_counter()
    machine = load_machine(scenario.machine)
    # The scenario's own bounds: the built problem's are placeholders (transport_problem).
    stages = scenario_stages(machine_transport_model(scenario.machine), scenario)
    check_scenario(scenario, machine, stages)  # before the NLP is built or solved
    cached = transport_problem.cache_info().currsize
    problem = build_transport_problem(scenario)
    construction_time_s = problem.construction_time_s if transport_problem.cache_info().currsize > cached else 0.0
    start, end_values = boundary_conditions(scenario)
    parameters = {PAYLOAD: scenario.payload_kg, **time_fuel_weights(scenario.weights.time, scenario.weights.fuel)}
    guess = v_stage_guess(stages, start, end_values[-1])
    listener = CumulativeIterations(on_iteration) if on_iteration is not None else None

    def run(gears: StageGears, previous: RawSolve | None) -> CycleSolution:
        raw = problem.solve(
            start,
            end_values,
            parameters,
            guess,
            warm_start=previous,
            on_iteration=listener,
            bounds_from=stages,
            stage_parameters=gears,
        )
        return judged_solution(stages, raw, construction_time_s, started)

    def solve_with(gears: StageGears, warm: CycleSolution | None) -> CycleSolution:
        """From ``warm`` if given, starting cold if that fails; else cold."""
        if warm is not None and warm.ok:
            warmed = run(gears, warm.raw)
            if warmed.verified or warmed.stopped:
                return warmed
        return run(gears, None)

    return solve_in_gears(
        scenario.gear_selection, machine, stages, solve_with, scenario.payload_kg, warm_start, started
    )
