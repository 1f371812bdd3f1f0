"""Trajectory files: ``solution.json`` and ``trajectory.csv``, the formats engineers download.

``solution.json`` is :class:`api_schemas.solution.TransportSolution` as JSON.
``trajectory.csv`` has one row per time point and one column per signal, the
unit in each column name (``t_s``, ``x_m``, ``speed_m_s`` ...); ``stage`` names
the stage a row belongs to.
"""

from __future__ import annotations

import csv
import io
import json
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

from api_schemas.solution import ParetoCurve, TransportSolution
from worksite_engine.vehicle.machine_simulation import MachineTrace


def table_csv(header: Sequence[str], rows: Iterable[Sequence[Any]], number_format: str | None = ".6g") -> str:
    """CSV text: a header row, then the rows; numbers in ``number_format`` (None: as they are), text as it is."""
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(header)
    for row in rows:
        writer.writerow(
            [
                value if number_format is None or isinstance(value, str) else format(value, number_format)
                for value in row
            ]
        )
    return buffer.getvalue()


def columns_csv(columns: Mapping[str, Sequence[Any]]) -> str:
    """One row per sample of equally long named columns."""
    return table_csv(list(columns), zip(*columns.values(), strict=True))


# Stored and served trajectories keep 7 significant digits (float32's precision): 0.1 mm on a 100 m site,
# 1e-6 s on a 10 s stage, below IPOPT's tolerances and the 1 mm verification. It halves the bytes a fleet
# system downloads (4.2 -> 2.1 MB for 10,000 points). The CSV keeps 6 (``table_csv``).
STORED_SIGNIFICANT_DIGITS = 7


def rounded_columns(
    columns: Mapping[str, Sequence[Any]], digits: int = STORED_SIGNIFICANT_DIGITS
) -> dict[str, list[Any]]:
    """The columns with every float rounded to ``digits`` significant digits; other values unchanged."""
    spec = f".{digits}g"
    return {
        name: [float(format(value, spec)) if isinstance(value, float) else value for value in values]
        for name, values in columns.items()
    }


def trajectory_csv(solution: TransportSolution) -> str:
    if solution.trajectory is None:
        raise ValueError(f"no trajectory to write: {solution.message}")
    return columns_csv(solution.trajectory)


def write_solution(solution: TransportSolution, out_dir: Path) -> list[Path]:
    """Write solution.json always, and trajectory.csv when there is a trajectory."""
    out_dir.mkdir(parents=True, exist_ok=True)
    written = [out_dir / "solution.json"]
    written[0].write_text(solution.model_dump_json(indent=2), encoding="utf-8")
    if solution.trajectory is not None:
        path = out_dir / "trajectory.csv"
        path.write_text(trajectory_csv(solution), encoding="utf-8")
        written.append(path)
    return written


def pareto_csv(curve: ParetoCurve) -> str:
    rows = [(p.weight_time, p.weight_fuel, p.status, p.cycle_time_s, p.fuel_g) for p in curve.points]
    return table_csv(["weight_time", "weight_fuel", "status", "cycle_time_s", "fuel_g"], rows, number_format=None)


def write_pareto(curve: ParetoCurve, out_dir: Path) -> list[Path]:
    out_dir.mkdir(parents=True, exist_ok=True)
    json_path, csv_path = out_dir / "pareto.json", out_dir / "pareto.csv"
    json_path.write_text(curve.model_dump_json(indent=2), encoding="utf-8")
    csv_path.write_text(pareto_csv(curve), encoding="utf-8")
    return [json_path, csv_path]


def simulation_columns(trace: MachineTrace) -> dict[str, list[float]]:
    columns: dict[str, list[float]] = {"t_s": trace.t_s.tolist(), "gear": trace.gear.astype(float).tolist()}
    columns.update({name: values.tolist() for name, values in trace.states.items()})
    columns.update({name: values.tolist() for name, values in trace.outputs.items()})
    return columns


def write_simulation(trace: MachineTrace, machine_id: str, out_dir: Path) -> list[Path]:
    """simulation.csv (one row per control step, units in the column names) and simulation.json."""
    out_dir.mkdir(parents=True, exist_ok=True)
    columns = simulation_columns(trace)
    csv_path, json_path = out_dir / "simulation.csv", out_dir / "simulation.json"
    csv_path.write_text(columns_csv(columns), encoding="utf-8")
    document = {"model": trace.model, "machine": machine_id, "wall_time_s": trace.wall_time_s, "columns": columns}
    json_path.write_text(json.dumps(document), encoding="utf-8")
    return [csv_path, json_path]
