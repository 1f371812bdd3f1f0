"""The gear of each moving stage: the machine's planning gear, or the best of its gear set.

The control models take the engaged gear's turbine-to-final-drive ratio as a per-stage solve
parameter (``gear_ratio``), so one built problem is re-solved for every gear it tries; nothing is
rebuilt. Two choices (a scenario's ``gear_selection``):

* ``fixed``: every moving stage in the machine's planning gear,
  ``driveline.turbine_to_final_drive_ratio`` (the report's single ratio, 2nd gear on both
  shipped machines);
* ``search``: each moving stage's gear from the transmission's set for its direction
  (``transmission.forward_gear_ratios`` or ``reverse_gear_ratios``), by coordinate descent: starting
  from the planning gears, each stage in turn tries every other gear of its set, warm-started from
  the best solution so far, and keeps one only if it converges, passes verification and lowers the
  cost. Sweeps repeat until one changes nothing (at most ``MAX_SWEEPS``). The six-stage cycle has
  3 x 4 x 4 x 3 x 4 = 576 combinations; coordinate descent tries about 13 per sweep.

A stage keeps one gear for its whole length: the control model has no shift (docs/model-decisions.md #66).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from api_schemas.common import GearSelection
from worksite_engine.optimal_control.solution import CycleSolution
from worksite_engine.optimal_control.stage import Stage
from worksite_engine.optimal_control.time_fuel import PAYLOAD
from worksite_engine.vehicle.params import MachineParams

GEAR_PARAMETER = "gear_ratio"
MAX_SWEEPS = 2
# A trial must lower the cost by this fraction to replace the incumbent (below it is solver tolerance).
IMPROVEMENT_FRACTION = 1e-6

# Per-stage solve parameters, one mapping per stage (empty for a stage without a gear to choose).
StageGears = list[dict[str, float]]
# Solves the problem with these gears, warm-started from a solution if one is given.
GearSolve = Callable[[StageGears, CycleSolution | None], CycleSolution]


@dataclass(frozen=True)
class GearTrial:
    """One solve of a gear search: each stage's gear number (None where none is engaged) and its result;
    ``kept`` when it became the best so far (a later trial may beat it). ``status`` is the solve's, or
    "failed verification" (converged, but its replay disagreed), or "cannot hold the stop" (not solved)."""

    gears: tuple[int | None, ...]
    status: str
    cost: float | None
    kept: bool


def gear_set(machine: MachineParams, stage: Stage) -> tuple[float, ...]:
    """The ratios the stage's direction of travel can engage."""
    forward = stage.model_parameters["gear_direction"] > 0
    transmission = machine.transmission
    return transmission.forward_gear_ratios if forward else transmission.reverse_gear_ratios


def gear_number(machine: MachineParams, stage: Stage, ratio: float | None) -> int | None:
    """1-based gear of ``ratio`` in the stage's gear set; None for a stage without a gear (or a ratio not in it)."""
    if ratio is None:
        return None
    ratios = gear_set(machine, stage)
    matches = [k for k, r in enumerate(ratios) if abs(r - ratio) <= 1e-9 * r]
    return matches[0] + 1 if matches else None


def stage_gear_ratio(stage: Stage, solved: dict[str, float]) -> float | None:
    """The ratio a stage ran in: chosen per solve, fixed in the stage, or None in neutral."""
    if stage.model_parameters.get("gear_direction", 0.0) == 0.0:
        return None
    return solved.get(GEAR_PARAMETER, stage.model_parameters.get(GEAR_PARAMETER))


def planning_gears(machine: MachineParams, stages: Sequence[Stage]) -> StageGears:
    ratio = machine.driveline.turbine_to_final_drive_ratio
    return [{GEAR_PARAMETER: ratio} if GEAR_PARAMETER in stage.solve_parameters else {} for stage in stages]


def _numbers(machine: MachineParams, stages: Sequence[Stage], gears: StageGears) -> tuple[int | None, ...]:
    return tuple(gear_number(machine, s, stage_gear_ratio(s, g)) for s, g in zip(stages, gears, strict=True))


def holds_a_stop(stage: Stage, ratio: float, payload_kg: float) -> bool:
    """Whether the stage's brake bound can hold the machine still in this gear with the engine at its lowest
    allowed speed, by the stage's own dynamics: at rest, no fuel, full brake, the final drive must not
    accelerate in the gear's direction. A stage that ends at rest cannot be solved in a gear that fails this:
    the converter's creep at stall outpulls the brake (1st gear with the report's 1500 N*m bound)."""
    model = stage.model
    state = np.zeros(model.state_count)
    state[model.index("engine_speed_rad_s")] = stage.state_interval("engine_speed_rad_s")[0]
    controls = np.zeros(model.control_count)
    controls[model.control_names.index("brake_torque_n_m")] = stage.control_interval("brake_torque_n_m")[1]
    p = stage.parameter_vector({PAYLOAD: payload_kg, GEAR_PARAMETER: ratio})
    x_dot = np.asarray(model.dynamics(state, controls, p), dtype=float).ravel()
    direction = stage.model_parameters["gear_direction"]
    return bool(x_dot[model.index("final_drive_speed_rad_s")] * direction <= 0.0)


def _trial_status(solution: CycleSolution) -> str:
    return "failed verification" if solution.ok and not solution.verified else solution.status


def search_gears(
    machine: MachineParams,
    stages: Sequence[Stage],
    solve: GearSolve,
    payload_kg: float,
    warm_start: CycleSolution | None = None,
) -> CycleSolution:
    """Coordinate descent over each moving stage's gear (module docstring): the best solution, carrying
    every trial in ``gear_trials``.

    If the planning gears themselves do not give an acceptable solution, that solution is returned
    as it is (a failure stays a failure) with the one trial.
    """
    gears = planning_gears(machine, stages)
    best = solve(gears, warm_start)
    cost = best.raw.cost if best.ok else None
    trials = [GearTrial(_numbers(machine, stages, gears), _trial_status(best), cost, best.verified)]
    best.gear_trials = trials
    if not best.verified:
        return best
    tried = {trials[0].gears}
    for _ in range(MAX_SWEEPS):
        improved = False
        for k, stage in enumerate(stages):
            if GEAR_PARAMETER not in stage.solve_parameters:
                continue
            ends_at_rest = "final_drive_speed_rad_s" in stage.end_pinned_states
            for ratio in gear_set(machine, stage):
                candidate = [dict(g) for g in gears]
                candidate[k][GEAR_PARAMETER] = ratio
                numbers = _numbers(machine, stages, candidate)
                if numbers in tried:  # the incumbent's own gears are always in it
                    continue
                tried.add(numbers)
                if ends_at_rest and not holds_a_stop(stage, ratio, payload_kg):
                    trials.append(GearTrial(numbers, "cannot hold the stop", None, False))
                    continue
                trial = solve(candidate, best)
                better = trial.verified and trial.raw.cost < best.raw.cost * (1.0 - IMPROVEMENT_FRACTION)
                trials.append(GearTrial(numbers, _trial_status(trial), trial.raw.cost if trial.ok else None, better))
                if trial.safety_stopped:  # the best so far would depend on the load: the search failed
                    trial.gear_trials = trials
                    return trial
                if trial.stopped:  # cancelled: hand back the best so far
                    best.gear_trials = trials
                    return best
                if better:
                    trial.gear_trials = trials
                    best, gears, improved = trial, candidate, True
        if not improved:
            break
    return best


def solve_in_gears(
    selection: GearSelection,
    machine: MachineParams,
    stages: Sequence[Stage],
    solve: GearSolve,
    payload_kg: float,
    warm_start: CycleSolution | None,
    started_s: float,
) -> CycleSolution:
    """Solve in the planning gears (``fixed``) or search them (``search``); the solve time counts from
    ``started_s`` (a ``time.perf_counter()``) and covers the whole search."""
    if selection == "fixed":
        return solve(planning_gears(machine, stages), warm_start)
    if selection != "search":
        raise ValueError(f"unknown gear selection {selection!r}")
    best = search_gears(machine, stages, solve, payload_kg, warm_start)
    best.solve_time_s = time.perf_counter() - started_s
    return best


class CumulativeIterations:
    """An IPOPT listener over several solves: it counts iterations across them, so progress never runs back."""

    def __init__(self, listener: Callable[[int], bool]) -> None:
        self.listener, self.total = listener, 0

    def __call__(self, iteration: int) -> bool:
        self.total += 1
        return bool(self.listener(self.total))
