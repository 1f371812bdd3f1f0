"""IPOPT's return statuses as this planner reads them: converged, stopped by the clock, and each in a sentence."""

from __future__ import annotations

# IPOPT statuses that mean the returned point is a local optimum to tolerance.
CONVERGED_STATUSES = {"Solve_Succeeded"}
# IPOPT statuses of a solve cut off by the clock: the machine's load, not the solve's inputs, decided
# them, so they are transient (never stored, never blamed on the input) (decision #781).
SAFETY_STOP_STATUSES = {"Maximum_WallTime_Exceeded", "Maximum_CpuTime_Exceeded"}
# The wall-clock safety net of one IPOPT call, s. Iteration budgets decide whether a solve converges;
# this only stops a call the machine has slowed past all reason. It is over 10x the longest call the
# iteration budgets allow on this 2-core machine unloaded (decision #782: 500 cold iterations of a
# terrain face took about 40 s at 0.08 s each), so a quiet or moderately loaded machine never meets it.
SAFETY_WALL_TIME_S = 600.0

PLAIN_STATUS_MESSAGES = {
    "Solve_Succeeded": "the optimizer converged to an optimal trajectory",
    "Solved_To_Acceptable_Level": "the optimizer stopped at a point that is only acceptable, not optimal",
    "Infeasible_Problem_Detected": "no trajectory satisfies the constraints: the end pose cannot be reached "
    "within the bounds (position, speed, stage duration) given",
    "Maximum_Iterations_Exceeded": "the optimizer did not converge within its iteration budget",
    "Maximum_CpuTime_Exceeded": "the optimizer was stopped by its wall-clock safety limit before it finished: the "
    "machine was too busy, a transient failure of this run that is not kept",
    "Maximum_WallTime_Exceeded": "the optimizer was stopped by its wall-clock safety limit before it finished: the "
    "machine was too busy, a transient failure of this run that is not kept",
    "Restoration_Failed": "the optimizer could not find a feasible trajectory (restoration failed)",
    "Search_Direction_Becomes_Too_Small": "the optimizer stalled before converging",
    "Diverging_Iterates": "the optimizer diverged; the scenario is probably unbounded or ill-posed",
    "Invalid_Number_Detected": "the model produced an invalid number (NaN or infinity) during the solve",
    "User_Requested_Stop": "the solve was cancelled",
}
