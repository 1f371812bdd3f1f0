"""Cut/fill on surveys with holes: the compared area is the surveyed area, whatever the sampling cell.

Closed forms: a design 0.5 m below a survey cuts 0.5 m x the ground both cover. The surveyed area is
counted independently of the code under test: valid cells x cell area (grids, the README's 1,088
cells of 3 m for the gully), the triangles' cross products (TINs), or interval overlaps in x and y
(a design that covers part of a survey).
"""

from __future__ import annotations

import numpy as np
import pytest

from worksite_engine.site.cut_fill import compute_cut_fill, connected_regions, volumes
from worksite_engine.site.earthwork_volumes import earthwork_balance
from worksite_engine.site.surface_sampling import sample_points
from worksite_engine.site.terrain_formats import parse_terrain
from worksite_engine.site.terrain_surface import TerrainSurface

CELL_SIZES_M = (0.5, 0.7, 1.0, 1.3, 2.0, 3.0, 5.0)
GULLY_SURVEYED_M2 = 1088 * 3.0 * 3.0  # tests/data/terrain/README.md: 1,088 valid cells of 3 m


def _plane(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    return 100.0 + 0.03 * x - 0.02 * y


def _grid(z: np.ndarray, cell_m: float, x0_m: float, y0_m: float) -> TerrainSurface:
    return TerrainSurface("test", "meter", elevation_m=z, cell_size_m=cell_m, x0_m=x0_m, y0_m=y0_m)


def _centres(rows: int, cols: int, cell_m: float, x0_m: float, y0_m: float) -> tuple[np.ndarray, np.ndarray]:
    xs = x0_m + (np.arange(cols) + 0.5) * cell_m
    ys = y0_m + (rows - 0.5 - np.arange(rows)) * cell_m
    return np.meshgrid(xs, ys)


def _masked_plane_survey(cell_m: float = 2.0) -> TerrainSurface:
    """A tilted plane on a 60 x 50 grid of 2 m cells: a disc of 45 m radius with a 16 x 10 m hole cut in it."""
    x0, y0 = 1_000.3, 2_000.7  # off the comparison grid's multiples, so its cells straddle every edge
    x, y = _centres(50, 60, cell_m, x0, y0)
    keep = np.hypot(x - (x0 + 60.0), y - (y0 + 50.0)) < 45.0
    keep &= ~((x > x0 + 40) & (x < x0 + 56) & (y > y0 + 30) & (y < y0 + 40))
    return _grid(np.where(keep, _plane(x, y), np.nan), cell_m, x0, y0)


def _valid_area_m2(surface: TerrainSurface) -> float:
    assert surface.elevation_m is not None and surface.cell_size_m is not None
    return float(np.isfinite(surface.elevation_m).sum() * surface.cell_size_m**2)


@pytest.fixture(scope="module")
def gully(read_sample) -> TerrainSurface:
    return parse_terrain("west_bijou_gully.asc", read_sample("landlab_west_bijou_gully.asc"))


@pytest.mark.parametrize("cell_m", CELL_SIZES_M)
def test_the_gully_lowered_half_a_metre_cuts_half_a_metre_over_its_surveyed_area(gully, cell_m: float) -> None:
    assert gully.elevation_m is not None
    lowered = _grid(gully.elevation_m - 0.5, 3.0, gully.x0_m, gully.y0_m)
    result = volumes(compute_cut_fill(gully, lowered, cell_size_m=cell_m))
    assert result.compared_area_m2 == pytest.approx(GULLY_SURVEYED_M2, rel=1e-9)
    assert result.terrain_surveyed_area_m2 == pytest.approx(GULLY_SURVEYED_M2, rel=1e-12)
    assert result.design_surveyed_area_m2 == pytest.approx(GULLY_SURVEYED_M2, rel=1e-12)
    assert result.cut_bank_m3 == pytest.approx(0.5 * GULLY_SURVEYED_M2, rel=1e-9)  # the 4,896 m^3
    assert result.fill_m3 == pytest.approx(0.0, abs=1e-9)


@pytest.mark.parametrize("cell_m", (0.5, 1.3, 4.0))
def test_a_design_plane_on_another_grid_cuts_half_a_metre_over_a_masked_survey(cell_m: float) -> None:
    survey = _masked_plane_survey()
    # The design: the same plane 0.5 m lower on 1.5 m cells from another origin, covering the whole survey.
    x0, y0 = 990.0, 1_990.0
    x, y = _centres(100, 100, 1.5, x0, y0)
    design = _grid(_plane(x, y) - 0.5, 1.5, x0, y0)
    cut_fill = compute_cut_fill(survey, design, cell_size_m=cell_m)
    result = volumes(cut_fill)
    area = _valid_area_m2(survey)
    assert result.compared_area_m2 == pytest.approx(area, rel=1e-9)
    assert result.cut_bank_m3 == pytest.approx(0.5 * area, rel=1e-9)
    assert cut_fill.notes() == []  # the design covers the survey whole
    (region,) = connected_regions(cut_fill)
    assert region.area_m2 == pytest.approx(area, rel=1e-9)
    assert earthwork_balance(cut_fill, None).by_class[0].cut_bank_m3 == pytest.approx(0.5 * area, rel=1e-9)


@pytest.mark.parametrize("cell_m", (0.7, 2.5))
def test_a_tin_design_over_a_masked_survey_and_a_tin_survey_with_a_hole(cell_m: float) -> None:
    survey = _masked_plane_survey()
    corners = np.array([(900.0, 1_900.0), (1_200.0, 1_900.0), (1_200.0, 2_200.0), (900.0, 2_200.0)])
    tin_design = TerrainSurface(
        "test",
        "meter",
        vertices_m=np.column_stack([corners, _plane(corners[:, 0], corners[:, 1]) - 0.5]),
        faces=np.array([(0, 1, 2), (0, 2, 3)]),
    )
    area = _valid_area_m2(survey)
    assert volumes(compute_cut_fill(survey, tin_design, cell_size_m=cell_m)).cut_bank_m3 == pytest.approx(
        0.5 * area, rel=1e-9
    )
    # A TIN survey: a 7 x 7 lattice of 10 m squares, two triangles each, with the middle square left out.
    xs, ys = np.meshgrid(np.arange(8) * 10.0 + 3.3, np.arange(8) * 10.0 + 7.1)
    points = np.column_stack([xs.ravel(), ys.ravel()])
    faces = []
    for i in range(7):
        for j in range(7):
            if (i, j) == (3, 3):
                continue
            a, b, c, d = i * 8 + j, i * 8 + j + 1, (i + 1) * 8 + j + 1, (i + 1) * 8 + j
            faces += [(a, b, c), (a, c, d)]
    tin_survey = TerrainSurface(
        "test", "meter", vertices_m=np.column_stack([points, _plane(points[:, 0], points[:, 1])]), faces=faces
    )
    tri = points[np.array(faces)]
    u, v = tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]
    tin_area = float(np.abs(u[:, 0] * v[:, 1] - u[:, 1] * v[:, 0]).sum() / 2)  # 48 squares
    assert tin_area == pytest.approx(48 * 100.0)
    x, y = _centres(60, 60, 1.7, -10.0, -10.0)
    grid_design = _grid(_plane(x, y) - 0.5, 1.7, -10.0, -10.0)
    result = volumes(compute_cut_fill(tin_survey, grid_design, cell_size_m=cell_m))
    assert result.compared_area_m2 == pytest.approx(tin_area, rel=1e-9)
    assert result.terrain_surveyed_area_m2 == pytest.approx(tin_area, rel=1e-12)
    assert result.cut_bank_m3 == pytest.approx(0.5 * tin_area, rel=1e-9)


def test_a_design_over_part_of_the_survey_is_compared_on_the_overlap_and_says_how_much() -> None:
    survey = _masked_plane_survey()
    assert survey.elevation_m is not None
    # The design: the plane 0.5 m lower west of x = 1,047.1 m only (a 1 m grid ending there would not fit,
    # so a 0.1 m strip grid: its east edge cuts the survey's 2 m cells).
    x0, y0, east = 990.0, 1_990.0, 1_047.1
    cols = int(round((east - x0) / 0.1))
    x, y = _centres(1200, cols, 0.1, x0, y0)
    design = _grid(_plane(x, y) - 0.5, 0.1, x0, y0)
    cut_fill = compute_cut_fill(survey, design, cell_size_m=1.0)
    result = volumes(cut_fill)
    # Independently: each valid survey cell's width west of the design's east edge times its height.
    sx, _sy = _centres(50, 60, 2.0, survey.x0_m, survey.y0_m)
    west_width = np.clip(east - (sx - 1.0), 0.0, 2.0)
    overlap = float((west_width * 2.0)[np.isfinite(survey.elevation_m)].sum())
    assert result.compared_area_m2 == pytest.approx(overlap, rel=1e-9)
    assert result.cut_bank_m3 == pytest.approx(0.5 * overlap, rel=1e-9)
    assert result.terrain_surveyed_area_m2 == pytest.approx(_valid_area_m2(survey), rel=1e-12)
    assert result.design_surveyed_area_m2 == pytest.approx(cols * 1200 * 0.01, rel=1e-9)
    surveyed = _valid_area_m2(survey)
    assert cut_fill.notes() == [
        f"The design covers {overlap:,.0f} m2 of the terrain survey's {surveyed:,.0f} m2 "
        f"({100.0 * overlap / surveyed:.1f} %): cut and fill are compared on that overlap only."
    ]


def test_a_masked_plane_grid_is_exact_up_to_its_no_data_edge_and_nan_beyond() -> None:
    survey = _masked_plane_survey()
    assert survey.elevation_m is not None and survey.cell_size_m is not None
    rng = np.random.default_rng(7)
    x = survey.x0_m + rng.uniform(0, 120.0, 20_000)
    y = survey.y0_m + rng.uniform(0, 100.0, 20_000)
    z = sample_points(survey, x, y)
    col = np.floor((x - survey.x0_m) / 2.0).astype(int)
    row = 49 - np.floor((y - survey.y0_m) / 2.0).astype(int)
    in_valid_cell = np.isfinite(survey.elevation_m[row, col])
    assert np.isfinite(z).tolist() == in_valid_cell.tolist()
    assert z[in_valid_cell] == pytest.approx(_plane(x, y)[in_valid_cell], abs=1e-9)


@pytest.mark.parametrize("cell_m", (0.7, 1.0, 2.3))
def test_scattered_dropouts_are_left_out_cell_share_by_cell_share(cell_m: float) -> None:
    # A lidar-like DEM: 1 m cells on a tilted plane with 2 % of its cells dropped at random (thousands of holes).
    x, y = _centres(300, 300, 1.0, 500_000.25, 4_000_000.5)
    z = _plane(x, y)
    z[np.random.default_rng(3).random(z.shape) < 0.02] = np.nan
    survey = _grid(z, 1.0, 500_000.25, 4_000_000.5)
    design = _grid(z - 0.5, 1.0, 500_000.25, 4_000_000.5)
    result = volumes(compute_cut_fill(survey, design, cell_size_m=cell_m))
    assert result.compared_area_m2 == pytest.approx(_valid_area_m2(survey), rel=1e-9)
    assert result.cut_bank_m3 == pytest.approx(0.5 * _valid_area_m2(survey), rel=1e-9)
