"""A stage's objective terms and constraints, as data.

A stage lists what it adds to the objective and what it holds, the way rockit's
``stage.add_objective(...)`` / ``stage.subject_to(...)`` and python-control's
``OptimalControlProblem(integral_cost=..., terminal_cost=..., trajectory_constraints=...)``
take them: adding a term or a constraint to one stage is one more entry in its tuple, and
the transcriber (:mod:`~worksite_engine.optimal_control.problem`) never names a quantity.

Costs are weighted by a named problem parameter, given per solve (so a built problem serves
any weights). Terms of the same ``name`` across stages are one term of the objective:
``weight * (sum of each stage's contribution)``, which requires the same weight and kind
wherever the name appears. Named parameters of a constraint or a terminal cost are resolved,
per stage, from the stage's fixed model parameters, its solve parameters and the problem's.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum

import casadi as ca


@dataclass(frozen=True)
class DurationCost:
    """``weight`` times the stage's duration, s (minimum time)."""

    name: str
    weight: str


@dataclass(frozen=True)
class RunningCost:
    """``weight`` times the stage's integral of ``integrand(x, u, p)`` (p the model's parameter vector),
    by the transcription's quadrature. The integrand of the model's fuel rate is the one the solve reports
    as each stage's fuel; any other is integrated beside it."""

    name: str
    weight: str
    integrand: ca.Function


@dataclass(frozen=True)
class TerminalCost:
    """``weight`` times ``function(x_end, q)``, with q the values of ``parameters``, in order."""

    name: str
    weight: str
    function: ca.Function
    parameters: tuple[str, ...] = ()


Cost = DurationCost | RunningCost | TerminalCost


class Holds(Enum):
    """What an end constraint holds its residuals to."""

    EQUAL_ZERO = "== 0"
    AT_MOST_ZERO = "<= 0"


@dataclass(frozen=True)
class EndConstraint:
    """``function(x_end, q)`` held ``holds`` at the stage's last node, with q the values of ``parameters``,
    in order (a pile's shape for the tip ending on its surface; the dump pose for backing clear of it)."""

    name: str
    function: ca.Function
    parameters: tuple[str, ...]
    holds: Holds = Holds.EQUAL_ZERO


@dataclass(frozen=True)
class PathConstraint:
    """``function(x, u, p)`` (p the model's parameter vector) held at or below zero at every interval's
    first node, as the model's own ``path_constraints`` are."""

    name: str
    function: ca.Function


def weight_names(costs: tuple[Cost, ...] | list[Cost]) -> tuple[str, ...]:
    """The weights ``costs`` name, in first-appearance order."""
    return tuple(dict.fromkeys(cost.weight for cost in costs))
