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

import math
import time
from collections.abc import Sequence
from functools import cache

import numpy as np

from api_schemas.scenario import Bound, TransportBounds, TransportScenario
from worksite_engine.errors import ScenarioError
from worksite_engine.optimal_control.gears import CumulativeIterations, StageGears, solve_in_gears
from worksite_engine.optimal_control.problem import (
    IterationListener,
    MultiStageProblem,
    RawSolve,
    SolverSettings,
    StageValues,
)
from worksite_engine.optimal_control.reachability import (
    PlanarPose,
    check_reachable,
    min_turning_radius_m,
    stage_motion_limits,
)
from worksite_engine.optimal_control.solution import CycleSolution
from worksite_engine.optimal_control.stage import UNBOUNDED, Interval, Stage
from worksite_engine.optimal_control.v_guess import arc_positions, two_arc_v
from worksite_engine.optimal_control.verification import judged_solution
from worksite_engine.vehicle.control_models import ControlModel, min_lift_accel_m_s2, transport_model
from worksite_engine.vehicle.params import MachineParams, load_machine

REVERSE, FORWARD = "reverse", "forward"
# Guessed mean speed of the initial guess; real transport runs at 1.5-3 m/s.
GUESS_MEAN_SPEED_M_S = 2.0
GUESS_ENGINE_SPEED_RAD_S = 160.0
GUESS_FUEL_MG_PER_CYCLE = 40.0
# A loader carrying more than this multiple of its rated payload is refused as a tipping risk.
MAX_PAYLOAD_OVER_RATED = 1.5
# A null position bound reaches this far, in m, beyond the scenario's poses on every side.
POSITION_MARGIN_M = 15.0


def interval_from_bound(bound: Bound) -> Interval:
    """A scenario bound [low, high] with null ends as an interval (null: unbounded on that side)."""
    low, high = bound
    return (-math.inf if low is None else low, math.inf if high is None else high)


def bounds_around(
    points_m: Sequence[tuple[float, float]], margin_m: float = POSITION_MARGIN_M
) -> tuple[Interval, Interval]:
    """The x and y intervals, in m, that reach ``margin_m`` beyond every (x, y) point on each side.

    With no points, both are unbounded.
    """
    if not points_m:
        return UNBOUNDED, UNBOUNDED
    xs, ys = [x for x, _ in points_m], [y for _, y in points_m]
    return (min(xs) - margin_m, max(xs) + margin_m), (min(ys) - margin_m, max(ys) + margin_m)


def position_bounds(
    x_m: Bound | None,
    y_m: Bound | None,
    points_m: Sequence[tuple[float, float]],
    margin_m: float = POSITION_MARGIN_M,
) -> tuple[Interval, Interval]:
    """A scenario's x and y bounds, in m: a given bound as it is (a null end unbounded), a null one
    ``margin_m`` around ``points_m`` (:func:`bounds_around`), for transport and cycle scenarios alike."""
    around_x, around_y = bounds_around(points_m, margin_m)
    return (
        around_x if x_m is None else interval_from_bound(x_m),
        around_y if y_m is None else interval_from_bound(y_m),
    )


def pose_points_m(scenario: TransportScenario) -> tuple[tuple[float, float], ...]:
    """The start and end positions (x, y), in m, that a null position bound is drawn around."""
    return (scenario.start.x_m, scenario.start.y_m), (scenario.end.x_m, scenario.end.y_m)


def machine_limits(machine: MachineParams) -> dict[str, Bound]:
    """Bounds a scenario leaves to the machine (``null`` in the scenario file)."""
    return {
        "engine_speed_rad_s": (machine.engine.min_operating_speed_rad_s, machine.engine.high_idle_speed_rad_s),
        "fuel_injection_mg_per_cycle": (0.0, machine.engine.max_fuel_injection_mg_per_cycle),
        "brake_torque_n_m": (0.0, machine.driveline.service_brake_max_torque_n_m),
        "steering_rad": (-machine.steering.max_articulation_angle_rad, machine.steering.max_articulation_angle_rad),
    }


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
    lift_pumping = 1.0 if lift == "raise" else 0.0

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

    def stage(name: str, gear_direction: float, final_drive: Bound, pinned: tuple[str, ...]) -> Stage:
        return Stage(
            name=name,
            model=model,
            model_parameters={"gear_direction": gear_direction, "lift_pumping": lift_pumping},
            intervals=intervals,
            duration_bounds_s=duration,
            state_bounds={**shared_states, "final_drive_speed_rad_s": interval_from_bound(final_drive)},
            control_bounds=controls,
            end_pinned_states=pinned,
            solve_parameters=("gear_ratio",),
        )

    return [
        stage(REVERSE, -1.0, bounds.reverse_final_drive_speed_rad_s, ("final_drive_speed_rad_s",)),
        stage(
            FORWARD,
            1.0,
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
    return MultiStageProblem(transport_stages(model, TransportBounds(), intervals, lift), collocation_degree, settings)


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


def nearest_equivalent_heading_rad(heading_rad: float, reference_rad: float) -> float:
    """The heading equal to ``heading_rad`` modulo 2 pi that lies within pi of ``reference_rad``.

    A loader told to end facing pi/2 should not turn a full circle to face pi/2 + 2 pi.
    """
    return reference_rad + math.remainder(heading_rad - reference_rad, 2.0 * math.pi)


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


def initial_guess(
    stages: list[Stage], start: dict[str, float], end: dict[str, float], min_leg_m: float = 1.5
) -> list[StageValues]:
    """A V the machine can drive: reverse along one arc out of the start pose, forward along another into
    the end pose (:func:`~worksite_engine.optimal_control.v_guess.two_arc_v`, each leg at least
    ``min_leg_m``), with the articulation each arc needs. Speeds follow half-sine profiles over the arcs'
    lengths at GUESS_MEAN_SPEED_M_S. Poses no two arcs join (on top of each other) get straight legs
    through a point backed out of both."""
    model = stages[0].model
    machine = model.machine
    wheelbase = machine.geometry.wheelbase_m
    stop = machine.steering.max_articulation_angle_rad
    pose0 = (start["x_m"], start["y_m"], start["heading_rad"])
    pose1 = (end["x_m"], end["y_m"], end["heading_rad"])
    plan = two_arc_v(pose0, pose1, min_turning_radius_m(wheelbase, stop), min_leg_m)
    if plan is None:
        legs = _straight_legs(pose0, pose1)
    else:
        x_mid, y_mid, h_mid = arc_positions(
            *pose0, plan.reverse_turn_rad / plan.reverse_length_m, -1.0, np.array([plan.reverse_length_m])
        )
        legs = [
            (pose0, plan.reverse_length_m, plan.reverse_turn_rad, -1.0),
            ((float(x_mid[0]), float(y_mid[0]), float(h_mid[0])), plan.forward_length_m, plan.forward_turn_rad, 1.0),
        ]
    meters_per_rad = machine.wheel_radius_per_final_drive_m
    durations = [max(length / GUESS_MEAN_SPEED_M_S, 1.5) for _, length, _, _ in legs]
    total = sum(durations)
    lift0, lift1 = start["lift_cylinder_m"], end["lift_cylinder_m"]
    guess, t_offset = [], 0.0
    for stage, (pose, length, turn, direction), duration in zip(stages, legs, durations, strict=True):
        tau = np.linspace(0.0, 1.0, stage.intervals + 1)
        travelled = length * 0.5 * (1.0 - np.cos(math.pi * tau))
        x, y, heading = arc_positions(*pose, turn / length, direction, travelled)
        final_drive = direction * 0.5 * math.pi * length / duration * np.sin(math.pi * tau) / meters_per_rad
        # The articulation that turns the heading by turn / length per metre (eq. 43), eased in and out.
        articulation = 2.0 * math.atan(direction * turn / length * wheelbase / 2.0)
        articulation = float(np.clip(articulation, -0.95 * stop, 0.95 * stop))
        steering = articulation * np.sqrt(np.sin(math.pi * tau))
        low_f, high_f = stage.state_interval("final_drive_speed_rad_s")
        columns = {
            "engine_speed_rad_s": np.full(tau.size, GUESS_ENGINE_SPEED_RAD_S),
            "final_drive_speed_rad_s": np.clip(final_drive, low_f, high_f),
            "x_m": x,
            "y_m": y,
            "heading_rad": heading,
            "steering_rad": steering,
            "lift_cylinder_m": lift0 + (lift1 - lift0) * (t_offset + tau * duration) / total,
            "lift_cylinder_speed_m_s": np.full(tau.size, (lift1 - lift0) / total),
        }
        states = np.zeros((tau.size, model.state_count))
        for i, name in enumerate(model.state_names):
            if name in columns:  # a model with more states (the loading cycle's) fills the rest itself
                states[:, i] = columns[name]
        controls = np.zeros((stage.intervals, model.control_count))
        controls[:, model.control_names.index("fuel_injection_mg_per_cycle")] = GUESS_FUEL_MG_PER_CYCLE
        controls[:, model.control_names.index("steering_rate_rad_s")] = np.diff(steering) / (duration / stage.intervals)
        guess.append(StageValues(states=states, controls=controls, duration_s=duration))
        t_offset += duration
    return guess


def _straight_legs(
    pose0: tuple[float, float, float], pose1: tuple[float, float, float]
) -> list[tuple[tuple[float, float, float], float, float, float]]:
    """Two straight legs through a point backed out of both poses, for poses no two arcs join."""
    (x0, y0, h0), (x1, y1, h1) = pose0, pose1
    span = max(math.hypot(x1 - x0, y1 - y0), 2.0)
    mid_x = 0.5 * ((x0 - 0.5 * span * math.cos(h0)) + (x1 - 0.5 * span * math.cos(h1)))
    mid_y = 0.5 * ((y0 - 0.5 * span * math.sin(h0)) + (y1 - 0.5 * span * math.sin(h1)))
    back = max(math.hypot(mid_x - x0, mid_y - y0), 0.5)
    ahead = max(math.hypot(x1 - mid_x, y1 - mid_y), 0.5)
    return [(pose0, back, 0.0, -1.0), ((mid_x, mid_y, h0), ahead, h1 - h0, 1.0)]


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
    parameters = {
        "payload_kg": scenario.payload_kg,
        "weight_time": scenario.weights.time,
        "weight_fuel": scenario.weights.fuel,
    }
    guess = initial_guess(stages, start, end_values[-1])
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
        return judged_solution(stages, raw, scenario.payload_kg, construction_time_s, started)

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
