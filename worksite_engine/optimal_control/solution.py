"""CycleSolution: a judged, named result of a multi-stage solve."""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import StrEnum
from typing import TYPE_CHECKING

import numpy as np

from api_schemas.solution import Verification
from worksite_engine.optimal_control.pile_frame import SITE_FRAME, PileFrame
from worksite_engine.optimal_control.problem import RawSolve
from worksite_engine.optimal_control.stage import Stage

# IPOPT statuses after which a caller should not try again: a cancellation, or the wall-clock safety net.
STOPPED_STATUSES = {"User_Requested_Stop", "Maximum_WallTime_Exceeded", "Maximum_CpuTime_Exceeded"}


class SolveRung(StrEnum):
    """Which start of the solve ladder (:mod:`.cycle_ladder`) gave a solution."""

    WARM_START = "warm start"  # the caller's own earlier solution, trusted with its multipliers
    NEIGHBOUR = "neighbour"  # a solved neighbour's trajectory as a primal start
    GEOMETRIC_GUESS = "geometric guess"
    MONOTONE_RESTART = "monotone restart"  # from a failed start's last iterate, monotone barrier
    SOLVED_PHASES = "solved phases"  # the report's sec. 2.2.3 start: each phase solved on its own
    CONTINUATION = "continuation"  # walked in steps from a solved neighbour


if TYPE_CHECKING:
    from worksite_engine.optimal_control.gears import GearTrial


@dataclass
class CycleSolution:
    """Status, cost, per-stage figures and named signals on the time grid.

    ``status`` is ``optimal`` only when IPOPT converged; otherwise ``failed``
    with the reason in ``message``, and :meth:`trajectory` refuses to give
    the unconverged iterate. ``raw`` is in the frame the problem was solved in
    (a cycle's pile frame); :meth:`trajectory` turns it into site coordinates.
    """

    status: str
    message: str
    stages: list[Stage]
    raw: RawSolve
    construction_time_s: float
    solve_time_s: float
    verification: Verification | None = None
    gear_trials: list[GearTrial] = field(default_factory=list)  # a gear search's solves, in order
    frame: PileFrame = SITE_FRAME  # where ``raw`` lives, against the site's coordinates
    rung: SolveRung | None = None  # the ladder's start that gave this solution (None: a single solve)

    @property
    def ok(self) -> bool:
        return self.status == "optimal"

    @property
    def verified(self) -> bool:
        """Converged and passed the independent replay: a plan that can be handed on."""
        return self.ok and self.verification is not None and self.verification.passed

    @property
    def stopped(self) -> bool:
        """IPOPT was told to stop (cancelled) or hit the wall-clock safety net: nothing more should be tried
        on this rung's way, since any later result would depend on the machine's load, not the inputs."""
        return self.raw.return_status in STOPPED_STATUSES

    @property
    def safety_stopped(self) -> bool:
        """The wall-clock safety net, not the iteration budget, ended the solve: a transient failure, never
        stored and never a verdict on the input (decision #781)."""
        return self.raw.safety_stopped

    @property
    def cycle_time_s(self) -> float:
        return sum(v.duration_s for v in self.raw.stages)

    @property
    def fuel_g(self) -> float:
        return sum(v.fuel_g for v in self.raw.stages)

    def site_states(self, stage_index: int) -> np.ndarray:
        """One stage's node states (N+1, nx), with position and heading in site coordinates."""
        model = self.stages[stage_index].model
        states = np.array(self.raw.stages[stage_index].states, dtype=float)
        ix, iy, ih = model.index("x_m"), model.index("y_m"), model.index("heading_rad")
        states[:, ix], states[:, iy], states[:, ih] = self.frame.to_site(states[:, ix], states[:, iy], states[:, ih])
        return states

    def trajectory(self) -> dict[str, np.ndarray]:
        """Signals on the time grid, one row per node.

        Stage boundary nodes appear once, carrying the next stage's controls;
        the final node repeats the last controls. Outputs (speed, fuel rate,
        torques) are evaluated at each node with the controls applied from it.
        """
        if not self.ok:
            raise ValueError(f"no trajectory: the solve failed ({self.message})")
        model = self.stages[0].model
        times, states, controls, parameters, names = [], [], [], [], []
        t0 = 0.0
        for k, (stage, values) in enumerate(zip(self.stages, self.raw.stages, strict=True)):
            last = k == len(self.stages) - 1
            n = stage.intervals + (1 if last else 0)
            grid = t0 + np.linspace(0.0, values.duration_s, stage.intervals + 1)
            times.append(grid[:n])
            states.append(values.states[:n])
            controls.append(np.vstack([values.controls, values.controls[-1:]])[:n])
            parameters.append(np.tile(stage.parameter_vector(values.given), (n, 1)))
            names.extend([stage.name] * n)
            t0 += values.duration_s
        x, u, p = np.vstack(states), np.vstack(controls), np.vstack(parameters)
        outputs = np.array(model.outputs.map(len(x))(x.T, u.T, p.T)).T
        columns: dict[str, np.ndarray] = {"t_s": np.concatenate(times), "stage": np.array(names)}
        columns.update({name: x[:, i] for i, name in enumerate(model.state_names)})
        columns["x_m"], columns["y_m"], columns["heading_rad"] = self.frame.to_site(
            columns["x_m"], columns["y_m"], columns["heading_rad"]
        )
        columns.update({name: u[:, i] for i, name in enumerate(model.control_names)})
        columns.update({name: outputs[:, i] for i, name in enumerate(model.output_names)})
        return columns
