"""Baseline against optimized transport, replayed on the full-order model and the testbed."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from api_schemas.evaluation import load_evaluation_file
from worksite_engine.cli import EXIT_BAD_INPUT, main
from worksite_engine.evaluation.transport_evaluation import COLUMNS, NOT_OPTIMIZED, TESTBED_DIVERGED, evaluate_scenario

SCENARIO = Path(__file__).resolve().parents[2] / "scenarios" / "evaluation_reference.json"


@pytest.fixture(scope="module")
def evaluation():
    return evaluate_scenario(load_evaluation_file(SCENARIO))


def test_table_has_the_reports_rows_and_columns(evaluation) -> None:
    rows = dict(evaluation.rows())
    assert list(rows) == [
        "baseline simulation (g)",
        "baseline testbed (g)",
        "optimized simulation (g)",
        "optimized testbed (g)",
        "benefit, simulation (%)",
    ]
    assert all(len(cells) == len(COLUMNS) for cells in rows.values())
    assert rows["optimized simulation (g)"][3] == NOT_OPTIMIZED  # digging is not optimized yet
    loaded, empty, total = rows["baseline simulation (g)"][:3]
    assert total == pytest.approx(loaded + empty)


def test_optimized_rows_are_replays_not_the_optimizers_own_figures(evaluation) -> None:
    for phase in (evaluation.loaded, evaluation.empty):
        assert phase.solution.status == "optimal"
        assert phase.fuel_g != pytest.approx(phase.solution.fuel_g, rel=1e-3)
        assert phase.fuel_g == pytest.approx(phase.run.trace.states["fuel_g"][-1] - phase.run.trace.states["fuel_g"][0])


def test_optimized_transport_keeps_within_the_baselines_time(evaluation) -> None:
    rows = dict(evaluation.rows())
    assert evaluation.loaded.duration_s <= evaluation.baseline_duration_s("loaded")
    assert evaluation.empty.duration_s <= evaluation.baseline_duration_s("empty")
    assert 60.0 <= rows["baseline simulation (g)"][4] <= 130.0


def test_optimized_transport_saves_a_quarter_of_the_fuel(evaluation) -> None:
    rows = dict(evaluation.rows())
    baseline, optimized = rows["baseline simulation (g)"], rows["optimized simulation (g)"]
    # Issue 4: at least 25 % over the transport phases (report: 30-52 %).
    assert optimized[2] <= 0.75 * baseline[2]


def test_a_bad_evaluation_file_is_refused(tmp_path: Path, capsys) -> None:
    path = tmp_path / "bad.json"
    path.write_text(json.dumps({"kind": "evaluation", "scene": {"payload_kg": -5}}))
    assert main(["evaluate", "--scenario", str(path), "--out", str(tmp_path)]) == EXIT_BAD_INPUT
    assert "scene.payload_kg" in capsys.readouterr().err


def test_testbed_tracks_baseline_and_optimized_operating_points(evaluation) -> None:
    # Issue 4: under 5 % RMSE for engine speed and load torque; ILC lowers the torque error over the runs.
    for replay in (evaluation.baseline_testbed, evaluation.loaded.testbed, evaluation.empty.testbed):
        runs = replay.result.runs
        assert runs[-1].speed_rmse_pct < 5.0 and runs[-1].torque_rmse_pct < 5.0
        assert runs[-1].torque_rmse_pct < runs[0].torque_rmse_pct
        assert 0.0 <= replay.outside_envelope_fraction < 1.0


@pytest.mark.slow
def test_a_phase_the_testbed_cannot_follow_keeps_its_simulated_rows(tmp_path: Path, capsys) -> None:
    # At the report's time weight 100 the loaded plan lugs the testbed engine to ~70 rad/s and its
    # tracking diverges; the evaluation still reports the simulation, and says why the testbed cells are empty.
    document = json.loads(SCENARIO.read_text())
    document["weights"] = {"time": 100.0, "fuel": 1.0}
    path = tmp_path / "time_weight_100.json"
    path.write_text(json.dumps(document))
    evaluation = evaluate_scenario(load_evaluation_file(path))
    assert evaluation.loaded.testbed is None and "diverged" in evaluation.loaded.testbed_failure
    rows = dict(evaluation.rows())
    assert rows["optimized testbed (g)"][0] == TESTBED_DIVERGED
    assert rows["optimized testbed (g)"][2] == TESTBED_DIVERGED
    assert isinstance(rows["optimized simulation (g)"][0], float)
    assert isinstance(rows["benefit, simulation (%)"][2], float)
