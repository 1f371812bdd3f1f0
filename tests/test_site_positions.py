"""Translation invariance at 1 mm in the engine (issue 24): the report's cycle at (0, 0) and on a UTM site.

Both solves run in the pile's frame on the same numbers (the shift is in whole metres), so every file the
engine writes must hold the same trajectory, moved by the shift: the solution JSON, the trajectory CSV, the
stored (rounded) columns, and a plan's cycle table, per-vehicle trajectory (JSON and CSV) and GeoJSON paths.
Under the former 7-significant-digit rule a northing of 4,380,330 m kept the metre, and every check here
failed by up to 0.5 m.
"""

from __future__ import annotations

import json
from typing import Any

import numpy as np
import pytest

from api_schemas.plan_document import PlanDocument
from api_schemas.scenario import parse_scenario
from api_schemas.solution import TransportSolution
from tests.shifted_scene import REPO, SHIFT_M, assert_shifted, csv_columns, cycle_document, plan_document
from worksite_engine import api
from worksite_engine.scheduling.plan_exports import (
    cycle_table_csv,
    paths_geojson,
    vehicle_trajectory,
    vehicle_trajectory_csv,
)
from worksite_engine.trajectory_files import rounded_columns, trajectory_csv


@pytest.fixture(scope="module")
def solved() -> tuple[TransportSolution, TransportSolution]:
    here = api.optimize(parse_scenario(cycle_document()))
    there = api.optimize(parse_scenario(cycle_document(*SHIFT_M)))
    assert here.status == there.status == "optimal", (here.message, there.message)
    return here, there


def _trajectory(solution: TransportSolution) -> dict[str, Any]:
    assert solution.trajectory is not None
    return dict(solution.trajectory)


def test_the_solution_json_csv_and_stored_columns_are_the_same_cycle_shifted(
    solved: tuple[TransportSolution, TransportSolution],
) -> None:
    here, there = solved
    assert_shifted(_trajectory(here), _trajectory(there))
    from_json = [json.loads(s.model_dump_json())["trajectory"] for s in solved]
    assert_shifted(*from_json)
    stored = [json.loads(json.dumps(rounded_columns(_trajectory(s)))) for s in solved]
    assert_shifted(*stored, signal_tolerance=0.0)  # the rounding is the same on both: only positions differ
    from_csv = [csv_columns(trajectory_csv(s)) for s in solved]
    assert_shifted(*from_csv, signal_tolerance=0.0)
    # The symptom: the UTM cycle's CSV had 1-2 distinct northings in 105 rows. At the millimetre both
    # have as many (float64 itself merges values 1e-9 m apart at 4.4e6 m, so exact counts may differ).
    distinct = [
        len({round(float(v) - dy, 3) for v in c["y_m"]}) for c, dy in zip(from_csv, (0.0, SHIFT_M[1]), strict=True)
    ]
    assert distinct[0] == distinct[1] > 50, distinct


def test_a_plan_s_cycle_table_vehicle_trajectory_and_paths_are_the_same_shifted(
    solved: tuple[TransportSolution, TransportSolution],
) -> None:
    documents, solutions = [], []
    for (dx, dy), solution in zip(((0.0, 0.0), SHIFT_M), solved, strict=True):
        wire = solution.model_dump(mode="json")
        documents.append(PlanDocument.model_validate(plan_document("k", wire, dx, dy)))
        solutions.append({"k": wire})
    tables = [csv_columns(cycle_table_csv(d)) for d in documents]
    assert_shifted(
        *tables,
        positions=(("dig_x_m", 0), ("dig_y_m", 1), ("dump_x_m", 0), ("dump_y_m", 1)),
        signal_tolerance=0.0,
    )
    columns = [vehicle_trajectory(d, "L1", s) for d, s in zip(documents, solutions, strict=True)]
    assert_shifted(*[json.loads(json.dumps(c)) for c in columns])
    assert_shifted(*[csv_columns(vehicle_trajectory_csv(c)) for c in columns], signal_tolerance=0.0)
    paths = [paths_geojson(d, s, crs) for d, s, crs in zip(documents, solutions, (None, "EPSG:32613"), strict=True)]
    for here, there in zip(*(json.loads(json.dumps(p))["features"] for p in paths), strict=True):
        a = np.array(here["geometry"]["coordinates"])
        b = np.array(there["geometry"]["coordinates"])
        assert a.shape == b.shape and np.max(np.abs(b - np.array(SHIFT_M) - a)) <= 1e-3
        assert here["properties"] == there["properties"]


def test_a_transport_phase_on_the_utm_site_is_the_same_shifted() -> None:
    # The transport optimizer has no pile frame: it solves in site coordinates, where float64 still holds
    # 1e-9 m at 4.4e6 m. Two independent solves, so the check is the claim itself: 1 mm (measured 5e-7 m).
    document = json.loads((REPO / "scenarios" / "transport_reference.json").read_text())
    moved = json.loads(json.dumps(document))
    for pose in ("start", "end"):
        moved[pose]["x_m"] += SHIFT_M[0]
        moved[pose]["y_m"] += SHIFT_M[1]
    here, there = (api.optimize(parse_scenario(d)) for d in (document, moved))
    assert here.status == there.status == "optimal", (here.message, there.message)
    assert_shifted(csv_columns(trajectory_csv(here)), csv_columns(trajectory_csv(there)), signal_tolerance=1e-4)
