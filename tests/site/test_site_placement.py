"""The same surface written in two CRSs gives the same site area and volume; files without a CRS are placed or refused.

Synthetic surfaces, so the answer is known: a paraboloid hill of radius R = 150 m and height
10 m (plan area pi R^2, volume above its rim pi R^2 * 10 / 2) as GeoTIFFs in UTM 32N metres
and in lon/lat degrees, and a Gaussian hill as LandXML TINs in UTM 14N metres and in
NAD83 / Texas South Central (EPSG:2278) US survey feet. The real S5 LandXML file is placed
from its inferred Missouri East state plane (US ft) onto UTM 15N.
"""

from __future__ import annotations

import io
import math
from collections.abc import Callable

import numpy as np
import pytest
import tifffile
from pyproj import CRS, Proj, Transformer

from worksite_engine.site.errors import CrsError
from worksite_engine.site.site_crs import SiteCrs
from worksite_engine.site.terrain_formats import parse_terrain
from worksite_engine.site.terrain_surface import TerrainSummary, summarize

M_PER_US_SURVEY_FOOT = 1200.0 / 3937.0
SAME_SURFACE_REL = 0.005  # the bound for one surface written in two CRSs
HILL_RADIUS_M = 150.0
HILL_HEIGHT_M = 10.0
HILL_BASE_M = 100.0
UTM_32N_CENTRE = (520_000.0, 5_316_000.0)  # about 9.27 E, 48.0 N


def _hill_m(x_m: np.ndarray, y_m: np.ndarray) -> np.ndarray:
    r2 = ((x_m - UTM_32N_CENTRE[0]) ** 2 + (y_m - UTM_32N_CENTRE[1]) ** 2) / HILL_RADIUS_M**2
    return np.where(r2 < 1.0, HILL_BASE_M + HILL_HEIGHT_M * (1.0 - r2), np.nan)


def _geotiff(elevation: np.ndarray, keys: tuple[int, ...], west: float, north: float, dx: float, dy: float) -> bytes:
    directory = (1, 1, 0, len(keys) // 4, *keys)
    tags = [
        (33550, "d", 3, (dx, dy, 0.0), False),
        (33922, "d", 6, (0.0, 0.0, 0.0, west, north, 0.0), False),
        (34735, "H", len(directory), directory, False),
        (42113, "s", 0, "-9999", False),
    ]
    buffer = io.BytesIO()
    tifffile.imwrite(buffer, np.where(np.isnan(elevation), -9999.0, elevation).astype(np.float32), extratags=tags)
    return buffer.getvalue()


def _utm_hill_tif(cell_m: float = 2.0) -> bytes:
    half = 200.0
    west, north = UTM_32N_CENTRE[0] - half, UTM_32N_CENTRE[1] + half
    n = int(2 * half / cell_m)
    centres = (np.arange(n) + 0.5) * cell_m
    x_m, y_m = np.meshgrid(west + centres, north - centres)
    keys = (1024, 0, 1, 1, 3072, 0, 1, 32632, 3076, 0, 1, 9001)
    return _geotiff(_hill_m(x_m, y_m), keys, west, north, cell_m, cell_m)


def _lonlat_hill_tif(cell_deg: float = 2.0e-5) -> bytes:
    to_lonlat = Transformer.from_crs(32632, 4326, always_xy=True)
    lon_c, lat_c = to_lonlat.transform(*UTM_32N_CENTRE)
    west, north = lon_c - 0.004, lat_c + 0.003
    ncols, nrows = int(0.008 / cell_deg), int(0.006 / cell_deg)
    lon, lat = np.meshgrid(west + (np.arange(ncols) + 0.5) * cell_deg, north - (np.arange(nrows) + 0.5) * cell_deg)
    x_m, y_m = Transformer.from_crs(4326, 32632, always_xy=True).transform(lon, lat)
    keys = (1024, 0, 1, 2, 2048, 0, 1, 4326)
    return _geotiff(_hill_m(np.asarray(x_m), np.asarray(y_m)), keys, west, north, cell_deg, cell_deg)


def _hill_figures() -> tuple[float, float]:
    area_m2 = math.pi * HILL_RADIUS_M**2
    return area_m2, area_m2 * HILL_HEIGHT_M / 2.0


def _check_same(summary: TerrainSummary, area_m2: float, volume_m3: float) -> None:
    assert summary.planimetric_area_m2 == pytest.approx(area_m2, rel=SAME_SURFACE_REL)
    assert summary.volume_above_datum_m3 == pytest.approx(volume_m3, rel=SAME_SURFACE_REL)


def test_one_hill_as_utm_and_lonlat_geotiffs_gives_one_area_and_volume() -> None:
    site = SiteCrs(32632)
    utm = summarize(parse_terrain("hill_utm.tif", _utm_hill_tif(), site_crs=site), datum_m=HILL_BASE_M)
    lonlat_surface = parse_terrain("hill_lonlat.tif", _lonlat_hill_tif(), site_crs=site)
    lonlat = summarize(lonlat_surface, datum_m=HILL_BASE_M)
    assert lonlat_surface.crs == "EPSG:4326 (WGS 84)"
    area_m2, volume_m3 = _hill_figures()
    # UTM's scale (k = 0.99960 at 20 km from the central meridian) is part of the site's metres.
    k2 = Proj("EPSG:32632").get_factors(9.27, 48.0).areal_scale
    _check_same(utm, area_m2, volume_m3)
    _check_same(lonlat, utm.planimetric_area_m2, utm.volume_above_datum_m3)
    assert lonlat.planimetric_area_m2 == pytest.approx(area_m2, rel=SAME_SURFACE_REL)
    assert k2 == pytest.approx(0.9992, abs=2e-4)
    # The hill's top stays where it is: the highest cell is within a cell of the centre.
    assert lonlat.elevation_max_m == pytest.approx(HILL_BASE_M + HILL_HEIGHT_M, abs=0.01)


def test_a_rotated_local_grid_resamples_and_keeps_area_and_volume() -> None:
    site = SiteCrs(32632, origin_easting_m=UTM_32N_CENTRE[0], origin_northing_m=UTM_32N_CENTRE[1], rotation_deg=30.0)
    surface = parse_terrain("hill_utm.tif", _utm_hill_tif(), site_crs=site)
    summary = summarize(surface, datum_m=HILL_BASE_M)
    _check_same(summary, *_hill_figures())
    # The hill is centred on the site origin.
    assert summary.min_x_m == pytest.approx(-HILL_RADIUS_M, abs=2.0)
    assert summary.max_y_m == pytest.approx(HILL_RADIUS_M, abs=2.0)


def _landxml(points: np.ndarray, faces: np.ndarray, unit: str, crs_attributes: str) -> bytes:
    """``points`` as (easting, northing, elevation) rows, written northing first as LandXML does."""
    lines = [
        '<?xml version="1.0"?>',
        '<LandXML xmlns="http://www.landxml.org/schema/LandXML-1.2" version="1.2">',
        f'<Units><{"Metric" if unit == "meter" else "Imperial"} linearUnit="{unit}"/></Units>',
        f"<CoordinateSystem {crs_attributes}/>" if crs_attributes else "",
        '<Surfaces><Surface name="hill"><Definition surfType="TIN"><Pnts>',
        *(f'<P id="{i + 1}">{float(n)!r} {float(e)!r} {float(z)!r}</P>' for i, (e, n, z) in enumerate(points)),
        "</Pnts><Faces>",
        *(f"<F>{a + 1} {b + 1} {c + 1}</F>" for a, b, c in faces),
        "</Faces></Definition></Surface></Surfaces></LandXML>",
    ]
    return "\n".join(lines).encode()


def _grid_tin(n: int, spacing_m: float, east0: float, north0: float) -> tuple[np.ndarray, np.ndarray]:
    east, north = np.meshgrid(east0 + spacing_m * np.arange(n), north0 + spacing_m * np.arange(n))
    r2 = (east - (east0 + 0.5 * spacing_m * (n - 1))) ** 2 + (north - (north0 + 0.5 * spacing_m * (n - 1))) ** 2
    elevation = 20.0 + 8.0 * np.exp(-r2 / (2.0 * 80.0**2))
    index = np.arange(n * n).reshape(n, n)
    a, b, c, d = index[:-1, :-1].ravel(), index[:-1, 1:].ravel(), index[1:, :-1].ravel(), index[1:, 1:].ravel()
    faces = np.concatenate([np.column_stack([a, b, d]), np.column_stack([a, d, c])])
    return np.column_stack([east.ravel(), north.ravel(), elevation.ravel()]), faces


def test_one_tin_in_utm_metres_and_state_plane_us_feet_gives_one_area_and_volume() -> None:
    points_m, faces = _grid_tin(41, 10.0, 270_000.0, 3_290_000.0)  # UTM 14N, near Houston
    east_ft, north_ft = Transformer.from_crs(32614, 2278, always_xy=True).transform(points_m[:, 0], points_m[:, 1])
    points_ft = np.column_stack([east_ft, north_ft, points_m[:, 2] / M_PER_US_SURVEY_FOOT])
    site = SiteCrs(32614)
    metric = parse_terrain("hill_utm.xml", _landxml(points_m, faces, "meter", 'epsgCode="32614"'), site_crs=site)
    wkt = CRS.from_epsg(2278).to_wkt().replace('"', "&quot;")
    feet_file = _landxml(points_ft, faces, "USSurveyFoot", f'ogcWktCode="{wkt}"')
    feet = parse_terrain("hill_sp.xml", feet_file, site_crs=site)
    assert feet.crs is not None and "Texas South Central" in feet.crs
    # NAD83 to WGS 84 is a datum shift; the note names PROJ's operation and its accuracy.
    assert any(
        note.startswith("PROJ's operation: Inverse of SPCS83 Texas") and "accuracy" in note for note in feet.notes
    )
    in_metres, in_feet = summarize(metric, datum_m=20.0), summarize(feet, datum_m=20.0)
    assert in_metres.planimetric_area_m2 == pytest.approx(400.0 * 400.0)  # the site's own CRS: unchanged
    _check_same(in_feet, in_metres.planimetric_area_m2, in_metres.volume_above_datum_m3)
    # Better than the bound: the points are the same points, so only the straight edges differ.
    assert in_feet.volume_above_datum_m3 == pytest.approx(in_metres.volume_above_datum_m3, rel=1e-5)
    assert in_feet.elevation_max_m == pytest.approx(in_metres.elevation_max_m, abs=1e-6)


def test_real_s5_landxml_from_missouri_east_us_feet_onto_utm_15n(read_sample: Callable[[str], bytes]) -> None:
    # README: S5 declares no CRS; it is inferred as NAD83 Missouri State Plane East (US ft), ESRI:102696.
    data = read_sample("abrman_landxml_S5.xml")
    with pytest.raises(CrsError, match=r"does not say which coordinate reference system.*give the file's CRS"):
        parse_terrain("S5.xml", data, site_crs=SiteCrs(26915))
    surface = parse_terrain("S5.xml", data, crs="ESRI:102696", site_crs=SiteCrs(26915))
    summary = summarize(surface)
    # README: 3,031,113.95 ft^2 on the state plane; site areas are UTM grid areas, so the ratio of the two
    # projections' areal scales (pyproj's Proj.get_factors at the site, 38.768 N 90.446 W) converts them.
    state_plane = Proj(CRS.from_user_input("ESRI:102696")).get_factors(-90.446, 38.768).areal_scale
    utm = Proj("EPSG:26915").get_factors(-90.446, 38.768).areal_scale
    expected_m2 = 3_031_113.95 * M_PER_US_SURVEY_FOOT**2 / state_plane * utm
    assert summary.planimetric_area_m2 == pytest.approx(expected_m2, rel=1e-5)
    assert summary.elevation_max_m == pytest.approx(549.370 * M_PER_US_SURVEY_FOOT, abs=5e-4)
    # README: the corners inverse-project to 38.765-38.771 N, 90.450-90.442 W.
    lon, lat = Transformer.from_crs(26915, 4269, always_xy=True).transform(summary.min_x_m, summary.min_y_m)
    assert (lon, lat) == pytest.approx((-90.450, 38.765), abs=6e-4)


def test_a_declared_crs_on_a_site_without_one_is_refused() -> None:
    points_m, faces = _grid_tin(3, 10.0, 270_000.0, 3_290_000.0)
    data = _landxml(points_m, faces, "meter", 'epsgCode="32614"')
    with pytest.raises(CrsError, match=r"EPSG:32614 .*this site has no coordinate reference system.*give the site"):
        parse_terrain("pad.xml", data)
    # The same file with no <CoordinateSystem> is read in site coordinates, as before sites had CRSs.
    plain = parse_terrain("pad.xml", _landxml(points_m, faces, "meter", ""))
    assert plain.crs is None and any("taken as site coordinates" in note for note in plain.notes)


def test_a_height_grid_takes_no_crs() -> None:
    with pytest.raises(Exception, match=r"does not use crs"):
        parse_terrain("grid.csv", b"1,2\n3,4\n", cell_size_m=1.0, crs="EPSG:32632")


def test_an_ascii_grid_in_the_site_s_own_crs_keeps_its_cells(read_sample: Callable[[str], bytes]) -> None:
    # README: no .prj, UTM 13N inferred; on a NAD83 / UTM 13N site, the upload's crs says so.
    data = read_sample("landlab_west_bijou_gully.asc")
    surface = parse_terrain("gully.asc", data, crs="EPSG:26913", site_crs=SiteCrs(26913))
    summary = summarize(surface)
    assert surface.crs == "EPSG:26913 (NAD83 / UTM zone 13N)"
    # README: 43 x 89 grid at 3 m, 1,088 valid cells (9,792 m^2), xllcorner 559705, yllcorner 4380220.
    assert (summary.valid_cell_count, summary.nodata_cell_count) == (1_088, 2_739)
    assert (summary.min_x_m, summary.min_y_m, surface.cell_size_m) == (559_705.0, 4_380_220.0, 3.0)
    # On a local grid turned by 45 degrees the cells are resampled; the valid area stays within 1 %
    # (0.4 % here: the watershed is narrow, so much of it lies along its outline).
    site = SiteCrs(26913, origin_easting_m=559_705.0, origin_northing_m=4_380_220.0, rotation_deg=45.0)
    turned = summarize(parse_terrain("gully.asc", data, crs="EPSG:26913", site_crs=site))
    assert turned.planimetric_area_m2 == pytest.approx(9_792.0, rel=0.01)
    assert turned.elevation_mean_m == pytest.approx(summary.elevation_mean_m, abs=0.1)


def test_an_upload_outside_the_site_crs_s_area_of_use_is_flagged() -> None:
    # A pad in Texas (UTM 14N) on a site on UTM 32N (6-12 E): placed, with a note saying where it lies.
    points_m, faces = _grid_tin(3, 10.0, 270_000.0, 3_290_000.0)
    wrong = parse_terrain("pad.xml", _landxml(points_m, faces, "meter", 'epsgCode="32614"'), site_crs=SiteCrs(32632))
    assert any("outside the area the site's EPSG:32632" in note for note in wrong.notes)
    right = parse_terrain("pad.xml", _landxml(points_m, faces, "meter", 'epsgCode="32614"'), site_crs=SiteCrs(32614))
    assert not any("outside the area" in note for note in right.notes)
