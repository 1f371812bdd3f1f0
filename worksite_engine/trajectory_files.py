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

# Site positions are float64 from the solve to every file and are written in full (the shortest decimal that reads
# back to the same float64): a northing of 4,380,330 m then keeps 1e-9 m, where 7 significant digits kept 1 m
# (docs/formats.md, "Positions"). A column is a site position by its name: x_m, y_m, z_m, or one ending in them.
POSITION_NAMES = ("x_m", "y_m", "z_m")
POSITION_SUFFIXES = ("_x_m", "_y_m", "_z_m")


def is_position(name: str) -> bool:
    """Whether a column or field named ``name`` holds a site coordinate (kept in full float64)."""
    return name in POSITION_NAMES or name.endswith(POSITION_SUFFIXES)


def position_text(value: float) -> str:
    """A position as CSV text: its full float64 value (``repr``), whatever its magnitude."""
    return repr(float(value))


def table_csv(header: Sequence[str], rows: Iterable[Sequence[Any]], number_format: str | None = ".6g") -> str:
    """CSV text: a header row, then the rows; numbers in ``number_format`` (None: as they are), text as it is.

    Position columns (:func:`is_position`) are written in full float64 whatever ``number_format`` says.
    """
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(header)
    positions = [is_position(name) for name in header]
    for row in rows:
        writer.writerow(
            [
                value
                if number_format is None or isinstance(value, str)
                else position_text(value)
                if position
                else format(value, number_format)
                for value, position in zip(row, positions, strict=True)
            ]
        )
    return buffer.getvalue()


def columns_csv(columns: Mapping[str, Sequence[Any]]) -> str:
    """One row per sample of equally long named columns."""
    return table_csv(list(columns), zip(*columns.values(), strict=True))


# Stored and served trajectories keep 7 significant digits (float32's precision) in every column but the
# positions: 1e-6 s on a 10 s stage, 1e-5 rad on a heading, below IPOPT's tolerances and the 1 mm verification.
# It nearly halves the bytes a fleet system downloads. Positions are kept in full (``is_position``): their
# magnitude is the site's CRS's, not the machine's. The CSV keeps 6 (``table_csv``).
STORED_SIGNIFICANT_DIGITS = 7


def rounded_columns(
    columns: Mapping[str, Sequence[Any]], digits: int = STORED_SIGNIFICANT_DIGITS
) -> dict[str, list[Any]]:
    """The columns with every float rounded to ``digits`` significant digits; positions and other values unchanged."""
    spec = f".{digits}g"
    return {
        name: list(values)
        if is_position(name)
        else [float(format(value, spec)) if isinstance(value, float) else value for value in values]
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
