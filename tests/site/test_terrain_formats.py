"""parse_terrain picks the parser by extension and refuses what it cannot read or options that do nothing."""

from __future__ import annotations

import io
from collections.abc import Callable

import numpy as np
import pytest
import trimesh

from worksite_engine.site.errors import SurfaceChoiceRequiredError, TerrainFileError
from worksite_engine.site.site_crs import UNREFERENCED_SITE, SiteCrs
from worksite_engine.site.terrain_formats import SUPPORTED_TERRAIN_EXTENSIONS, parse_terrain
from worksite_engine.site.terrain_surface import summarize


@pytest.mark.parametrize(
    ("name", "source_format", "kind"),
    [
        ("abrman_landxml_S1.xml", "landxml", "tin"),
        ("landlab_west_bijou_gully.asc", "esri_ascii_grid", "grid"),
        ("heremaps_tin-terrain_valid_raster.tif", "geotiff", "grid"),
    ],
)
def test_samples_dispatch_by_extension(
    read_sample: Callable[[str], bytes], name: str, source_format: str, kind: str
) -> None:
    site = SiteCrs(32610) if source_format == "geotiff" else UNREFERENCED_SITE  # the GeoTIFF declares EPSG:3857
    surface = parse_terrain(name, read_sample(name), site_crs=site)
    assert (surface.source_format, surface.kind) == (source_format, kind)


def test_extension_case_and_landxml_suffix(read_sample: Callable[[str], bytes]) -> None:
    data = read_sample("abrman_landxml_S1.xml")
    assert summarize(parse_terrain("S1.LANDXML", data)).face_count == 24


def test_surface_choice_passes_through(read_sample: Callable[[str], bytes]) -> None:
    data = read_sample("nathancrews_LandXML2glTF_subdivision.xml")
    with pytest.raises(SurfaceChoiceRequiredError):
        parse_terrain("subdivision.xml", data)
    assert parse_terrain("subdivision.xml", data, surface_name="FG").surface_name == "FG"


def test_height_grid_dispatch() -> None:
    surface = parse_terrain("grid.csv", b"1,2\n3,4\n", cell_size_m=5.0)
    assert summarize(surface).planimetric_area_m2 == 100.0


def test_unknown_extension_lists_the_supported_ones() -> None:
    with pytest.raises(TerrainFileError, match=r"'site.dwg' is not a terrain format") as caught:
        parse_terrain("site.dwg", b"")
    for extension in SUPPORTED_TERRAIN_EXTENSIONS:
        assert extension in str(caught.value)
    assert caught.value.field == "filename"


def test_option_the_format_does_not_use_is_refused(read_sample: Callable[[str], bytes]) -> None:
    with pytest.raises(TerrainFileError, match=r"A LandXML file does not use cell_size_m") as caught:
        parse_terrain("abrman_landxml_S1.xml", read_sample("abrman_landxml_S1.xml"), cell_size_m=1.0)
    assert caught.value.field == "cell_size_m"


def test_mesh_dispatch() -> None:
    mesh = trimesh.Trimesh([[0, 0, 0], [2, 0, 0], [0, 3, 1]], [[0, 1, 2]], process=False)
    surface = parse_terrain("site.STL", mesh.export(file_type="stl"))
    assert surface.source_format == "stl"
    assert summarize(surface).planimetric_area_m2 == pytest.approx(3.0)


def test_height_grid_origin_passes_through() -> None:
    summary = summarize(parse_terrain("grid.npy", _npy([[1.0, 2.0]]), cell_size_m=1.0, x0_m=10.0, y0_m=-4.0))
    assert summary.extent_m == (10.0, -4.0, 12.0, -3.0)


def _npy(rows: list[list[float]]) -> bytes:
    buffer = io.BytesIO()
    np.save(buffer, np.array(rows))
    return buffer.getvalue()
