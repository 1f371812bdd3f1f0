"""The V-shape transport optimizer on the report's scenario and on random feasible ones."""

from __future__ import annotations

import copy
import math

import numpy as np
import pytest

from api_schemas.scenario import TransportBounds, TransportScenario, parse_scenario
from worksite_engine import api
from worksite_engine.errors import ScenarioError
from worksite_engine.optimal_control.scenario_bounds import POSITION_MARGIN_M
from worksite_engine.optimal_control.transport import (
    machine_transport_model,
    scenario_stages,
    solve_transport,
    transport_problem,
)
from worksite_engine.vehicle.params import load_machine

REPORT_TIME_S, REPORT_FUEL_G = 10.39, 54.81


def test_reference_scenario_is_optimal_in_the_reports_regime(reference_scenario: TransportScenario) -> None:
    result = api.optimize(reference_scenario)
    assert result.status == "optimal", result.message
    assert 8.0 <= result.cycle_time_s <= 13.0
    assert 35.0 <= result.fuel_g <= 75.0
    assert [s.name for s in result.stages] == ["reverse", "forward"]
    assert sum(s.duration_s for s in result.stages) == pytest.approx(result.cycle_time_s)
    assert sum(s.fuel_g for s in result.stages) == pytest.approx(result.fuel_g)
    assert result.verification is not None and result.verification.passed
    assert result.verification.final_position_error_m <= 0.2
    assert result.verification.fuel_error_fraction <= 0.02
    assert result.cost == pytest.approx(100 * result.cycle_time_s + result.fuel_g, rel=1e-6)


def test_reference_trajectory_meets_the_boundary_conditions(reference_scenario: TransportScenario) -> None:
    traj = api.optimize(reference_scenario).trajectory
    assert traj is not None
    t = np.array(traj["t_s"])
    stage = np.array(traj["stage"])
    speed = np.array(traj["speed_m_s"])
    assert np.all(np.diff(t) > 0)
    # Start pose (eq. 55) and end pose (eq. 56).
    assert (traj["x_m"][0], traj["y_m"][0]) == pytest.approx((-4.0, -12.0), abs=1e-6)
    assert (traj["x_m"][-1], traj["y_m"][-1]) == pytest.approx((0.0, 0.0), abs=1e-6)
    assert traj["heading_rad"][-1] == pytest.approx(1.5708, abs=1e-6)
    assert traj["lift_cylinder_m"][-1] == pytest.approx(0.8, abs=1e-6)
    assert speed[0] == pytest.approx(0.0, abs=1e-9) and speed[-1] == pytest.approx(0.0, abs=1e-6)
    # Reverse runs with negative signed speed, forward with positive; the loader stops at the midpoint.
    assert np.all(speed[stage == "reverse"] <= 1e-6) and speed[stage == "reverse"].min() < -0.5
    assert np.all(speed[stage == "forward"] >= -1e-6) and speed[stage == "forward"].max() > 0.5
    switch = int(np.argmax(stage == "forward"))
    assert speed[switch] == pytest.approx(0.0, abs=1e-6)
    # Bounds of eq. 57-64 hold on the grid.
    assert np.all(np.array(traj["engine_speed_rad_s"]) >= 90 - 1e-6)
    assert np.all(np.array(traj["engine_speed_rad_s"]) <= 250 + 1e-6)
    stop_rad = load_machine("reference-midsize").steering.max_articulation_angle_rad  # not the report's pi/4
    assert np.all(np.abs(traj["steering_rad"]) <= stop_rad + 1e-6)
    assert np.all(np.array(traj["fuel_injection_mg_per_cycle"]) <= 105 + 1e-6)
    # dx/dt = speed * cos(heading): the signed speed convention of the trajectory files.
    x, heading = np.array(traj["x_m"]), np.array(traj["heading_rad"])
    dxdt = np.gradient(x, t)
    moving = np.abs(speed) > 0.5
    assert np.allclose(dxdt[moving], (speed * np.cos(heading))[moving], atol=0.25)


def random_scenarios(count: int, seed: int) -> list[TransportScenario]:
    rng = np.random.default_rng(seed)
    scenarios = []
    for k in range(count):
        scenarios.append(
            parse_scenario(
                {
                    "kind": "transport",
                    "name": f"random-{k}",
                    "machine": "reference-midsize",
                    "payload_kg": float(rng.uniform(1000, 6000)),
                    "start": {
                        "x_m": float(rng.uniform(-4, -1)),
                        "y_m": float(rng.uniform(-14, -8)),
                        "heading_rad": float(math.pi + rng.uniform(-0.3, 0.3)),
                        "lift_cylinder_m": float(rng.uniform(0.05, 0.2)),
                        "engine_speed_rad_s": float(rng.uniform(90, 130)),
                    },
                    "end": {
                        "x_m": float(rng.uniform(-1, 3)),
                        "y_m": float(rng.uniform(-2, 2)),
                        "heading_rad": float(math.pi / 2 + rng.uniform(-0.4, 0.4)),
                        "lift_cylinder_m": float(rng.uniform(0.5, 0.85)),
                    },
                    "weights": {"time": float(rng.choice([10, 30, 100, 300])), "fuel": 1.0},
                }
            )
        )
    return scenarios


@pytest.mark.slow
@pytest.mark.parametrize("scenario", random_scenarios(20, seed=20261214), ids=lambda s: s.name)
def test_random_feasible_scenarios_solve_and_verify(scenario: TransportScenario) -> None:
    result = api.optimize(scenario)
    assert result.status == "optimal", result.message
    v = result.verification
    assert v is not None and v.passed
    assert v.final_position_error_m <= 0.2 and v.fuel_error_fraction <= 0.02
    assert result.trajectory is not None
    assert result.trajectory["x_m"][-1] == pytest.approx(scenario.end.x_m, abs=1e-5)


def test_warm_resolve_after_moving_the_end_point(reference_scenario: TransportScenario) -> None:
    first = api.solve(reference_scenario)
    moved = reference_scenario.model_copy(
        update={"end": reference_scenario.end.model_copy(update={"x_m": reference_scenario.end.x_m + 0.5})}
    )
    warm = api.solve(moved, warm_start=first)
    assert warm.ok, warm.message
    assert warm.raw.iterations < first.raw.iterations
    assert warm.verification is not None and warm.verification.passed


def test_unreachable_end_pose_fails_cleanly_within_the_iteration_limit(reference_document: dict) -> None:
    # 212 m in two 30 s stages at 3.5-4.3 m/s: too far once the loader accelerates and stops, which the
    # reachability check (top speed throughout) does not know, so the solver must fail on it cleanly.
    document = {**reference_document, "end": {**reference_document["end"], "y_m": 200.0}}
    document["solver"] = {"max_iterations": 60}
    result = api.optimize(parse_scenario(document))
    assert result.status == "failed"
    assert result.trajectory is None and result.cycle_time_s is None and result.fuel_g is None
    assert result.iterations <= 60
    assert "reach" in result.message or "converge" in result.message or "feasible" in result.message


def test_a_start_at_x_minus_6_is_accepted_by_default_and_solves(reference_document: dict) -> None:
    # The report's box was [-4, 10]; the default is now 15 m around the poses.
    document = {**reference_document, "start": {**reference_document["start"], "x_m": -6.0}}
    scenario = api.validate_scenario(document)
    result = api.optimize(scenario)
    assert result.status == "optimal", result.message
    assert result.verification is not None and result.verification.passed
    assert result.trajectory is not None and result.trajectory["x_m"][0] == pytest.approx(-6.0, abs=1e-6)


def test_an_explicit_bound_that_excludes_the_start_is_refused(reference_document: dict) -> None:
    document = {
        **reference_document,
        "start": {**reference_document["start"], "x_m": -6.0},
        "bounds": {"x_m": [-4.0, 10.0]},
    }
    with pytest.raises(ScenarioError, match=r"start\.x_m = -6 is outside .*\[-4, 10\].*bounds\.x_m"):
        api.validate_scenario(document)
    with pytest.raises(ScenarioError, match=r"start\.x_m"):
        api.solve(parse_scenario(document))


def test_default_position_bounds_are_15_m_around_the_start_and_end(reference_scenario: TransportScenario) -> None:
    site = {"x_m": 296.0, "y_m": -288.0}
    scenario = reference_scenario.model_copy(update={"start": reference_scenario.start.model_copy(update=site)})
    model = machine_transport_model(scenario.machine)
    for stage in scenario_stages(model, scenario):
        assert stage.state_interval("x_m") == (0.0 - POSITION_MARGIN_M, 296.0 + POSITION_MARGIN_M)
        assert stage.state_interval("y_m") == (-288.0 - POSITION_MARGIN_M, 0.0 + POSITION_MARGIN_M)
    explicit = scenario.model_copy(update={"bounds": TransportBounds(x_m=(-1.0, None), y_m=(None, None))})
    for stage in scenario_stages(model, explicit):
        assert stage.state_interval("x_m") == (-1.0, math.inf)
        assert stage.state_interval("y_m") == (-math.inf, math.inf)


def test_a_scene_in_site_coordinates_reuses_the_built_problem_with_its_own_bounds(
    reference_scenario: TransportScenario,
) -> None:
    """Bounds that follow the poses are passed per solve, not built into the memoized problem."""
    report_box = reference_scenario.model_copy(update={"bounds": TransportBounds(x_m=(-4.0, 10.0))})
    boxed = api.optimize(report_box)
    assert boxed.status == "optimal", boxed.message
    built = transport_problem.cache_info().currsize
    free = api.optimize(reference_scenario)
    # The scene moved 300 m into site coordinates, its default bounds moving with it.
    shift = 300.0
    moved = reference_scenario.model_copy(
        update={
            "start": reference_scenario.start.model_copy(
                update={"x_m": reference_scenario.start.x_m + shift, "y_m": reference_scenario.start.y_m + shift}
            ),
            "end": reference_scenario.end.model_copy(
                update={"x_m": reference_scenario.end.x_m + shift, "y_m": reference_scenario.end.y_m + shift}
            ),
        }
    )
    far = api.optimize(moved)
    assert transport_problem.cache_info().currsize == built  # one built problem served all three
    for result in (free, far):
        assert result.status == "optimal", result.message
        assert result.verification is not None and result.verification.passed
    assert min(boxed.trajectory["x_m"]) >= -4.0 - 1e-6
    assert min(free.trajectory["x_m"]) < -4.0 - 1e-3  # the report's box was in the way; the default is not
    assert far.cycle_time_s == pytest.approx(free.cycle_time_s, rel=5e-3)
    assert far.fuel_g == pytest.approx(free.fuel_g, rel=5e-3)


def test_pareto_curve_is_monotone(reference_scenario: TransportScenario) -> None:
    curve = api.pareto(reference_scenario, (5.0, 20.0, 100.0, 500.0))
    assert all(p.status == "optimal" for p in curve.points), [p.message for p in curve.points]
    assert curve.monotone
    times = [p.cycle_time_s for p in curve.points]
    fuels = [p.fuel_g for p in curve.points]
    assert times[0] > times[-1] and fuels[0] < fuels[-1]


def test_large_machine_solves_the_reference_move(reference_document: dict) -> None:
    document = {**reference_document, "machine": "large-30t", "payload_kg": 10000}
    result = api.optimize(parse_scenario(document))
    assert result.status == "optimal", result.message
    assert result.verification is not None and result.verification.passed
    reference = api.optimize(parse_scenario(reference_document))
    # Twice the payload on a 30 t machine with a 12.5 L engine burns more fuel for the same move.
    assert result.fuel_g > reference.fuel_g


def test_return_trip_lowering_the_empty_bucket_solves_and_verifies(reference_document: dict) -> None:
    document = {
        **reference_document,
        "lift": "lower",
        "payload_kg": 0,
        "start": {"x_m": 0, "y_m": 0, "heading_rad": 1.5708, "lift_cylinder_m": 0.8, "engine_speed_rad_s": 110},
        "end": {"x_m": -4, "y_m": -12, "heading_rad": 3.14159, "lift_cylinder_m": 0.1},
    }
    result = api.optimize(parse_scenario(document))
    assert result.status == "optimal", result.message
    assert result.verification is not None and result.verification.passed
    lift_speed = np.array(result.trajectory["lift_cylinder_speed_m_s"])
    assert np.all(lift_speed <= 1e-6) and lift_speed.min() < 0
    # The pump's only load is the steering: no lifting work while the bucket comes down.
    main_pump = np.array(result.trajectory["main_pump_torque_n_m"])
    assert np.all(main_pump == np.array(result.trajectory["steering_pump_torque_n_m"]))


def test_a_warm_start_that_fails_falls_back_to_a_cold_start(reference_scenario: TransportScenario) -> None:
    good = api.solve(reference_scenario)
    broken = copy.deepcopy(good)
    broken.raw.primal = np.full_like(good.raw.primal, np.nan)  # IPOPT cannot start from this
    solution = api.solve(reference_scenario, warm_start=broken)
    assert solution.verified
    assert solution.raw.cost == pytest.approx(good.raw.cost, rel=1e-6)


def test_the_objective_as_stage_data_is_eq_49_over_the_solved_durations_and_fuel(
    reference_scenario: TransportScenario,
) -> None:
    # A second formulation of the objective the stages list as data: the scenario's weights times the
    # solution's own time and fuel, summed by hand.
    solution = solve_transport(reference_scenario)
    weights = reference_scenario.weights
    by_hand = weights.time * solution.cycle_time_s + weights.fuel * solution.fuel_g
    assert solution.raw.cost == pytest.approx(by_hand, rel=1e-12)
    assert solution.raw.cost_terms["fuel_g"] == pytest.approx(weights.fuel * solution.fuel_g, rel=1e-12)
