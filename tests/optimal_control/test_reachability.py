"""The reachability check: unreachable poses refused before the NLP, reachable ones never."""

from __future__ import annotations

import math

import numpy as np
import pytest

from api_schemas.scenario import TransportBounds, TransportScenario, load_scenario_file, parse_scenario
from tests.conftest import SCENARIOS
from tests.optimal_control.test_transport import random_scenarios
from worksite_engine import api
from worksite_engine.errors import ScenarioError
from worksite_engine.optimal_control.reachability import (
    Leg,
    MotionLimits,
    PlanarPose,
    axle_turning_radius_m,
    min_turning_radius_m,
    unreachable_reason,
)
from worksite_engine.optimal_control.transport import check_transport_scenario, transport_problem
from worksite_engine.vehicle.control_models import transport_model
from worksite_engine.vehicle.params import load_machine

# A mesh no other test uses, so a problem built for it shows in transport_problem's cache.
UNUSED_MESH = {"intervals_per_stage": 7, "collocation_degree": 2}
UNBOUNDED_LEGS = (Leg("reverse", 30.0, 4.0), Leg("forward", 30.0, 4.0))


def refused_before_the_nlp(document: dict) -> str:
    """The message of the ScenarioError that api.solve raises, checking that no problem was built for it."""
    built = transport_problem.cache_info().currsize
    with pytest.raises(ScenarioError) as refusal:
        api.solve(parse_scenario({**document, "mesh": UNUSED_MESH}))
    assert transport_problem.cache_info().currsize == built, "the NLP was built before the scenario was refused"
    return str(refusal.value)


def test_an_end_500_m_away_with_5_s_stages_is_refused_before_the_nlp_naming_the_pose(
    reference_document: dict,
) -> None:
    document = {
        **reference_document,
        "end": {**reference_document["end"], "x_m": 300.0, "y_m": 400.0},
        "bounds": {"stage_duration_s": [0.5, 5.0]},
    }
    message = refused_before_the_nlp(document)
    assert message.startswith("the end pose (300.0, 400.0) m heading 1.571 rad cannot be reached"), message
    assert "start pose (-4.0, -12.0) m" in message and "at most" in message and "stage duration" in message


def test_a_box_too_small_to_turn_in_is_refused_before_the_nlp_naming_the_pose(reference_document: dict) -> None:
    # A quarter turn between two poses 1 m apart, in a 1.5 m square: the minimum turning radius is 4.5 m.
    document = {
        **reference_document,
        "start": {**reference_document["start"], "x_m": 0.0, "y_m": 0.0, "heading_rad": 0.0},
        "end": {**reference_document["end"], "x_m": 1.0, "y_m": 0.5, "heading_rad": math.pi / 2},
        "bounds": {"x_m": [-0.25, 1.25], "y_m": [-0.5, 1.0]},
    }
    message = refused_before_the_nlp(document)
    assert message.startswith("the end pose (1.0, 0.5) m heading 1.571 rad cannot be reached"), message
    assert "does not fit in the position bounds" in message and "90 degrees" in message


def test_a_heading_change_without_articulation_is_refused(reference_document: dict) -> None:
    document = {**reference_document, "bounds": {"steering_rad": [0.0, 0.0]}}
    assert "allow no articulation" in refused_before_the_nlp(document)


def test_a_raising_transport_that_must_lower_the_bucket_is_refused(reference_document: dict) -> None:
    document = {**reference_document, "end": {**reference_document["end"], "lift_cylinder_m": 0.05}}
    message = refused_before_the_nlp(document)
    assert "lift_cylinder_m = 0.05 m cannot be reached" in message and '"lift": "lower"' in message


def test_the_reference_scenarios_pass_the_check() -> None:
    paths = sorted(SCENARIOS.glob("transport_*.json"))
    assert paths
    for path in paths:
        scenario = load_scenario_file(path)
        assert isinstance(scenario, TransportScenario)
        check_transport_scenario(scenario)


def test_the_feasible_random_scenarios_pass_the_check() -> None:
    for scenario in random_scenarios(20, seed=20261214):  # the slow test solves each of them
        check_transport_scenario(scenario)


def test_a_box_that_holds_a_solved_v_passes(reference_scenario: TransportScenario) -> None:
    """Soundness on a real solve: the tightest box around the solved path admits its own poses."""
    solution = api.optimize(reference_scenario)
    assert solution.status == "optimal" and solution.trajectory is not None
    x, y = np.array(solution.trajectory["x_m"]), np.array(solution.trajectory["y_m"])
    tight = TransportBounds(x_m=(float(x.min()), float(x.max())), y_m=(float(y.min()), float(y.max())))
    check_transport_scenario(reference_scenario.model_copy(update={"bounds": tight}))


def test_the_turning_radius_is_eq_43s_and_the_articulated_frames_geometry() -> None:
    machine = load_machine("reference-midsize")
    wheelbase, stop = machine.geometry.wheelbase_m, machine.steering.max_articulation_angle_rad
    radius = min_turning_radius_m(wheelbase, stop)
    assert radius == pytest.approx(wheelbase / (2.0 * math.tan(stop / 2.0)))
    assert 4.0 < radius < 5.0  # 4.46 m at the reference point for 40 degrees and a 3.25 m wheelbase
    # The model's own yaw rate per metre travelled (eq. 43) at the stops.
    model = transport_model(machine)
    state = np.zeros(model.state_count)
    state[model.index("engine_speed_rad_s")] = 150.0
    state[model.index("final_drive_speed_rad_s")] = 50.0
    state[model.index("steering_rad")] = stop
    values = {"payload_kg": 0.0, "gear_direction": 1.0, "lift_pumping": 1.0, "gear_ratio": 2.184}
    p = np.array([values[name] for name in model.parameter_names])
    x_dot = np.array(model.dynamics(state, np.zeros(model.control_count), p)).ravel()
    speed = math.hypot(x_dot[model.index("x_m")], x_dot[model.index("y_m")])
    assert speed / x_dot[model.index("heading_rad")] == pytest.approx(radius, rel=1e-9)
    # Unequal halves: the axle lines meet at the radii of Corke and Ridley's formula.
    front, rear, gamma = 1.4, 1.9, 0.6
    rear_axle, hinge = np.array([0.0, 0.0]), np.array([rear, 0.0])
    front_axle = hinge + front * np.array([math.cos(gamma), math.sin(gamma)])
    # The centre is on the rear axle line (x = 0) and on the front axle line.
    t = float(np.linalg.solve(np.column_stack([[0.0, 1.0], [math.sin(gamma), -math.cos(gamma)]]), front_axle)[1])
    centre = front_axle + t * np.array([-math.sin(gamma), math.cos(gamma)])
    assert np.linalg.norm(centre - front_axle) == pytest.approx(axle_turning_radius_m(front, rear, gamma))
    assert np.linalg.norm(centre - rear_axle) == pytest.approx(axle_turning_radius_m(rear, front, gamma))
    assert axle_turning_radius_m(front, rear, 0.0) == math.inf


def test_the_room_test_needs_a_box_and_a_turn() -> None:
    start, radius = PlanarPose(0.0, 0.0, 0.0), 4.46
    unbounded = (-math.inf, math.inf)
    quarter = PlanarPose(1.0, 0.5, math.pi / 2)
    assert unreachable_reason(start, quarter, MotionLimits(radius, UNBOUNDED_LEGS, unbounded, unbounded)) is None
    small = MotionLimits(radius, UNBOUNDED_LEGS, (-0.25, 1.25), (-0.5, 1.0))
    assert "does not fit" in (unreachable_reason(start, quarter, small) or "")
    # The same box passes a straight move, and a wide one passes the quarter turn.
    assert unreachable_reason(start, PlanarPose(1.0, 0.0, 0.0), small) is None
    wide = MotionLimits(radius, UNBOUNDED_LEGS, (-8.0, 8.0), (-8.0, 8.0))
    assert unreachable_reason(start, quarter, wide) is None
    # Headings a full turn apart are the same heading: no turn is needed.
    assert unreachable_reason(start, PlanarPose(1.0, 0.0, 2.0 * math.pi), small) is None


def test_a_long_turn_needs_its_arc_length() -> None:
    start = PlanarPose(0.0, 0.0, 0.0)
    unbounded = (-math.inf, math.inf)
    slow = MotionLimits(10.0, (Leg("reverse", 1.0, 1.0), Leg("forward", 1.0, 1.0)), unbounded, unbounded)
    # 1 m apart, but turning pi/2 at a 10 m radius takes 15.7 m; the legs cover 2 m.
    reason = unreachable_reason(start, PlanarPose(1.0, 0.0, math.pi / 2), slow) or ""
    assert "15.7 m of travel" in reason and "2.0 m" in reason
    assert unreachable_reason(start, PlanarPose(1.5, 0.0, 0.1), slow) is None
