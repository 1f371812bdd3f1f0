"""The optimized six-stage cycle against the baseline, both replayed on the full-order model meeting the pile."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from api_schemas.evaluation import load_evaluation_file
from worksite_engine.baseline.scene import BaselineScene
from worksite_engine.cli import EXIT_BAD_INPUT, EXIT_OK, main
from worksite_engine.evaluation.cycle_evaluation import COMPARED_PHASES, cycle_scenario, evaluate_cycle_scenario
from worksite_engine.vehicle.params import load_machine

SCENARIO = Path(__file__).resolve().parents[2] / "scenarios" / "evaluation_reference.json"


@pytest.fixture(scope="module")
def evaluation():
    return evaluate_cycle_scenario(load_evaluation_file(SCENARIO))


def test_the_cycle_and_the_baseline_share_one_scene() -> None:
    machine, scene = load_machine("reference-midsize"), BaselineScene()
    scenario = cycle_scenario(machine, scene)
    reach = machine.geometry.bucket_reach_m
    # The cycle's approach (toe minus one reach) is where the baseline starts its dig ...
    assert scenario.pile.x_m - reach * math.cos(scenario.pile.heading_rad) == pytest.approx(scene.pile_x_m)
    assert scenario.pile.y_m - reach * math.sin(scenario.pile.heading_rad) == pytest.approx(scene.pile_y_m)
    # ... and the cycle dumps where the baseline does, 3 m short of the truck.
    assert (scenario.dump.x_m, scenario.dump.y_m) == pytest.approx((scene.dump_x_m, scene.dump_y_m))


def test_both_runs_dig_the_load_out_of_the_pile(evaluation) -> None:
    payload = evaluation.scenario.payload_kg
    assert evaluation.baseline_payload_kg >= payload
    assert evaluation.optimized_payload_kg >= payload
    assert evaluation.solution.status == "optimal"


def test_optimized_figures_are_the_replay_not_the_plan(evaluation) -> None:
    trace = evaluation.optimized.trace
    assert evaluation.optimized_fuel_g == pytest.approx(trace.states["fuel_g"][-1] - trace.states["fuel_g"][0])
    assert evaluation.optimized_fuel_g != pytest.approx(evaluation.solution.fuel_g, rel=1e-2)
    assert [label for label, _, _ in evaluation.rows()] == [*COMPARED_PHASES, "total"]


def test_the_plan_stands_beside_the_replay_phase_by_phase(evaluation) -> None:
    plan = evaluation.plan_by_phase_g()
    assert list(plan) == [*COMPARED_PHASES, "total"]
    assert plan["total"] == pytest.approx(evaluation.solution.fuel_g, rel=1e-9)
    assert all(value > 0.0 for value in plan.values())


def test_optimized_cycle_is_no_longer_than_the_baselines(evaluation) -> None:
    assert evaluation.optimized_time_s <= evaluation.baseline_time_s()
    assert 60.0 <= evaluation.baseline_fuel_g() <= 130.0


def test_optimized_cycle_saves_thirty_percent_on_the_full_order_model(evaluation) -> None:
    assert evaluation.saving_percent >= 30.0


def test_cli_writes_the_cycle_table(tmp_path: Path, capsys) -> None:
    assert main(["evaluate-cycle", "--scenario", str(SCENARIO), "--out", str(tmp_path)]) == EXIT_OK
    out = capsys.readouterr().out
    assert "whole cycle on the full-order model" in out and "payload dug" in out
    lines = (tmp_path / "cycle_evaluation.csv").read_text().splitlines()
    assert lines[0] == "row,baseline,optimized,benefit_percent,plan,replay_over_plan_percent"
    assert [line.split(",")[0] for line in lines[1:]] == [*COMPARED_PHASES, "total", "time_s", "payload_dug_kg"]


def test_an_unknown_machine_is_refused(tmp_path: Path, capsys) -> None:
    path = tmp_path / "bad.json"
    path.write_text('{"kind": "evaluation", "machine": "no-such-loader"}')
    assert main(["evaluate-cycle", "--scenario", str(path), "--out", str(tmp_path)]) == EXIT_BAD_INPUT
    assert "no-such-loader" in capsys.readouterr().err
