"""One built problem per machine, material and pile structure (issue 25): a face's shape is a parameter.

The faces here are 9-point polylines, a point count no other test uses, so the first solve builds their
problem and the build count is this module's own.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from api_schemas.cycle_scenario import CycleScenario
from api_schemas.scenario import parse_scenario
from worksite_engine.optimal_control import cycle_checks, cycle_guess, cycle_stages, loading_cycle
from worksite_engine.optimal_control.cycle_ladder import nearest_neighbour, neighbour_distance, solve_cycle
from worksite_engine.optimal_control.gears import planning_gears
from worksite_engine.optimal_control.problem import MultiStageProblem
from worksite_engine.optimal_control.solution import SolveRung
from worksite_engine.optimal_control.time_fuel import PROBLEM_PARAMETERS
from worksite_engine.vehicle.loading_cycle_model import pile_parameter_values

SCENARIOS = Path(__file__).resolve().parents[2] / "scenarios"
DISTANCES_M = [0.5 * k for k in range(9)]


def _face(heights_m: list[float], dump_y_m: float = -4.0) -> CycleScenario:
    document = json.loads((SCENARIOS / "cycle_reference.json").read_text())
    document["pile"] = {**document["pile"], "profile": "polyline", "distances_m": DISTANCES_M, "heights_m": heights_m}
    document["dump"] = {**document["dump"], "y_m": dump_y_m}
    scenario = parse_scenario(document)
    assert isinstance(scenario, CycleScenario)
    return scenario


# A straight 35-degree face, and a steeper concave one that flattens at 2.4 m: different cross-sections.
STRAIGHT = _face([round(d * math.tan(math.radians(35.0)), 3) for d in DISTANCES_M])
CONCAVE = _face([round(2.4 * math.tanh(1.2 * d / 2.4), 3) for d in DISTANCES_M])


@pytest.fixture(scope="module")
def solved() -> dict[str, object]:
    before = loading_cycle.build_count
    straight = solve_cycle(STRAIGHT)
    concave = solve_cycle(CONCAVE, neighbour=(STRAIGHT, straight))
    return {"builds": loading_cycle.build_count - before, "straight": straight, "concave": concave}


def test_two_faces_with_different_cross_sections_share_one_built_problem(solved: dict) -> None:
    straight, concave = solved["straight"], solved["concave"]
    assert straight.verified and concave.verified
    assert solved["builds"] == 1
    assert concave.construction_time_s == 0.0  # the second face built nothing
    # The shapes are really different problems: the dig differs, so the cost does.
    assert abs(straight.raw.cost - concave.raw.cost) > 1e-3 * straight.raw.cost


def test_a_face_is_seeded_from_its_solved_neighbour_before_any_guess(solved: dict) -> None:
    assert solved["straight"].rung is SolveRung.GEOMETRIC_GUESS  # nothing solved before it
    assert solved["concave"].rung is SolveRung.NEIGHBOUR


def test_the_shape_as_parameters_gives_what_the_shape_as_structure_gives(solved: dict) -> None:
    # A second formulation: the concave face's shape fixed in the NLP's expressions (the layout before
    # issue 25), solved cold from the same geometric guess as the parametric problem solved cold.
    scenario = CONCAVE
    _machine, setting, where = cycle_checks.check_cycle_scenario(scenario)
    built = loading_cycle.build_cycle_problem(scenario)
    model = loading_cycle.cycle_problem(scenario)[0].model
    stages = cycle_stages.cycle_stages(model, scenario, setting.profile)
    fixed = MultiStageProblem(
        stages, scenario.mesh.collocation_degree, built.settings, shared_parameters=PROBLEM_PARAMETERS
    )
    start, ends = cycle_stages.boundary_conditions(scenario, where)
    guess = cycle_guess.initial_guess(stages, start, ends, where, setting.profile)
    pose = (scenario.dump.x_m, scenario.dump.y_m, scenario.dump.heading_rad)
    dump = dict(zip(cycle_stages.DUMP_PARAMETERS, pose, strict=True))
    gears = [
        {**g, **dump} if cycle_stages.DUMP_PARAMETERS[0] in s.solve_parameters else g
        for s, g in zip(stages, planning_gears(model.machine, stages), strict=True)
    ]
    parameters = cycle_stages.cycle_parameters(scenario)
    as_structure = fixed.solve(start, ends, parameters, guess, bounds_from=stages, stage_parameters=gears)
    as_parameters = built.solve(
        start,
        ends,
        {**parameters, **pile_parameter_values(setting)},
        guess,
        bounds_from=stages,
        stage_parameters=gears,
    )
    assert as_structure.converged and as_parameters.converged
    assert as_parameters.cost == pytest.approx(as_structure.cost, rel=1e-6)
    durations = [v.duration_s for v in as_parameters.stages]
    assert np.allclose(durations, [v.duration_s for v in as_structure.stages], rtol=1e-4)


def test_the_nearest_neighbour_is_the_same_face_with_the_nearer_dump() -> None:
    near, far = _face(CONCAVE.pile.heights_m, dump_y_m=-5.0), _face(CONCAVE.pile.heights_m, dump_y_m=-9.0)
    assert neighbour_distance(CONCAVE, near) < neighbour_distance(CONCAVE, far)
    assert neighbour_distance(CONCAVE, STRAIGHT) > 0.0
    assert neighbour_distance(CONCAVE, loading_cycle_reference()) == math.inf  # another structure
    # Unverified solves are never a neighbour; with none verified there is none.
    assert nearest_neighbour(CONCAVE, []) is None


def loading_cycle_reference() -> CycleScenario:
    scenario = parse_scenario(json.loads((SCENARIOS / "cycle_reference.json").read_text()))
    assert isinstance(scenario, CycleScenario)
    return scenario


@pytest.mark.parametrize("face", ["straight", "concave"])
def test_the_objective_as_stage_data_is_eq_118_over_the_solved_durations_and_fuel(solved: dict, face: str) -> None:
    # A second formulation of the objective the stages list as data: eq. 118 summed by hand from the solution's
    # durations and fuel, with the scenario's normalized weights.
    solution = solved[face]
    weights = cycle_stages.cycle_parameters(STRAIGHT if face == "straight" else CONCAVE)
    by_hand = weights["weight_time"] * solution.cycle_time_s + weights["weight_fuel"] * solution.fuel_g
    assert solution.raw.cost == pytest.approx(by_hand, rel=1e-12)
    assert set(solution.raw.cost_terms) == {"time_s", "fuel_g"}
    assert solution.raw.cost_terms["time_s"] == pytest.approx(weights["weight_time"] * solution.cycle_time_s, rel=1e-12)
    assert sum(solution.raw.cost_terms.values()) == pytest.approx(solution.raw.cost, rel=1e-12)
