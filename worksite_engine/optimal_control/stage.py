"""A stage of a multi-stage optimal-control problem.

A loading cycle is a list of stages joined by state continuity: each stage
has its own model parameters (the gear's direction, say), its own bounds, its
own free duration, the states it pins at its end, and what it adds to the
objective and holds beyond its bounds (:mod:`~worksite_engine.optimal_control.terms`).
Stage factories live with their problems: :mod:`~worksite_engine.optimal_control.transport`,
:mod:`~worksite_engine.optimal_control.cycle_stages`.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from worksite_engine.optimal_control.terms import Cost, EndConstraint, PathConstraint
from worksite_engine.vehicle.control_models import ControlModel

Interval = tuple[float, float]
UNBOUNDED: Interval = (-math.inf, math.inf)


@dataclass(frozen=True)
class Stage:
    """One stage: a model, its fixed parameters, bounds, the states it pins at its end, its costs and constraints.

    ``state_bounds`` and ``control_bounds`` map a signal name to (low, high);
    a signal not named is unbounded. ``model_parameters`` gives the model
    parameters this stage fixes; the rest come at solve time, from the problem's
    parameters (one value for every stage: the problem's ``shared_parameters``)
    or from the stage's ``solve_parameters`` (given per stage and per solve, so
    that a gear search re-solves one built problem). A solve parameter need not
    be a model parameter (an end constraint's, say).
    ``end_pinned_states`` are given values (or intervals) at solve time.
    ``costs`` are this stage's objective terms; ``end_constraints`` and
    ``path_constraints`` what it holds besides its bounds and its model's own
    path constraints (the bucket tip ending on the pile's surface, eq. 125; the
    loader backing clear of the truck before it turns, decision #78).
    """

    name: str
    model: ControlModel
    model_parameters: dict[str, float]
    intervals: int
    duration_bounds_s: Interval
    state_bounds: dict[str, Interval]
    control_bounds: dict[str, Interval]
    end_pinned_states: tuple[str, ...]
    solve_parameters: tuple[str, ...] = ()
    costs: tuple[Cost, ...] = ()
    end_constraints: tuple[EndConstraint, ...] = ()
    path_constraints: tuple[PathConstraint, ...] = ()

    def __post_init__(self) -> None:
        both = set(self.solve_parameters) & set(self.model_parameters)
        if both:
            raise ValueError(f"stage {self.name}: {sorted(both)} are both fixed and given per solve")

    def supplying(self, names: tuple[str, ...]) -> Stage:
        """This stage with the model parameters ``names`` no longer fixed: a problem built from it takes them
        per solve (:attr:`~worksite_engine.optimal_control.problem.MultiStageProblem.shared_parameters`)."""
        kept = {name: value for name, value in self.model_parameters.items() if name not in names}
        return dataclasses.replace(self, model_parameters=kept)

    def solved_values(self, given: Mapping[str, float]) -> dict[str, float]:
        """This stage's solve parameters out of ``given``, in ``solve_parameters`` order."""
        missing = [name for name in self.solve_parameters if name not in given]
        if missing:
            raise ValueError(f"stage {self.name} needs solve parameters {missing}")
        return {name: float(given[name]) for name in self.solve_parameters}

    def parameter_vector(self, given: Mapping[str, float]) -> np.ndarray:
        """The model's parameter vector p for this stage: its fixed values, the rest from ``given`` (the solve's
        problem and stage parameters, :attr:`~worksite_engine.optimal_control.problem.StageValues.given`)."""
        values = {**{k: float(v) for k, v in given.items()}, **self.model_parameters}
        missing = [name for name in self.model.parameter_names if name not in values]
        if missing:
            raise ValueError(f"stage {self.name} needs solve parameters {missing}")
        return np.array([values[name] for name in self.model.parameter_names], dtype=float)

    def state_interval(self, name: str) -> Interval:
        return self.state_bounds.get(name, UNBOUNDED)

    def control_interval(self, name: str) -> Interval:
        return self.control_bounds.get(name, UNBOUNDED)
