"""Faces the planner proposes on a real survey with ragged no-data edges, and poses off the terrain refused.

The site is the gully survey (tests/data/terrain/README.md: 43 x 89 cells of 3 m from (559705, 4380220),
UTM 13N inferred) with a design 0.5 m below it, so its one cut region is the whole surveyed watershed
and the region's edge is the survey's.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from api_schemas.plan_request import PlanRequest
from tests.site.conftest import TERRAIN_DATA
from worksite_engine import api
from worksite_engine.scheduling.dig_faces import SECTION_STEP_M, propose_face
from worksite_engine.scheduling.instance import DumpPoint, Pose
from worksite_engine.site.cut_fill import CutFillGrid, compute_cut_fill, connected_regions
from worksite_engine.site.terrain_extent import OffTerrainError
from worksite_engine.site.terrain_formats import parse_terrain
from worksite_engine.site.terrain_surface import TerrainSurface

WEST, SOUTH, EAST, NORTH = 559_705.0, 4_380_220.0, 559_705.0 + 43 * 3.0, 4_380_220.0 + 89 * 3.0


@pytest.fixture(scope="module")
def surfaces() -> tuple[TerrainSurface, TerrainSurface]:
    gully = parse_terrain("gully.asc", (TERRAIN_DATA / "landlab_west_bijou_gully.asc").read_bytes())
    assert gully.elevation_m is not None
    lowered = TerrainSurface(
        "test", "meter", elevation_m=gully.elevation_m - 0.5, cell_size_m=3.0, x0_m=gully.x0_m, y0_m=gully.y0_m
    )
    return gully, lowered


@pytest.fixture(scope="module")
def cut_fill(surfaces) -> CutFillGrid:
    return compute_cut_fill(*surfaces, cell_size_m=1.0)


def _cell(cut_fill: CutFillGrid, x_m: float, y_m: float) -> tuple[int, int]:
    grid = cut_fill.grid
    return grid.row_count - 1 - int((y_m - grid.y0_m) // grid.cell_size_m), int((x_m - grid.x0_m) // grid.cell_size_m)


@pytest.mark.parametrize("bearing_deg", range(0, 360, 30))
def test_a_proposed_face_is_on_surveyed_ground_inside_its_region_and_digs_into_it(cut_fill, bearing_deg) -> None:
    (region,) = connected_regions(cut_fill, min_area_m2=20.0)
    # Trucks 200 m away on every side: the face goes to the region's edge nearest them.
    bearing = math.radians(bearing_deg)
    dump = DumpPoint(
        "T1",
        Pose(559_770.0 + 200.0 * math.cos(bearing), 4_380_350.0 + 200.0 * math.sin(bearing), 0.0),
        "truck",
        truck_count=2,
        haul_rate_t_per_h=200.0,
    )
    face = propose_face(cut_fill, region, "C1-face", [dump])
    toe = face.toe
    assert cut_fill.surveyed(toe.x_m, toe.y_m)
    assert region.cells[_cell(cut_fill, toe.x_m, toe.y_m)]
    ahead = (toe.x_m + SECTION_STEP_M * math.cos(toe.heading_rad), toe.y_m + SECTION_STEP_M * math.sin(toe.heading_rad))
    assert cut_fill.surveyed(*ahead) and region.cells[_cell(cut_fill, *ahead)]
    assert max(face.section_heights_m) >= 0.8  # a loader's face (dig_faces.MIN_FACE_HEIGHT_M, cited there)


def _request(**dump: float) -> PlanRequest:
    return PlanRequest.model_validate(
        {
            "goals": [{"goal_id": "G", "region_id": "C1", "dump_ids": ["T1"], "tonnes": 200}],
            "fleet": [{"machine_model": "reference-midsize", "count": 1, "machine_rate_per_h": 90}],
            "dumps": [
                {
                    "dump_id": "T1",
                    "kind": "truck",
                    "x_m": dump.get("x_m", 559_760.0),
                    "y_m": dump.get("y_m", 4_380_300.0),
                    "heading_rad": 0.0,
                    "truck_count": 2,
                    "haul_rate_t_per_h": 300,
                }
            ],
            "options": {"advance_points": 2},
        }
    )


def test_the_planner_takes_the_face_it_proposes_on_the_gully(surfaces) -> None:
    api.check_plan_request(_request(), *surfaces, None)  # the "C1-face's toe ... is off" refusal is gone


def test_a_truck_stand_off_the_terrain_is_refused_with_the_pose_and_the_extent(surfaces) -> None:
    with pytest.raises(OffTerrainError) as refused:
        api.check_plan_request(_request(x_m=14.0, y_m=-4.0), *surfaces, None)
    assert refused.value.field == "dumps.0"
    assert str(refused.value) == (
        f"truck stand T1 (14.0, -4.0) m is off the site's terrain, which covers x {WEST:.1f} to {EAST:.1f} m, "
        f"y {SOUTH:.1f} to {NORTH:.1f} m: give it in the site's coordinates, on the terrain"
    )


def test_the_survey_extent_edge_is_on_the_terrain_and_a_millimetre_more_is_not(surfaces) -> None:
    gully, _ = surfaces
    summary = {"min_x_m": WEST, "min_y_m": SOUTH, "max_x_m": EAST, "max_y_m": NORTH}
    cycle = api.validate_scenario(
        {
            "kind": "cycle",
            "machine": "reference-midsize",
            "payload_kg": 1500,
            "pile": {"x_m": EAST, "y_m": SOUTH, "heading_rad": 0.0},
            "dump": {"x_m": WEST + 14.0, "y_m": SOUTH + 4.0, "heading_rad": np.pi / 2},
        }
    )
    api.check_scenario_on_terrain(cycle, summary)
    api.check_scenario_on_terrain(cycle, None)  # a site with no terrain takes any pose
    off = cycle.model_copy(update={"pile": cycle.pile.model_copy(update={"x_m": EAST + 0.002})})
    with pytest.raises(OffTerrainError, match=r"the pile's toe \(559834\.0, 4380220\.0\) m is off") as refused:
        api.check_scenario_on_terrain(off, summary)
    assert refused.value.field == "pile"
