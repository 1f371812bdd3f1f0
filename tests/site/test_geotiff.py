"""GeoTIFF DEMs: the HERE sample (Pseudo-Mercator, GDAL_NODATA as a long string) agrees with the README."""

from __future__ import annotations

import io
from collections.abc import Callable

import numpy as np
import pytest
import tifffile

from worksite_engine.site.errors import CrsError, TerrainFileError
from worksite_engine.site.geotiff import parse_geotiff
from worksite_engine.site.site_crs import SiteCrs
from worksite_engine.site.site_placement import Placement
from worksite_engine.site.terrain_surface import summarize

RASTER = "heremaps_tin-terrain_valid_raster.tif"
ELEVATION_TOL = 0.0005  # README elevations to 0.001
UTM_10N = SiteCrs(32610)
UTM_13N = SiteCrs(32613)


def test_here_raster_matches_readme(read_sample: Callable[[str], bytes]) -> None:
    # On UTM zone 10N (the raster is at 122.5 W): EPSG:3857 is transformed by PROJ and resampled.
    surface = parse_geotiff(read_sample(RASTER), placement=Placement(UTM_10N))
    summary = summarize(surface)
    assert surface.crs == "EPSG:3857 (WGS 84 / Pseudo-Mercator)"
    assert any("Resampled from 80 x 100 cells" in note for note in surface.notes)
    # Bilinear values stay within their neighbours' range, the nearest cell's at edges: the README's
    # extremes bound them, and the mean moves by the resampling only.
    assert 26.579 - ELEVATION_TOL <= summary.elevation_min_m <= 26.579 + 0.2
    assert 44.073 - 0.2 <= summary.elevation_max_m <= 44.073 + ELEVATION_TOL
    assert summary.elevation_mean_m == pytest.approx(35.235, abs=0.05)
    # README: "≈ 3.10 m on the ground"; the new grid takes the smaller side of the source cell on UTM 10N.
    assert surface.cell_size_m == pytest.approx(3.10, abs=0.02)
    # README: "valid ground area ≈ 67,400 m²" (from cos(latitude) scaling of the Mercator pixel), and
    # "≈ 310 × 248 m" for the whole raster, of which 94 x 74 cells are valid. The valid block is turned by
    # the 0.3 deg between Mercator's north and UTM's there, and the new cells along its outline reach up
    # to half a cell beyond it on each side: the extent is within two cells of it.
    assert summary.planimetric_area_m2 == pytest.approx(67_400, rel=0.005)
    assert summary.width_m == pytest.approx(310 * 94 / 100, abs=2 * surface.cell_size_m)
    assert summary.length_m == pytest.approx(248 * 74 / 80, abs=2 * surface.cell_size_m)


def test_here_raster_on_a_site_without_a_crs_is_refused(read_sample: Callable[[str], bytes]) -> None:
    with pytest.raises(CrsError, match=r"EPSG:3857 .*this site has no coordinate reference system") as caught:
        parse_geotiff(read_sample(RASTER))
    assert caught.value.field == "crs"


def _geotiff(array: np.ndarray, geokeys: tuple[int, ...], scale: float = 2.0, nodata: str | None = None) -> bytes:
    """A GeoTIFF with the given GeoKey directory entries (each 4 shorts), upper-left corner at (1000, 5000)."""
    directory = (1, 1, 0, len(geokeys) // 4, *geokeys)
    tags = [
        (33550, "d", 3, (scale, scale, 0.0), False),
        (33922, "d", 6, (0.0, 0.0, 0.0, 1000.0, 5000.0, 0.0), False),
        (34735, "H", len(directory), directory, False),
    ]
    if nodata is not None:
        tags.append((42113, "s", 0, nodata, False))
    buffer = io.BytesIO()
    tifffile.imwrite(buffer, array, extratags=tags)
    return buffer.getvalue()


def _geotiff_at(array: np.ndarray, geokeys: tuple[int, ...], scale: float, corner: tuple[float, float]) -> bytes:
    """A GeoTIFF like :func:`_geotiff` with its upper-left corner at ``corner`` (model units)."""
    directory = (1, 1, 0, len(geokeys) // 4, *geokeys)
    tags = [
        (33550, "d", 3, (scale, scale, 0.0), False),
        (33922, "d", 6, (0.0, 0.0, 0.0, corner[0], corner[1], 0.0), False),
        (34735, "H", len(directory), directory, False),
    ]
    buffer = io.BytesIO()
    tifffile.imwrite(buffer, array, extratags=tags)
    return buffer.getvalue()


UTM_KEYS = (1024, 0, 1, 1, 1025, 0, 1, 1, 3072, 0, 1, 32613, 3076, 0, 1, 9001)


def test_projected_metre_raster_uses_the_pixel_scale() -> None:
    array = np.array([[1.0, 2.0, 3.0], [4.0, -9999.0, 6.0]], dtype=np.float32)
    surface = parse_geotiff(_geotiff(array, UTM_KEYS, nodata="-9999"), placement=Placement(UTM_13N))
    summary = summarize(surface)
    assert surface.crs == "EPSG:32613 (WGS 84 / UTM zone 13N)"
    assert surface.cell_size_m == 2.0  # the site's own CRS: the cells are kept, not resampled
    # Upper-left corner (1000, 5000), 2 rows of 2 m: lower-left (1000, 4996).
    assert summary.extent_m == (1000.0, 4996.0, 1006.0, 5000.0)
    assert (summary.valid_cell_count, summary.nodata_cell_count) == (5, 1)


def test_pixel_is_point_raster_is_shifted_half_a_cell() -> None:
    keys = (1024, 0, 1, 1, 1025, 0, 1, 2, 3072, 0, 1, 32613, 3076, 0, 1, 9001)
    surface = parse_geotiff(_geotiff(np.ones((2, 2), dtype=np.float32), keys), placement=Placement(UTM_13N))
    assert (surface.x0_m, surface.y0_m) == (999.0, 5000.0 + 1.0 - 4.0)


def test_a_local_grid_site_shifts_a_raster_on_its_base_crs() -> None:
    site = SiteCrs(32613, origin_easting_m=900.0, origin_northing_m=4000.0)
    surface = parse_geotiff(_geotiff(np.ones((2, 3), dtype=np.float32), UTM_KEYS), placement=Placement(site))
    assert (surface.x0_m, surface.y0_m, surface.cell_size_m) == (100.0, 996.0, 2.0)


def test_us_survey_foot_raster_is_converted() -> None:
    # EPSG:2240, NAD83 / Georgia West (ftUS); no VerticalUnitsGeoKey, so the heights are in the CRS's feet too.
    keys = (1024, 0, 1, 1, 3072, 0, 1, 2240, 3076, 0, 1, 9003)
    surface = parse_geotiff(_geotiff(np.ones((2, 2), dtype=np.float32), keys), placement=Placement(SiteCrs(2240)))
    assert surface.cell_size_m == pytest.approx(2.0 * 1200.0 / 3937.0, rel=1e-15)
    assert surface.x0_m == pytest.approx(1000.0 * 1200.0 / 3937.0, rel=1e-15)
    assert surface.elevation_m is not None and surface.elevation_m[0, 0] == pytest.approx(1200.0 / 3937.0, rel=1e-15)
    assert surface.source_linear_unit == "USSurveyFoot"
    assert any("read in its CRS's unit, US survey foot" in note for note in surface.notes)


def test_geographic_raster_is_resampled_onto_square_metres() -> None:
    # 0.001 deg cells with the upper-left corner at (1000, 5000) are not lon/lat; use a real place instead.
    keys = (1024, 0, 1, 2, 2048, 0, 1, 4326)
    data = _geotiff_at(np.ones((20, 30), dtype=np.float32), keys, scale=1.0e-4, corner=(9.0, 48.0))
    surface = parse_geotiff(data, placement=Placement(SiteCrs(32632)))
    assert surface.crs == "EPSG:4326 (WGS 84)"
    # 1e-4 deg at 48 N: 7.45 m east-west, 11.12 m north-south; the grid takes the smaller.
    assert surface.cell_size_m == pytest.approx(7.45, abs=0.01)
    # 30 x 20 cells of 7.45 x 11.12 m: 66,400 m^2 (the area is kept to within the outline's cells).
    assert summarize(surface).planimetric_area_m2 == pytest.approx(30 * 20 * 7.4541 * 11.1228, rel=0.02)


def test_geographic_raster_without_model_type_is_read_as_geographic() -> None:
    data = _geotiff_at(np.ones((2, 2), dtype=np.float32), (2048, 0, 1, 4326), scale=1.0e-4, corner=(9.0, 48.0))
    assert parse_geotiff(data, placement=Placement(SiteCrs(32632))).crs == "EPSG:4326 (WGS 84)"


def test_user_defined_crs_needs_the_upload_to_say() -> None:
    keys = (1024, 0, 1, 1, 3072, 0, 1, 32767)
    data = _geotiff(np.ones((2, 2), dtype=np.float32), keys)
    with pytest.raises(CrsError, match=r"does not say which coordinate reference system") as caught:
        parse_geotiff(data, placement=Placement(UTM_13N))
    assert caught.value.field == "crs"
    surface = parse_geotiff(data, placement=Placement(UTM_13N, "EPSG:32613"))
    assert surface.cell_size_m == 2.0
    assert any("user-defined" in note for note in surface.notes)


def test_multiband_image_is_refused() -> None:
    buffer = io.BytesIO()
    tifffile.imwrite(buffer, np.zeros((4, 4, 3), dtype=np.uint8), photometric="rgb")
    with pytest.raises(TerrainFileError, match=r"has 3 bands"):
        parse_geotiff(buffer.getvalue())


def test_plain_tiff_needs_a_cell_size() -> None:
    buffer = io.BytesIO()
    tifffile.imwrite(buffer, np.arange(6, dtype=np.float32).reshape(2, 3))
    with pytest.raises(TerrainFileError, match=r"no georeferencing") as caught:
        parse_geotiff(buffer.getvalue())
    assert caught.value.field == "cell_size_m"
    surface = parse_geotiff(buffer.getvalue(), cell_size_m=0.5)
    assert summarize(surface).planimetric_area_m2 == 6 * 0.25


def test_not_a_tiff_is_refused() -> None:
    with pytest.raises(TerrainFileError, match=r"could not be read as a TIFF"):
        parse_geotiff(b"definitely not a tiff")
