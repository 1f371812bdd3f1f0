"""The ``worksite`` command: outputs, exit codes and refusals of bad input."""

from __future__ import annotations

import csv
import json
import subprocess
import sys
from pathlib import Path

import pytest

from worksite_engine.cli import EXIT_BAD_INPUT, EXIT_OK, EXIT_SOLVE_FAILED, main

SOLUTION_KEYS = {
    "status",
    "message",
    "cycle_time_s",
    "fuel_g",
    "solve_time_s",
    "iterations",
    "stages",
    "trajectory",
    "verification",
}
TRAJECTORY_KEYS = {
    "t_s", "x_m", "y_m", "heading_rad", "speed_m_s", "steering_rad", "engine_speed_rad_s", "lift_cylinder_m",
    "fuel_rate_g_s", "fuel_injection_mg_per_cycle", "steering_rate_rad_s", "lift_cylinder_accel_m_s2",
    "brake_torque_n_m",
}  # fmt: skip


def write(tmp_path: Path, document: object, name: str = "scenario.json") -> Path:
    path = tmp_path / name
    path.write_text(document if isinstance(document, str) else json.dumps(document))
    return path


def test_optimize_writes_solution_and_trajectory(tmp_path: Path, reference_document: dict, capsys) -> None:
    out = tmp_path / "out"
    code = main(["optimize", "--scenario", str(write(tmp_path, reference_document)), "--out", str(out)])
    printed = capsys.readouterr().out
    assert code == EXIT_OK
    assert "cycle time" in printed and "reverse" in printed and "forward" in printed
    solution = json.loads((out / "solution.json").read_text())
    assert SOLUTION_KEYS <= set(solution)
    assert solution["status"] == "optimal"
    assert TRAJECTORY_KEYS <= set(solution["trajectory"])
    assert [s["name"] for s in solution["stages"]] == ["reverse", "forward"]
    assert solution["verification"]["passed"] is True
    with (out / "trajectory.csv").open() as handle:
        rows = list(csv.DictReader(handle))
    assert TRAJECTORY_KEYS <= set(rows[0])
    assert len(rows) == len(solution["trajectory"]["t_s"])
    assert float(rows[-1]["x_m"]) == pytest.approx(0.0, abs=1e-4)
    assert min(float(r["speed_m_s"]) for r in rows if r["stage"] == "reverse") < 0


@pytest.mark.parametrize(
    ("document", "expected"),
    [
        ("{not json", "not valid JSON"),
        ({"kind": "transport", "machine": "reference-midsize"}, "payload_kg"),
        ({"kind": "digging"}, "kind"),
    ],
)
def test_malformed_scenarios_are_refused(tmp_path: Path, document: object, expected: str, capsys) -> None:
    code = main(["optimize", "--scenario", str(write(tmp_path, document)), "--out", str(tmp_path / "out")])
    assert code == EXIT_BAD_INPUT
    assert expected in capsys.readouterr().err
    assert not (tmp_path / "out").exists()


def test_each_bad_field_is_named_with_its_path(tmp_path: Path, reference_document: dict, capsys) -> None:
    document = json.loads(json.dumps(reference_document))
    document["end"]["x_m"] = "far away"
    document["start"]["heading_rad"] = float("nan")
    document["weights"]["tme"] = 3
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(document))  # json writes NaN as the literal NaN, which Python reads back
    assert main(["optimize", "--scenario", str(path)]) == EXIT_BAD_INPUT
    err = capsys.readouterr().err
    assert "end.x_m" in err and "start.heading_rad" in err and "weights.tme" in err


def test_unknown_machine_is_refused_with_the_known_ones(tmp_path: Path, reference_document: dict, capsys) -> None:
    document = {**reference_document, "machine": "bulldozer-9000"}
    assert main(["optimize", "--scenario", str(write(tmp_path, document))]) == EXIT_BAD_INPUT
    err = capsys.readouterr().err
    assert "bulldozer-9000" in err and "reference-midsize" in err


def test_end_pose_outside_the_site_bounds_is_refused(tmp_path: Path, reference_document: dict, capsys) -> None:
    # The default bounds follow the poses; a site that gives its own is held to them.
    document = {**reference_document, "end": {**reference_document["end"], "x_m": 50.0}, "bounds": {"x_m": [-4, 10]}}
    assert main(["optimize", "--scenario", str(write(tmp_path, document))]) == EXIT_BAD_INPUT
    assert "end.x_m" in capsys.readouterr().err


def test_a_pose_too_far_to_reach_is_refused_naming_it(tmp_path: Path, reference_document: dict, capsys) -> None:
    document = {**reference_document, "end": {**reference_document["end"], "y_m": 500.0}}
    out = tmp_path / "out"
    assert main(["optimize", "--scenario", str(write(tmp_path, document)), "--out", str(out)]) == EXIT_BAD_INPUT
    assert "the end pose (0.0, 500.0) m heading 1.571 rad cannot be reached" in capsys.readouterr().err
    assert not (out / "solution.json").exists()


def test_overload_is_refused(tmp_path: Path, reference_document: dict, capsys) -> None:
    document = {**reference_document, "payload_kg": 40000}
    assert main(["optimize", "--scenario", str(write(tmp_path, document))]) == EXIT_BAD_INPUT
    assert "rated payload" in capsys.readouterr().err


def test_unreachable_end_pose_exits_non_zero_with_a_reason(tmp_path: Path, reference_document: dict, capsys) -> None:
    # Within the reachability check's reach (top speed throughout), but not once the loader accelerates.
    document = {**reference_document, "end": {**reference_document["end"], "y_m": 200.0}}
    document["solver"] = {"max_iterations": 60}
    out = tmp_path / "out"
    assert main(["optimize", "--scenario", str(write(tmp_path, document)), "--out", str(out)]) == EXIT_SOLVE_FAILED
    solution = json.loads((out / "solution.json").read_text())
    assert solution["status"] == "failed" and solution["trajectory"] is None
    assert not (out / "trajectory.csv").exists()
    assert "failed" in capsys.readouterr().out


def test_pareto_writes_a_monotone_curve(tmp_path: Path, reference_document: dict, capsys) -> None:
    out = tmp_path / "pareto"
    code = main(
        [
            "pareto",
            "--scenario",
            str(write(tmp_path, reference_document)),
            "--out",
            str(out),
            "--time-weights",
            "10,100,400",
        ]
    )
    assert code == EXIT_OK
    assert "monotone (less time costs more fuel): yes" in capsys.readouterr().out
    curve = json.loads((out / "pareto.json").read_text())
    assert curve["monotone"] is True and len(curve["points"]) == 3
    assert (out / "pareto.csv").read_text().startswith("weight_time,")


CONSOLE_SCRIPT = Path(sys.executable).with_name("worksite")


@pytest.mark.skipif(not CONSOLE_SCRIPT.exists(), reason="console script not installed (pip install -e .)")
def test_console_script_is_installed(tmp_path: Path) -> None:
    result = subprocess.run([str(CONSOLE_SCRIPT), "machines"], capture_output=True, text=True, check=False)
    assert result.returncode == 0 and "reference-midsize" in result.stdout
    missing = subprocess.run(
        [sys.executable, "-m", "worksite_engine.cli", "optimize", "--scenario", str(tmp_path / "none.json")],
        capture_output=True, text=True, check=False,
    )  # fmt: skip
    assert missing.returncode == EXIT_BAD_INPUT and "cannot read scenario file" in missing.stderr


COMMANDS = Path(__file__).resolve().parents[2] / "scenarios" / "commands" / "loading_cycle.csv"


def test_simulate_writes_state_and_output_trajectories(tmp_path: Path, capsys) -> None:
    short = tmp_path / "short.csv"
    lines = COMMANDS.read_text().splitlines()
    kept = [lines[0]] + [row for row in lines[1:] if float(row.split(",")[0]) <= 6.0]
    kept.append("8.0," + kept[-1].split(",", 1)[1])  # hold the last commands to t = 8 s
    short.write_text("\n".join(kept) + "\n")
    out = tmp_path / "sim"
    code = main(["simulate", "--inputs", str(short), "--out", str(out), "--model", "reduced"])
    assert code == EXIT_OK
    assert "real time" in capsys.readouterr().out
    with (out / "simulation.csv").open() as handle:
        rows = list(csv.DictReader(handle))
    assert float(rows[-1]["t_s"]) == pytest.approx(8.0)
    assert {"engine_speed_rad_s", "vehicle_speed_m_s", "fuel_g", "lift_cylinder_m", "gear"} <= set(rows[0])
    document = json.loads((out / "simulation.json").read_text())
    assert document["model"] == "reduced-order" and len(document["columns"]["t_s"]) == len(rows)


def test_simulate_refuses_a_bad_command_with_signal_and_time(tmp_path: Path, capsys) -> None:
    bad = tmp_path / "bad.csv"
    bad.write_text(
        "t_s,throttle,brake,gear,lift_valve,tilt_valve,steering_wheel_speed_rad_s\n"
        "0,0.5,0,1,0,0,0\n"
        "2.5,0.5,0,1,1.4,0,0\n"
        "4,0.5,0,1,0,0,0\n"
    )
    assert main(["simulate", "--inputs", str(bad), "--out", str(tmp_path / "o")]) == EXIT_BAD_INPUT
    err = capsys.readouterr().err
    assert "lift_valve" in err and "t = 2.5 s" in err


def test_steering_past_the_articulation_stops_is_refused(tmp_path: Path, reference_document: dict, capsys) -> None:
    # The report's +-pi/4 is wider than the reference machine's 40-degree frame; the plan must not ask for it.
    bounds = {**reference_document.get("bounds", {}), "steering_rad": [-0.785, 0.785]}
    document = {**reference_document, "bounds": bounds}
    assert main(["optimize", "--scenario", str(write(tmp_path, document))]) == EXIT_BAD_INPUT
    assert "articulation stops" in capsys.readouterr().err
