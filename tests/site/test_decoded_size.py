"""Every parser refuses what would decode to more cells, points or faces than its limits, before decoding it.

The files that declare more than they hold (a header over a short body) show that the count came from the
header: decoding them would fail for another reason, or not at all.
"""

from __future__ import annotations

import io
import struct
from collections.abc import Callable

import numpy as np
import pytest
import tifffile
import trimesh

from worksite_engine.site.decoded_size import DecodedSizeError, DecodedSizeLimits
from worksite_engine.site.errors import TerrainFileError
from worksite_engine.site.material_formats import parse_material_map
from worksite_engine.site.site_crs import SiteCrs
from worksite_engine.site.terrain_formats import parse_terrain

PIXEL_SCALE, TIEPOINT, GEO_KEYS = 33550, 33922, 34735


def _geotiff(values: np.ndarray, pixel: float, geo_keys: tuple[int, ...] | None = None) -> bytes:
    tags = [(PIXEL_SCALE, 12, 3, (pixel, pixel, 0.0), False), (TIEPOINT, 12, 6, (0.0,) * 6, False)]
    if geo_keys is not None:
        tags.append((GEO_KEYS, 3, len(geo_keys), geo_keys, False))
    buffer = io.BytesIO()
    tifffile.imwrite(buffer, values, extratags=tags)
    return buffer.getvalue()


def test_a_tiff_is_counted_from_its_tags() -> None:
    data = _geotiff(np.full((30, 40), 5.0, dtype=np.float32), 1.0)
    assert parse_terrain("dem.tif", data, limits=DecodedSizeLimits(max_cells=1200)).elevation_m.shape == (30, 40)
    with pytest.raises(DecodedSizeError, match=r"The GeoTIFF is 30 x 40 = 1,200 cells; .* at most 1,199 cells"):
        parse_terrain("dem.tif", data, limits=DecodedSizeLimits(max_cells=1199))


def test_a_resampled_raster_is_bounded_on_the_grid_it_becomes(read_sample: Callable[[str], bytes]) -> None:
    # 80 x 100 cells of Pseudo-Mercator become a larger, turned grid on UTM 10N: the source fits, the target not.
    data = read_sample("heremaps_tin-terrain_valid_raster.tif")
    with pytest.raises(
        DecodedSizeError, match=r"resampled onto 3.09 m cells in the site's CRS, is 82 x 102 = 8,364 cells"
    ):
        parse_terrain("dem.tif", data, site_crs=SiteCrs(32610), limits=DecodedSizeLimits(max_cells=8000))


def test_pixels_too_small_to_have_an_area_are_refused_with_a_sentence() -> None:
    values = np.array([[1.0, 2.0], [3.0, 4.0]])
    with pytest.raises(TerrainFileError, match=r"cells of 1e-300 m; the planner reads cells from 0.001 m"):
        parse_terrain("dem.tif", _geotiff(values, 1.0e-300))
    # In degrees, resampled onto a UTM site: 1e-12 degrees is about 1e-7 m on the ground.
    wgs84 = (1, 1, 0, 2, 1024, 0, 1, 2, 2048, 0, 1, 4326)
    with pytest.raises(TerrainFileError, match=r"cells are 1.11e-07 m once transformed .* at least 0.001 m"):
        parse_terrain("dem.tif", _geotiff(values, 1.0e-12, wgs84), site_crs=SiteCrs(32631))


def test_an_esri_ascii_header_is_counted_before_its_values() -> None:
    claim = b"ncols 4000\nnrows 3000\nxllcorner 0\nyllcorner 0\ncellsize 1\n1 2\n"
    with pytest.raises(DecodedSizeError, match=r"header is 3,000 x 4,000 = 12,000,000 cells"):
        parse_terrain("claim.asc", claim, limits=DecodedSizeLimits(max_cells=1_000_000))
    with pytest.raises(TerrainFileError, match="declares 4000 columns x 3000 rows"):  # unbounded: read, then refused
        parse_terrain("claim.asc", claim)


def test_csv_and_npy_grids_are_counted_before_their_cells() -> None:
    csv = b"1,2,3\n" * 10
    assert parse_terrain("g.csv", csv, cell_size_m=1.0, limits=DecodedSizeLimits(max_cells=30)).elevation_m.size == 30
    with pytest.raises(DecodedSizeError, match=r"The height grid CSV is 10 x 3 = 30 cells"):
        parse_terrain("g.csv", csv, cell_size_m=1.0, limits=DecodedSizeLimits(max_cells=29))
    header = io.BytesIO()
    np.lib.format.write_array_header_1_0(header, {"descr": "<f8", "fortran_order": False, "shape": (100_000, 90_000)})
    with pytest.raises(DecodedSizeError, match="100,000 x 90,000 = 9,000,000,000 cells"):
        parse_terrain("g.npy", header.getvalue(), cell_size_m=1.0, limits=DecodedSizeLimits(max_cells=10**6))
    soil = b"sand,gravel\nsand,sand\n"
    with pytest.raises(DecodedSizeError, match="The material grid CSV is 2 x 2 = 4 cells"):
        parse_material_map("soil.csv", soil, cell_size_m=1.0, limits=DecodedSizeLimits(max_cells=3))


@pytest.mark.parametrize(
    ("unit", "limits"), [("points", DecodedSizeLimits(max_points=16)), ("faces", DecodedSizeLimits(max_faces=23))]
)
def test_landxml_stops_at_the_first_point_or_face_over_the_limit(
    read_sample: Callable[[str], bytes], unit: str, limits: DecodedSizeLimits
) -> None:
    data = read_sample("abrman_landxml_S1.xml")  # 17 points, 24 faces
    with pytest.raises(DecodedSizeError, match=rf"LandXML surface .* holds more than \d+ {unit}") as refused:
        parse_terrain("s1.xml", data, limits=limits)
    assert refused.value.at_least and refused.value.unit == unit
    parse_terrain("s1.xml", data, limits=DecodedSizeLimits(max_points=17, max_faces=24))


def _triangle() -> trimesh.Trimesh:
    return trimesh.Trimesh(vertices=[[0, 0, 0], [10, 0, 0], [0, 10, 3]], faces=[[0, 1, 2]])


def test_a_ply_or_binary_stl_header_that_claims_too_much_is_refused_before_reading() -> None:
    ply = _triangle().export(file_type="ply")
    claim = ply.replace(b"element vertex 3", b"element vertex 999999999")
    with pytest.raises(DecodedSizeError, match=r"PLY mesh's header declares that it holds 999,999,999 points"):
        parse_terrain("t.ply", claim, limits=DecodedSizeLimits(max_points=10**6))
    stl = bytearray(_triangle().export(file_type="stl"))
    struct.pack_into("<I", stl, 80, 500_000_000)
    with pytest.raises(DecodedSizeError, match=r"STL mesh's header declares that it holds 500,000,000 faces"):
        parse_terrain("t.stl", bytes(stl), limits=DecodedSizeLimits(max_faces=10**6))


def test_a_glb_scene_is_counted_with_every_node_that_places_its_mesh() -> None:
    scene = trimesh.Scene()
    scene.add_geometry(_triangle(), geom_name="ground", node_name="copy 0")
    for copy in range(1, 10):
        shift = trimesh.transformations.translation_matrix([20.0 * copy, 0.0, 0.0])
        scene.graph.update(frame_to=f"copy {copy}", geometry="ground", matrix=shift)
    glb = scene.export(file_type="glb")
    assert len(trimesh.load(io.BytesIO(glb), file_type="glb").geometry) == 1  # one mesh stored, placed ten times
    assert len(parse_terrain("s.glb", glb, limits=DecodedSizeLimits(max_faces=10)).faces) == 10
    with pytest.raises(DecodedSizeError, match=r"with each node's copy of its geometry, holds 10 faces"):
        parse_terrain("s.glb", glb, limits=DecodedSizeLimits(max_faces=9))
