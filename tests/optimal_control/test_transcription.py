"""The multi-stage machinery on a problem with a known answer.

Minimum time for a double integrator x'' = u, |u| <= a, from rest at 0 to rest
at D: bang-bang, T* = 2 sqrt(D / a). Split into two stages (accelerate to a
free midpoint, then on to D) the optimum is the same, with the switch anywhere
the solver likes; the total must match.

The objective and the constraints are each stage's data: the same machinery with a running cost
(minimum control energy, 12 D^2 / T^3 over a fixed T), a terminal cost (furthest from rest in T
at |u| <= a: a T^2 / 2) and a path constraint (a speed limit v: D / v + v / a).
"""

from __future__ import annotations

import math

import casadi as ca
import numpy as np
import pytest

from worksite_engine.optimal_control.problem import MultiStageProblem, SolverSettings, StageValues
from worksite_engine.optimal_control.stage import Interval, Stage
from worksite_engine.optimal_control.terms import Cost, DurationCost, PathConstraint, RunningCost, TerminalCost
from worksite_engine.vehicle.control_models import ControlModel
from worksite_engine.vehicle.params import load_machine


def double_integrator() -> ControlModel:
    x = ca.SX.sym("x", 2)
    u = ca.SX.sym("u", 1)
    p = ca.SX.sym("p", 1)
    zero = ca.SX(0)
    return ControlModel(
        machine=load_machine("reference-midsize"),  # unused by this model
        state_names=("position_m", "speed_m_s"),
        control_names=("accel_m_s2",),
        parameter_names=("unused",),
        state_scale=(1.0, 1.0),
        control_scale=(1.0,),
        output_names=(),
        dynamics=ca.Function("f", [x, u, p], [ca.vertcat(x[1], u)]),
        fuel_rate_g_s=ca.Function("q", [x, u, p], [zero]),
        outputs=ca.Function("y", [x, u, p], [ca.SX(0, 1)]),
    )


@pytest.mark.parametrize("stage_count", [1, 2])
@pytest.mark.parametrize("distance_m", [1.0, 9.0])
def test_minimum_time_double_integrator_matches_bang_bang(stage_count: int, distance_m: float) -> None:
    model = double_integrator()
    accel = 2.0
    stages = [
        Stage(
            name=f"s{k}",
            model=model,
            model_parameters={"unused": 0.0},
            intervals=40,
            duration_bounds_s=(0.01, 20.0),
            state_bounds={"position_m": (-1.0, 100.0)},
            control_bounds={"accel_m_s2": (-accel, accel)},
            end_pinned_states=("position_m", "speed_m_s") if k == stage_count - 1 else (),
            costs=(DurationCost("time_s", "weight_time"),),
        )
        for k in range(stage_count)
    ]
    problem = MultiStageProblem(stages, collocation_degree=3, settings=SolverSettings(control_smoothing=0.0))
    guess = [
        StageValues(
            states=np.column_stack([np.linspace(0, distance_m, 41), np.full(41, 0.5)]),
            controls=np.zeros((40, 1)),
            duration_s=1.0,
        )
        for _ in stages
    ]
    ends = [{} for _ in stages[:-1]] + [{"position_m": distance_m, "speed_m_s": 0.0}]
    raw = problem.solve({"position_m": 0.0, "speed_m_s": 0.0}, ends, {"weight_time": 1.0}, guess)
    assert raw.converged, raw.message
    total = sum(s.duration_s for s in raw.stages)
    # Piecewise-constant controls on a fixed mesh can place the switch only at a node: 1 % is that discretization.
    assert total == pytest.approx(2.0 * math.sqrt(distance_m / accel), rel=0.01)


def _one_stage(
    costs: tuple[Cost, ...],
    duration_s: Interval,
    pinned: tuple[str, ...],
    path: tuple[PathConstraint, ...] = (),
) -> MultiStageProblem:
    stage = Stage(
        name="s",
        model=double_integrator(),
        model_parameters={"unused": 0.0},
        intervals=40,
        duration_bounds_s=duration_s,
        state_bounds={"position_m": (-1.0, 100.0)},
        control_bounds={"accel_m_s2": (-2.0, 2.0)},
        end_pinned_states=pinned,
        costs=costs,
        path_constraints=path,
    )
    return MultiStageProblem([stage], collocation_degree=3, settings=SolverSettings(control_smoothing=0.0))


def _guess(distance_m: float, duration_s: float) -> list[StageValues]:
    states = np.column_stack([np.linspace(0, distance_m, 41), np.full(41, 0.5)])
    return [StageValues(states=states, controls=np.zeros((40, 1)), duration_s=duration_s)]


def test_a_running_cost_is_one_entry_minimum_energy() -> None:
    x, u, p = ca.SX.sym("x", 2), ca.SX.sym("u", 1), ca.SX.sym("p", 1)
    energy = RunningCost("energy", "weight_energy", ca.Function("u_squared", [x, u, p], [u**2]))
    problem = _one_stage((energy,), (2.0, 2.0), ("position_m", "speed_m_s"))
    ends = [{"position_m": 1.0, "speed_m_s": 0.0}]
    raw = problem.solve({"position_m": 0.0, "speed_m_s": 0.0}, ends, {"weight_energy": 1.0}, _guess(1.0, 2.0))
    assert raw.converged, raw.message
    assert raw.cost == pytest.approx(12.0 * 1.0**2 / 2.0**3, rel=0.01)
    assert raw.cost_terms == {"energy": pytest.approx(raw.cost, rel=1e-12)}


def test_a_terminal_cost_is_one_entry_furthest_in_a_fixed_time() -> None:
    x_end, q = ca.SX.sym("x_end", 2), ca.SX.sym("q", 0)
    furthest = TerminalCost("position", "weight_position", ca.Function("minus_position", [x_end, q], [-x_end[0]]))
    problem = _one_stage((furthest,), (1.0, 1.0), ())
    raw = problem.solve({"position_m": 0.0, "speed_m_s": 0.0}, [{}], {"weight_position": 1.0}, _guess(0.5, 1.0))
    assert raw.converged, raw.message
    assert raw.stages[0].states[-1, 0] == pytest.approx(
        2.0 * 1.0**2 / 2.0, rel=1e-4
    )  # IPOPT keeps off u = a by its tolerance


def test_a_path_constraint_is_one_entry_speed_limit() -> None:
    x, u, p = ca.SX.sym("x", 2), ca.SX.sym("u", 1), ca.SX.sym("p", 1)
    limit = PathConstraint("speed_limit", ca.Function("over_1_m_s", [x, u, p], [x[1] - 1.0]))
    time_cost = DurationCost("time_s", "weight_time")
    problem = _one_stage((time_cost,), (0.01, 20.0), ("position_m", "speed_m_s"), (limit,))
    ends = [{"position_m": 9.0, "speed_m_s": 0.0}]
    raw = problem.solve({"position_m": 0.0, "speed_m_s": 0.0}, ends, {"weight_time": 1.0}, _guess(9.0, 9.0))
    assert raw.converged, raw.message
    assert raw.stages[0].duration_s == pytest.approx(9.0 / 1.0 + 1.0 / 2.0, rel=0.01)
    assert np.max(raw.stages[0].states[:-1, 1]) <= 1.0 + 1e-6


def test_a_model_parameter_nobody_gives_is_refused_when_built() -> None:
    stage = Stage(
        name="s",
        model=double_integrator(),
        model_parameters={},
        intervals=4,
        duration_bounds_s=(1.0, 1.0),
        state_bounds={},
        control_bounds={},
        end_pinned_states=(),
    )
    with pytest.raises(ValueError, match="unused"):
        MultiStageProblem([stage])
