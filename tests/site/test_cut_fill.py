"""Cut/fill between a terrain and a design: closed-form volumes, a real survey TIN, regions, refusals."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pytest
from shapely.geometry import box

from tests.site.conftest import M_PER_US_SURVEY_FOOT
from worksite_engine.site.cut_fill import (
    DesignSurfaceError,
    compute_cut_fill,
    connected_regions,
    heatmap_document,
    polygon_regions,
    volumes,
)
from worksite_engine.site.landxml import parse_landxml
from worksite_engine.site.terrain_surface import TerrainSurface, summarize


def grid_surface(z_of_xy: Callable[[np.ndarray, np.ndarray], np.ndarray], size_m: float, cell_m: float, x0=0.0, y0=0.0):
    """A grid surface whose cell-centre elevations are z(x, y), row 0 north."""
    n = int(round(size_m / cell_m))
    xs = x0 + (np.arange(n) + 0.5) * cell_m
    ys = y0 + (n - 0.5 - np.arange(n)) * cell_m
    x, y = np.meshgrid(xs, ys)
    return TerrainSurface("test", "meter", elevation_m=z_of_xy(x, y), cell_size_m=cell_m, x0_m=x0, y0_m=y0)


def tin_surface(vertices: list[tuple[float, float, float]], faces: list[tuple[int, int, int]]) -> TerrainSurface:
    return TerrainSurface("test", "meter", vertices_m=np.array(vertices, float), faces=np.array(faces))


def test_plane_against_a_tilted_plane_gives_the_closed_form_wedges() -> None:
    # Terrain flat at 10 m over 100 x 100 m; design 10 + 0.02 (x - 50), tilted 2 % about x = 50: cut
    # where x < 50, fill beyond. Each wedge: 0.5 * 50 m * (0.02 * 50 m) * 100 m = 2,500 m^3.
    current = tin_surface([(0, 0, 10), (100, 0, 10), (100, 100, 10), (0, 100, 10)], [(0, 1, 2), (0, 2, 3)])
    design = tin_surface([(0, 0, 9), (100, 0, 11), (100, 100, 11), (0, 100, 9)], [(0, 1, 2), (0, 2, 3)])
    result = volumes(compute_cut_fill(current, design, cell_size_m=1.0))
    assert result.cut_bank_m3 == pytest.approx(2500.0, rel=0.005)
    assert result.fill_m3 == pytest.approx(2500.0, rel=0.005)
    assert result.net_m3 == pytest.approx(0.0, abs=2500.0 * 0.005)
    assert result.compared_area_m2 == pytest.approx(10_000.0)


def test_a_pyramid_over_a_flat_design_is_a_third_of_base_times_height() -> None:
    # A square pyramid 80 m on a side and 12 m high on a 100 m square pad at z = 0: V = 80^2 * 12 / 3.
    vertices = [(10, 10, 0), (90, 10, 0), (90, 90, 0), (10, 90, 0), (50, 50, 12), (0, 0, 0), (100, 0, 0)]
    vertices += [(100, 100, 0), (0, 100, 0)]
    faces = [(0, 1, 4), (1, 2, 4), (2, 3, 4), (3, 0, 4)]
    faces += [(5, 6, 1), (5, 1, 0), (6, 7, 2), (6, 2, 1), (7, 8, 3), (7, 3, 2), (8, 5, 0), (8, 0, 3)]
    current = tin_surface(vertices, faces)
    design = grid_surface(lambda x, y: np.zeros_like(x), 100.0, 2.0)
    result = volumes(compute_cut_fill(current, design, cell_size_m=0.5))
    assert result.cut_bank_m3 == pytest.approx(80.0**2 * 12.0 / 3.0, rel=0.005)
    assert result.fill_m3 == pytest.approx(0.0, abs=1.0)


def test_a_grid_pyramid_sampled_on_coarser_cells_keeps_its_volume() -> None:
    # The same pyramid as a 0.25 m grid, compared on 1 m cells: the bilinear sampling keeps the volume.
    def pyramid(x, y):
        return np.maximum(12.0 * (1.0 - np.maximum(np.abs(x - 50.0), np.abs(y - 50.0)) / 40.0), 0.0)

    current = grid_surface(pyramid, 100.0, 0.25)
    design = grid_surface(lambda x, y: np.zeros_like(x), 100.0, 1.0)
    result = volumes(compute_cut_fill(current, design, cell_size_m=1.0))
    assert result.cut_bank_m3 == pytest.approx(80.0**2 * 12.0 / 3.0, rel=0.005)


def test_the_real_survey_against_itself_lowered_half_a_metre_cuts_half_a_metre_over_its_area(read_sample) -> None:
    survey = parse_landxml(read_sample("abrman_landxml_S5.xml"))
    assert survey.vertices_m is not None
    lowered = TerrainSurface(
        "landxml", "meter", vertices_m=survey.vertices_m - np.array([0.0, 0.0, 0.5]), faces=survey.faces
    )
    result = volumes(compute_cut_fill(survey, lowered, cell_size_m=1.0))
    plan_area_m2 = summarize(survey).planimetric_area_m2
    # The README's independently computed plan area: 3,031,113.95 US survey ft^2.
    assert plan_area_m2 == pytest.approx(3_031_113.95 * M_PER_US_SURVEY_FOOT**2, rel=1e-6)
    assert result.cut_bank_m3 == pytest.approx(0.5 * plan_area_m2, rel=0.005)
    assert result.fill_m3 == pytest.approx(0.0, abs=1e-6)
    assert result.cut_area_m2 == pytest.approx(plan_area_m2, rel=0.005)


def test_connected_regions_find_two_cut_pads_and_a_fill_trench() -> None:
    def terrain(x, y):
        z = np.zeros_like(x)
        z[(x > 10) & (x < 30) & (y > 10) & (y < 30)] = 2.0  # 400 m^2 * 2 m = 800 m^3
        z[(x > 60) & (x < 70) & (y > 60) & (y < 90)] = 1.0  # 300 m^2 * 1 m = 300 m^3
        z[(x > 40) & (x < 45) & (y > 0) & (y < 100)] = -0.5  # fill: 500 m^2 * 0.5 m
        return z

    cut_fill = compute_cut_fill(grid_surface(terrain, 100, 1.0), grid_surface(lambda x, y: 0 * x, 100, 1.0))
    regions = connected_regions(cut_fill)
    assert [(r.region_id, r.kind) for r in regions] == [("C1", "cut"), ("C2", "cut"), ("F1", "fill")]
    assert regions[0].volume_m3 == pytest.approx(800.0)
    assert regions[0].centroid_m == pytest.approx((20.0, 20.0))
    assert regions[1].volume_m3 == pytest.approx(300.0)
    assert regions[2].volume_m3 == pytest.approx(250.0)
    assert regions[2].max_depth_m == pytest.approx(0.5)
    drawn = polygon_regions(cut_fill, {"north pad": box(55, 55, 75, 95)})
    assert drawn[0].kind == "cut" and drawn[0].volume_m3 == pytest.approx(300.0)


def test_the_heatmap_is_a_grid_with_a_symmetric_range_and_nulls_outside() -> None:
    current = grid_surface(lambda x, y: 0.01 * x, 20, 1.0)
    design = grid_surface(lambda x, y: 0 * x, 10, 1.0, x0=5.0, y0=5.0)
    document = heatmap_document(compute_cut_fill(current, design))
    assert document["row_count"] == 10 and document["column_count"] == 10
    low, high = document["colour_range_m"]
    assert low == -high and high > 0
    assert all(v is not None for row in document["depth_m"] for v in row)


def test_a_design_elsewhere_is_refused_with_both_extents() -> None:
    current = grid_surface(lambda x, y: 0 * x, 50, 1.0)
    design = grid_surface(lambda x, y: 0 * x, 50, 1.0, x0=500_000.0, y0=4_000_000.0)
    with pytest.raises(DesignSurfaceError, match="does not overlap the terrain"):
        compute_cut_fill(current, design)


def test_a_cell_size_too_fine_is_refused_naming_the_field() -> None:
    surface = grid_surface(lambda x, y: 0 * x, 10, 1.0)
    with pytest.raises(DesignSurfaceError) as caught:
        compute_cut_fill(surface, surface, cell_size_m=0.01)
    assert caught.value.field == "cell_size_m"


def test_the_balance_splits_the_cut_by_soil_class_with_the_library_factors() -> None:
    from worksite_engine.site.earthwork_volumes import earthwork_balance
    from worksite_engine.site.material_map import MaterialMap
    from worksite_engine.soil.materials import load_material

    # 1 m of cut over 100 x 100 m; the west half is sand, the east half lean clay (wet).
    cut_fill = compute_cut_fill(
        grid_surface(lambda x, y: 1 + 0 * x, 100, 1.0), grid_surface(lambda x, y: 0 * x, 100, 1.0)
    )
    soils = MaterialMap("geojson", regions_m={"sand": box(0, 0, 50, 100), "lean_clay": box(50, 0, 100, 100)})
    balance = earthwork_balance(cut_fill, soils, {"lean_clay": "wet"})
    sand, clay = balance.by_class
    assert (sand.material_id, clay.material_id, clay.moisture) == ("sand", "lean_clay", "wet")
    assert sand.cut_bank_m3 == pytest.approx(5000.0) and clay.cut_bank_m3 == pytest.approx(5000.0)
    wet_clay = load_material("lean_clay", "wet")
    assert clay.cut_tonnes == pytest.approx(5000.0 * wet_clay.bank_density_kg_m3 / 1000.0)
    assert clay.cut_loose_m3 == pytest.approx(5000.0 * wet_clay.bank_density_kg_m3 / wet_clay.bulk_density_kg_m3)
    assert clay.cut_loose_m3 > clay.cut_bank_m3  # soil swells when dug
    assert balance.surplus_compacted_m3 == pytest.approx(sand.compacted_m3 + clay.compacted_m3)
    unmapped = earthwork_balance(cut_fill, None)
    assert unmapped.by_class[0].material_id == "unmapped" and unmapped.surplus_compacted_m3 is None
