"""The solver cache: a compiled NLP library solves exactly the problem it was compiled from."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from api_schemas.scenario import TransportScenario, parse_scenario
from worksite_engine.optimal_control import transport
from worksite_engine.optimal_control.compiled_solvers import SolverCacheError, cache_mode
from worksite_engine.optimal_control.problem import MultiStageProblem
from worksite_engine.optimal_control.time_fuel import PROBLEM_PARAMETERS
from worksite_engine.optimal_control.transport_guess import v_stage_guess

SCENARIOS = Path(__file__).resolve().parents[2] / "scenarios"


def _small_problem(scenario: TransportScenario) -> MultiStageProblem:
    # A coarse mesh keeps the compile to seconds; the cache treats any structure alike.
    model = transport.machine_transport_model(scenario.machine)
    stages = transport.scenario_stages(model, scenario)
    return MultiStageProblem(stages, 2, transport.solver_settings(scenario), shared_parameters=PROBLEM_PARAMETERS)


def _solve(problem: MultiStageProblem, scenario: TransportScenario) -> tuple[bool, float, int]:
    start, ends = transport.boundary_conditions(scenario)
    stages = transport.scenario_stages(problem.stages[0].model, scenario)
    guess = v_stage_guess(stages, start, ends[-1])
    gears = [{"gear_ratio": problem.stages[0].model.machine.driveline.turbine_to_final_drive_ratio}] * 2
    parameters = {"payload_kg": scenario.payload_kg, "weight_time": 100.0, "weight_fuel": 1.0}
    raw = problem.solve(start, ends, parameters, guess, bounds_from=stages, stage_parameters=gears)
    return raw.converged, raw.cost, raw.iterations


def test_a_compiled_library_is_found_by_the_next_build_and_solves_alike(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    scenario = parse_scenario(json.loads((SCENARIOS / "transport_reference.json").read_text()))
    assert isinstance(scenario, TransportScenario)
    scenario = scenario.model_copy(update={"mesh": scenario.mesh.model_copy(update={"intervals_per_stage": 8})})
    monkeypatch.setenv("WORKSITE_SOLVER_CACHE_DIR", str(tmp_path))
    monkeypatch.setenv("WORKSITE_SOLVER_CACHE", "off")
    expanded = _small_problem(scenario)
    assert not expanded.compiled
    monkeypatch.setenv("WORKSITE_SOLVER_CACHE", "compile")
    compiling = _small_problem(scenario)
    assert compiling.compiled and len(list(tmp_path.glob("nlp_*.so"))) == 1
    monkeypatch.setenv("WORKSITE_SOLVER_CACHE", "use")
    loaded = _small_problem(scenario)
    assert loaded.compiled and loaded.construction_time_s < expanded.construction_time_s
    converged, cost, iterations = _solve(expanded, scenario)
    assert converged
    again = _solve(loaded, scenario)
    assert again[0] and again[1] == pytest.approx(cost, rel=1e-9) and again[2] == iterations


def test_a_changed_problem_does_not_find_the_old_library(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    scenario = parse_scenario(json.loads((SCENARIOS / "transport_reference.json").read_text()))
    assert isinstance(scenario, TransportScenario)
    monkeypatch.setenv("WORKSITE_SOLVER_CACHE_DIR", str(tmp_path))
    monkeypatch.setenv("WORKSITE_SOLVER_CACHE", "compile")
    coarse = scenario.model_copy(update={"mesh": scenario.mesh.model_copy(update={"intervals_per_stage": 6})})
    _small_problem(coarse)
    monkeypatch.setenv("WORKSITE_SOLVER_CACHE", "use")
    finer = scenario.model_copy(update={"mesh": scenario.mesh.model_copy(update={"intervals_per_stage": 7})})
    assert not _small_problem(finer).compiled


def test_a_bad_cache_setting_is_refused_by_name(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("WORKSITE_SOLVER_CACHE", "sometimes")
    with pytest.raises(SolverCacheError, match="WORKSITE_SOLVER_CACHE"):
        cache_mode()
