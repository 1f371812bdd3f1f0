"""The report's cycle placed at the origin and on a UTM site (issue 24): what translation invariance compares.

The UTM placement is the West Bijou gully survey's (EPSG:32613, tests/data/terrain/landlab_west_bijou_gully.asc,
south-west corner (559705, 4380220)): the pile at (559740, 4380330), the truck 14 m east and 4 m south of it.
The shift is in whole metres, so the scene in the pile's frame is the same to the bit at both places.
"""

from __future__ import annotations

import csv
import io
import json
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

REPO = Path(__file__).resolve().parents[1]
SHIFT_M = (559_740.0, 4_380_330.0)
GULLY_CORNER_M = (559_705, 4_380_220)
MILLIMETRE_M = 1.0e-3
POSITION_COLUMNS = ("x_m", "y_m")


def cycle_document(dx_m: float = 0.0, dy_m: float = 0.0) -> dict[str, Any]:
    """scenarios/cycle_reference.json with its pile and truck moved by (dx, dy)."""
    document: dict[str, Any] = json.loads((REPO / "scenarios" / "cycle_reference.json").read_text())
    for part in ("pile", "dump"):
        document[part] = {**document[part], "x_m": document[part]["x_m"] + dx_m, "y_m": document[part]["y_m"] + dy_m}
    return document


def gully_asc(dx_m: int = 0, dy_m: int = 0) -> bytes:
    """The gully survey, its corner moved by whole metres (the same ground on a local grid)."""
    text = (REPO / "tests" / "data" / "terrain" / "landlab_west_bijou_gully.asc").read_text()
    lines = text.splitlines(keepends=True)
    for k, line in enumerate(lines[:6]):
        key = line.split()[0].lower()
        if key in ("xllcorner", "yllcorner"):
            corner = GULLY_CORNER_M[0] + dx_m if key == "xllcorner" else GULLY_CORNER_M[1] + dy_m
            lines[k] = f"{line.split()[0]} {corner}\n"
    return "".join(lines).encode()


def csv_columns(text: str) -> dict[str, list[str]]:
    rows = list(csv.DictReader(io.StringIO(text)))
    return {name: [row[name] for row in rows] for name in rows[0]}


def assert_shifted(
    here: Mapping[str, Sequence[Any]],
    there: Mapping[str, Sequence[Any]],
    shift_m: tuple[float, float] = SHIFT_M,
    positions: Sequence[tuple[str, int]] = (("x_m", 0), ("y_m", 1)),
    signal_tolerance: float = 1e-9,
) -> None:
    """``there`` is ``here`` moved by ``shift_m``: positions to 1 mm, every other number equal, text identical.

    ``positions`` names each position column and its axis (0: x, 1: y). Values may be text (CSV).
    """
    assert list(here) == list(there)
    axes = dict(positions)
    for name in here:
        a, b = list(here[name]), list(there[name])
        assert len(a) == len(b), name
        if a and isinstance(a[0], str) and not _numeric(a[0]):
            assert a == b, name
            continue
        a_values, b_values = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
        if name in axes:
            error = np.max(np.abs(b_values - shift_m[axes[name]] - a_values))
            assert error <= MILLIMETRE_M, f"{name} is off by {error:.2e} m after the shift"
        else:
            np.testing.assert_allclose(b_values, a_values, rtol=signal_tolerance, atol=signal_tolerance, err_msg=name)


def _numeric(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def plan_document(key: str, solution: Mapping[str, Any], dx_m: float, dy_m: float) -> dict[str, Any]:
    """A finished plan of two cycles of one loader on the cycle ``solution`` (stored under ``key``), moved by (dx, dy).

    Only what the plan's downloads read is filled in; the numbers are the solution's own.
    """
    trajectory = solution["trajectory"]
    cycle_s = float(trajectory["t_s"][-1])
    pile = {"x_m": dx_m, "y_m": dy_m, "heading_rad": 3.14159}
    dump = {"x_m": 14.0 + dx_m, "y_m": -4.0 + dy_m, "heading_rad": 1.5708}
    cycles = [
        {
            "vehicle_id": "L1",
            "order": order,
            "candidate_id": "C1-T1",
            "face_id": "C1",
            "dump_id": "T1",
            "start_s": order * cycle_s,
            "end_s": (order + 1) * cycle_s,
            "dig_pose": pile,
            "dump_pose": dump,
            "tonnes": 1.5,
            "cycle_time_s": cycle_s,
            "fuel_g": float(solution["fuel_g"]),
            "cost": 1.0,
            "trajectory_key": key,
        }
        for order in (0, 1)
    ]
    vehicle = {
        "vehicle_id": "L1",
        "machine_model": "reference-midsize",
        "cycle_count": 2,
        "tonnes": 3.0,
        "cycle_hours": 2 * cycle_s / 3600,
        "move_hours": 0.0,
        "wait_hours": 0.0,
        "fuel_l": 0.0,
        "cost": 2.0,
        "machine_cost": 1.0,
        "operator_cost": 1.0,
        "fuel_cost": 0.0,
        "events": [],
    }
    candidate = {
        "candidate_id": "C1-T1",
        "face_id": "C1",
        "dump_id": "T1",
        "machine_model": "reference-midsize",
        "payload_kg": 1500.0,
        "status": "priced",
        "removed_bank_m3": [0.0],
        "cycle_time_s": [cycle_s],
        "fuel_g": [float(solution["fuel_g"])],
        "cost_keys": [key],
    }
    return {
        "status": "planned",
        "message": "two cycles",
        "name": "shifted",
        "currency": "EUR",
        "shift_length_h": 1.0,
        "fuel_model": "control model",
        "fuel_note": "",
        "travel_model": "none",
        "totals": None,
        "goals": [],
        "binding_constraints": [],
        "infeasibility": None,
        "allocation": {},
        "earthworks": {},
        "faces": [],
        "dumps": [],
        "candidates": [candidate],
        "interpolation_check": {},
        "vehicles": [vehicle],
        "cycles": cycles,
        "simulation": [],
        "timings_s": {},
    }
