"""Independent verification of a solved trajectory.

The returned controls are replayed, from the start state, through the same
model by an independent adaptive integrator (see
:mod:`worksite_engine.vehicle.simulation`), and the result is compared with the
optimizer's own states and fuel. This catches transcription error (too coarse
a mesh, collocation error on fast modes) that the optimizer cannot see itself.
"""

from __future__ import annotations

import time
from collections.abc import Sequence

import numpy as np

from api_schemas.solution import Verification
from worksite_engine.optimal_control.problem import RawSolve, StageValues
from worksite_engine.optimal_control.solution import CycleSolution
from worksite_engine.optimal_control.stage import Stage
from worksite_engine.vehicle.simulation import INTEGRATOR, InputSegment, SimulationError, simulate

POSITION_TOLERANCE_M = 0.2
FUEL_TOLERANCE_FRACTION = 0.02


def stage_segments(stages: Sequence[Stage], values: Sequence[StageValues]) -> list[InputSegment]:
    segments: list[InputSegment] = []
    for stage, stage_values in zip(stages, values, strict=True):
        p = stage.parameter_vector(stage_values.given)
        h = stage_values.duration_s / stage.intervals
        segments.extend(InputSegment(h, u, p) for u in stage_values.controls)
    return segments


def _replay_per_stage(stages: Sequence[Stage], values: Sequence[StageValues]) -> tuple[np.ndarray, float]:
    """Each stage replayed from the optimizer's own state at that stage's start: (states at the nodes, fuel)."""
    rows = [values[0].states[:1]]
    fuel = 0.0
    for stage, stage_values in zip(stages, values, strict=True):
        replay = simulate(stage.model, stage_values.states[0], stage_segments([stage], [stage_values]))
        rows.append(replay.states[1:])
        fuel += float(replay.fuel_g[-1])
    return np.vstack(rows), fuel


def verify(stages: Sequence[Stage], values: Sequence[StageValues], restart_each_stage: bool = False) -> Verification:
    """Replay the controls and compare. ``restart_each_stage`` starts each stage's replay from the
    optimizer's state at that stage's start, so a transcription error is found where it is made
    rather than compounded through the next stages (the loading cycle's standing engine is only
    marginally stable; see docs/model-decisions.md #63)."""
    model = stages[0].model
    planned = np.vstack([values[0].states[:1]] + [v.states[1:] for v in values])
    if restart_each_stage:
        replayed_states, replayed_fuel = _replay_per_stage(stages, values)
    else:
        whole = simulate(model, planned[0], stage_segments(stages, values))
        replayed_states, replayed_fuel = whole.states, float(whole.fuel_g[-1])
    ix, iy = model.index("x_m"), model.index("y_m")
    position_error = np.hypot(replayed_states[:, ix] - planned[:, ix], replayed_states[:, iy] - planned[:, iy])
    planned_fuel = sum(v.fuel_g for v in values)
    fuel_error = abs(replayed_fuel - planned_fuel) / max(planned_fuel, 1e-9)
    final_position_error = float(position_error[-1])
    heading, lift = model.index("heading_rad"), model.index("lift_cylinder_m")
    return Verification(
        method=INTEGRATOR + (", each stage from its planned start" if restart_each_stage else ""),
        final_position_error_m=final_position_error,
        max_position_error_m=float(position_error.max()),
        fuel_error_fraction=float(fuel_error),
        final_heading_error_rad=float(abs(replayed_states[-1, heading] - planned[-1, heading])),
        final_lift_cylinder_error_m=float(abs(replayed_states[-1, lift] - planned[-1, lift])),
        position_tolerance_m=POSITION_TOLERANCE_M,
        fuel_tolerance_fraction=FUEL_TOLERANCE_FRACTION,
        passed=float(position_error.max()) <= POSITION_TOLERANCE_M and fuel_error <= FUEL_TOLERANCE_FRACTION
        if restart_each_stage
        else final_position_error <= POSITION_TOLERANCE_M and fuel_error <= FUEL_TOLERANCE_FRACTION,
    )


def judged_solution(
    stages: Sequence[Stage],
    raw: RawSolve,
    construction_time_s: float,
    started_s: float,
    restart_each_stage: bool = False,
) -> CycleSolution:
    """Name a solve: ``optimal`` only if IPOPT converged and the replay could run; then verify it.

    ``started_s`` is the ``time.perf_counter()`` at which the caller began, for the solve time.
    """
    solution = CycleSolution(
        status="optimal" if raw.converged else "failed",
        message=raw.message,
        stages=list(stages),
        raw=raw,
        construction_time_s=construction_time_s,
        solve_time_s=0.0,
    )
    if solution.ok:
        try:
            solution.verification = verify(stages, raw.stages, restart_each_stage)
        except SimulationError as exc:
            solution.status = "failed"
            solution.message = f"the optimizer converged, but its controls could not be replayed to verify them: {exc}"
    solution.solve_time_s = time.perf_counter() - started_s
    return solution
