"""Solving the combined short loading cycle (report sec. 2.2.3, eq. 92-173): six stages, one NLP.

The stages are :mod:`~worksite_engine.optimal_control.cycle_stages`' table; the scene they are drawn
from is :mod:`~worksite_engine.optimal_control.cycle_scene`, refused first if impossible by
:mod:`~worksite_engine.optimal_control.cycle_checks`; the first guess is
:mod:`~worksite_engine.optimal_control.cycle_guess`. This module builds one NLP per problem structure
(:func:`cycle_problem`) and runs the direct starts of the solve ladder on it
(:func:`solve_cycle_in_frame`; callers use :func:`~worksite_engine.optimal_control.cycle_ladder.solve_cycle`).

The same stage machinery solves the digging phase alone (:mod:`~worksite_engine.optimal_control.digging`).
"""

from __future__ import annotations

import dataclasses
import json
import time
from dataclasses import dataclass, field

from api_schemas.cycle_scenario import CycleScenario
from worksite_engine.optimal_control.cycle_checks import check_cycle_scenario
from worksite_engine.optimal_control.cycle_guess import initial_guess
from worksite_engine.optimal_control.cycle_scene import pile_profile, pile_setting, scenario_machine
from worksite_engine.optimal_control.cycle_stages import (
    DUMP_PARAMETERS,
    PHASES,
    CyclePhase,
    boundary_conditions,
    cycle_parameters,
    cycle_stages,
    phase_stages,
)
from worksite_engine.optimal_control.gears import CumulativeIterations, StageGears, solve_in_gears
from worksite_engine.optimal_control.problem import (
    EndValue,
    IterationListener,
    MultiStageProblem,
    RawSolve,
    SolverSettings,
    StageValues,
)
from worksite_engine.optimal_control.solution import STOPPED_STATUSES, CycleSolution, SolveRung
from worksite_engine.optimal_control.stage import Stage
from worksite_engine.optimal_control.time_fuel import PROBLEM_PARAMETERS
from worksite_engine.optimal_control.verification import judged_solution
from worksite_engine.vehicle.control_models import ControlModel
from worksite_engine.vehicle.loading_cycle_model import loading_cycle_model, pile_parameter_values

# The control-increment penalty of the problem (see problem.py), for a cost of order one.
CYCLE_CONTROL_SMOOTHING = 1e-4


def problem_structure_key(scenario: CycleScenario) -> str:
    """What fixes the NLP's structure: machine, material, resistance, mesh, solver, and the pile's structure
    (its kind, and a polyline's point count; never its numbers).

    Poses, payload, weights, bounds and the pile's shape enter as bounds and parameters, so moving the pile,
    adding payload or digging another face of the same structure re-solves the same built problem.
    """
    fixed = scenario.model_dump(
        mode="json", include={"machine", "material", "moisture", "resistance", "rolling_resistance", "mesh", "solver"}
    )
    fixed["pile_structure"] = pile_profile(scenario).structure_key()
    return json.dumps(fixed, sort_keys=True)


@dataclass(frozen=True)
class BuiltCycleProblem:
    """One built six-stage NLP and its model, shared by every scenario of its structure in this process."""

    problem: MultiStageProblem
    model: ControlModel
    _phases: dict[CyclePhase, MultiStageProblem] = field(default_factory=dict)

    def phase(self, phase: CyclePhase) -> MultiStageProblem:
        """``phase``'s stages as a problem of their own (the same stages and settings), built on first use."""
        if phase not in self._phases:
            self._phases[phase] = MultiStageProblem(
                self.problem.stages[phase_stages(phase)],
                self.problem.collocation_degree,
                self.problem.settings,
                shared_parameters=self.problem.shared_parameters,
            )
        return self._phases[phase]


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
    shared = PROBLEM_PARAMETERS + shape
    problem = MultiStageProblem(stages, scenario.mesh.collocation_degree, settings, shared_parameters=shared)
    built = BuiltCycleProblem(problem, model)
    _BUILT[key] = built
    build_count += 1
    return built, True


def build_cycle_problem(scenario: CycleScenario) -> MultiStageProblem:
    """The built NLP that solving ``scenario`` will use, built now if this process has not built it yet."""
    return cycle_problem(scenario)[0].problem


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
    for phase in PHASES:
        part = phase_stages(phase)
        raw = built.phase(phase).solve(
            state,
            ends[part],
            parameters,
            guess[part],
            on_iteration=listener,
            bounds_from=stages[part],
            stage_parameters=gears[part],
        )
        values += raw.stages
        if raw.return_status in STOPPED_STATUSES:
            return values + list(guess[part.stop :]), raw
        state = dict(zip(names, (float(v) for v in raw.stages[-1].states[-1]), strict=True))
    return values, None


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
        return judged_solution(stages, raw, construction_time_s, started, restart_each_stage=True)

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
            return judged_solution(stages, stop, construction_time_s, started)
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
