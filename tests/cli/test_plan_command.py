"""``worksite plan --site FILE``: the plan's files from a site file, refusals with exit 2, solver stops with exit 1."""

from __future__ import annotations

import csv
import json
from pathlib import Path

from tests.scheduling.plan_factories import MOUND_SITE, plan_request_document
from worksite_engine.cli import EXIT_BAD_INPUT, EXIT_OK, EXIT_SOLVE_FAILED, main
from worksite_engine.site.synthetic_site import esri_ascii_text


def site_file(folder: Path, **changes: object) -> Path:
    (folder / "terrain.asc").write_text(esri_ascii_text(MOUND_SITE.terrain()))
    (folder / "design.asc").write_text(esri_ascii_text(MOUND_SITE.design()))
    document = {**plan_request_document(), "terrain": {"path": "terrain.asc"}, "design": {"path": "design.asc"}}
    document.update(changes)
    path = folder / "site.json"
    path.write_text(json.dumps(document))
    return path


def test_plan_writes_the_plan_its_cycles_paths_and_trajectories(tmp_path: Path, capsys) -> None:
    out = tmp_path / "out"
    assert main(["plan", "--site", str(site_file(tmp_path)), "--out", str(out), "--workers", "1"]) == EXIT_OK
    printed = capsys.readouterr().out
    assert "plan       planned:" in printed and "simulated plan" in printed
    plan = json.loads((out / "plan.json").read_text())
    rows = list(csv.DictReader((out / "plan_cycles.csv").open()))
    assert len(rows) == plan["totals"]["cycle_count"] > 0
    paths = json.loads((out / "paths.geojson").read_text())
    assert len(paths["features"]) == len(rows) and paths["features"][0]["geometry"]["coordinates"]
    trajectory = next((out / "trajectories").glob("*.csv")).read_text().splitlines()
    assert trajectory[0].startswith("t_s,cycle,stage,x_m,y_m") and len(trajectory) > 100
    # A second run finds every cycle in the cache: nothing is solved again, and the plan is the same.
    assert main(["plan", "--site", str(site_file(tmp_path)), "--out", str(out), "--workers", "1"]) == EXIT_OK
    assert json.loads((out / "plan.json").read_text())["totals"] == plan["totals"]


def test_bad_site_files_exit_2_with_a_sentence(tmp_path: Path, capsys) -> None:
    bad = site_file(tmp_path, fleet=[])
    assert main(["plan", "--site", str(bad), "--out", str(tmp_path / "out")]) == EXIT_BAD_INPUT
    assert "fleet" in capsys.readouterr().err
    too_much = site_file(tmp_path, goals=[{"goal_id": "G", "region_id": "C1", "dump_ids": ["T"], "tonnes": 1e6}])
    assert main(["plan", "--site", str(too_much), "--out", str(tmp_path / "out")]) == EXIT_BAD_INPUT
    assert "cut region C1 holds" in capsys.readouterr().err
    missing = site_file(tmp_path, design={"path": "nowhere.asc"})
    assert main(["plan", "--site", str(missing), "--out", str(tmp_path / "out")]) == EXIT_BAD_INPUT
    assert "cannot read" in capsys.readouterr().err


def test_a_plan_the_safety_net_stops_exits_1_stores_nothing_and_the_next_run_plans_it(tmp_path: Path, capsys) -> None:
    """The safety limit is set tiny on the command line (rather than by loading the machine): the stop is
    the solver's failure (exit 1, never 2), its sentence blames nothing in the site file, nothing of it
    is stored, and the same command without the tiny limit then plans from the same cache folder."""
    site, out = site_file(tmp_path), tmp_path / "out"
    command = ["plan", "--site", str(site), "--out", str(out), "--workers", "1"]
    assert main([*command, "--solve-safety-s", "0.001"]) == EXIT_SOLVE_FAILED
    err = capsys.readouterr().err
    assert "worksite: the optimizer failed: the optimizer was stopped by its wall-clock safety limit" in err, err
    assert "too busy" in err and "add candidates" not in err and "has no candidate cycle" not in err
    assert not list((out / "cycle_costs").glob("*.json")), "a stopped solve is never stored"
    assert not (out / "plan.json").exists()
    assert main(command) == EXIT_OK
    assert json.loads((out / "plan.json").read_text())["status"] == "planned"
    assert list((out / "cycle_costs").glob("*.json")), "the next run's solves are stored"
