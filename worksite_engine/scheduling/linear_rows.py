"""A mixed-integer linear program written row by row, with named rows, for ``scipy.optimize.milp``.

The allocation and its infeasibility diagnosis build variants of the same program (with and
without the hours, the cost limit, shortfall slacks). Naming every row by a key such as
``("face_material", "F1")`` lets either read back a row's activity after the solve, which is
how binding constraints are found, without keeping index arithmetic in two places.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import Bounds, LinearConstraint, milp
from scipy.sparse import coo_array

# A row's name: its kind, then the ids and block it is about, e.g. ("truck_haul", "D1", 3).
RowKey = tuple[str | int, ...]


@dataclass(frozen=True)
class Row:
    """One constraint ``lower <= sum(coef * x[var]) <= upper``."""

    coefficients: dict[int, float]
    lower: float
    upper: float


@dataclass(frozen=True)
class MilpOutcome:
    """What HiGHS returned: scipy's status (0 optimal, 1 limit reached, 2 infeasible, 3 unbounded, 4 other)."""

    status: int
    message: str
    x: np.ndarray | None
    objective: float | None
    dual_bound: float | None
    mip_gap: float | None
    solve_time_s: float

    @property
    def has_solution(self) -> bool:
        return self.x is not None


@dataclass
class LinearModel:
    """Variables with bounds, integrality and a cost, and constraint rows keyed by name."""

    lower: list[float] = field(default_factory=list)
    upper: list[float] = field(default_factory=list)
    integer: list[int] = field(default_factory=list)
    cost: list[float] = field(default_factory=list)
    rows: dict[RowKey, Row] = field(default_factory=dict)

    def add_variable(self, lower: float, upper: float, integer: bool, cost: float) -> int:
        self.lower.append(lower)
        self.upper.append(upper)
        self.integer.append(1 if integer else 0)
        self.cost.append(cost)
        return len(self.cost) - 1

    def add_row(self, key: RowKey, coefficients: dict[int, float], lower: float, upper: float) -> None:
        if key in self.rows:
            raise ValueError(f"row {key!r} is added twice")
        self.rows[key] = Row({i: c for i, c in coefficients.items() if c != 0.0}, lower, upper)

    def activity(self, key: RowKey, x: np.ndarray) -> float:
        return float(sum(c * x[i] for i, c in self.rows[key].coefficients.items()))

    def solve(self, *, time_limit_s: float, mip_rel_gap: float) -> MilpOutcome:
        """Solve with HiGHS branch and bound, stopping at ``mip_rel_gap`` or ``time_limit_s``."""
        n = len(self.cost)
        if n == 0:
            # Nothing to decide (no goal, or no cycle that serves one): HiGHS refuses an empty program.
            feasible = all(row.lower <= 0.0 <= row.upper for row in self.rows.values())
            return MilpOutcome(
                status=0 if feasible else 2,
                message="empty program",
                x=np.zeros(0) if feasible else None,
                objective=0.0 if feasible else None,
                dual_bound=0.0 if feasible else None,
                mip_gap=0.0 if feasible else None,
                solve_time_s=0.0,
            )
        constraints = []
        if self.rows:
            r_idx, c_idx, values, lows, highs = [], [], [], [], []
            for r, row in enumerate(self.rows.values()):
                for i, coef in row.coefficients.items():
                    r_idx.append(r)
                    c_idx.append(i)
                    values.append(coef)
                lows.append(row.lower)
                highs.append(row.upper)
            matrix = coo_array((values, (r_idx, c_idx)), shape=(len(self.rows), n)).tocsr()
            constraints.append(LinearConstraint(matrix, np.array(lows), np.array(highs)))
        started = time.perf_counter()
        result = milp(
            np.array(self.cost),
            integrality=np.array(self.integer),
            bounds=Bounds(np.array(self.lower), np.array(self.upper)),
            constraints=constraints,
            options={"time_limit": time_limit_s, "mip_rel_gap": mip_rel_gap, "disp": False},
        )
        elapsed = time.perf_counter() - started
        x = None if result.x is None else np.asarray(result.x)
        if x is not None:
            # Integer variables come back within HiGHS's feasibility tolerance of a whole number.
            whole = np.array(self.integer, dtype=bool)
            x = x.copy()
            x[whole] = np.round(x[whole])
        dual = getattr(result, "mip_dual_bound", None)
        gap = getattr(result, "mip_gap", None)
        return MilpOutcome(
            status=int(result.status),
            message=str(result.message),
            x=x,
            objective=None if result.fun is None else float(result.fun),
            dual_bound=None if dual is None or not math.isfinite(dual) else float(dual),
            mip_gap=None if gap is None or not math.isfinite(gap) else float(gap),
            solve_time_s=elapsed,
        )
