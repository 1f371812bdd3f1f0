"""A site's CRS: PROJ's transforms against EPSG's published worked examples, local grids, and refusals.

Control points: IOGP Publication 373-7-2, *Geomatics Guidance Note 7, part 2* (EPSG Guidance
Note 7-2), worked examples for

- Transverse Mercator (sec. 3.5.3): OSGB 1936 / British National Grid (EPSG:27700),
  lat 50°30'00"N, lon 00°30'00"E -> E 577 274.99 m, N 69 740.50 m;
- Lambert Conic Conformal 2SP (sec. 3.1.1): NAD27 / Texas South Central (EPSG:32040),
  lat 28°30'00"N, lon 96°00'00"W -> E 2 963 503.91 US survey ft, N 254 759.80 US survey ft.

Both start from the projection's own geographic CRS (OSGB 1936, EPSG:4277; NAD27, EPSG:4267), so
no datum shift is involved. The published figures are rounded to the centimetre (0.01 ft); PROJ's
Transverse Mercator (Poder/Engsager) and the Guidance Note's (JHS) formulas differ by millimetres,
so each is checked to 1 cm.
"""

from __future__ import annotations

import numpy as np
import pytest

from worksite_engine.site.errors import CrsError, SiteFileError
from worksite_engine.site.site_crs import SiteCrs, SiteTransform, parse_crs
from worksite_engine.site.site_placement import Placement, resolve_source_crs

M_PER_US_SURVEY_FOOT = 1200.0 / 3937.0  # exact, written out so the test does not rest on the code's constant
CENTIMETRE_M = 0.01


def _forward(source: str, site: SiteCrs, lon_deg: float, lat_deg: float) -> tuple[float, float]:
    x_m, y_m = SiteTransform(parse_crs(source, what="test"), site).forward(np.array([lon_deg]), np.array([lat_deg]))
    return float(x_m[0]), float(y_m[0])


def test_transverse_mercator_matches_guidance_note_7_2() -> None:
    x_m, y_m = _forward("EPSG:4277", SiteCrs(27700), 0.5, 50.5)
    assert x_m == pytest.approx(577_274.99, abs=CENTIMETRE_M)
    assert y_m == pytest.approx(69_740.50, abs=CENTIMETRE_M)


def test_lambert_conic_conformal_in_us_feet_matches_guidance_note_7_2() -> None:
    # The site frame is in metres: the state plane's US survey feet times 1200/3937 m.
    x_m, y_m = _forward("EPSG:4267", SiteCrs(32040), -96.0, 28.5)
    assert x_m / M_PER_US_SURVEY_FOOT == pytest.approx(2_963_503.91, abs=CENTIMETRE_M / M_PER_US_SURVEY_FOOT)
    assert y_m / M_PER_US_SURVEY_FOOT == pytest.approx(254_759.80, abs=CENTIMETRE_M / M_PER_US_SURVEY_FOOT)


def test_inverse_returns_the_source_coordinates() -> None:
    transform = SiteTransform(parse_crs("EPSG:4267", what="test"), SiteCrs(32040))
    x_m, y_m = transform.forward(np.array([-96.0, -95.5]), np.array([28.5, 29.0]))
    lon, lat = transform.inverse(x_m, y_m)
    np.testing.assert_allclose(lon, [-96.0, -95.5], atol=1e-9)
    np.testing.assert_allclose(lat, [28.5, 29.0], atol=1e-9)


def test_a_local_grid_is_shifted_and_turned_clockwise() -> None:
    # Site +y points grid east (rotation 90 deg): a point 10 m east of the origin is at site (0, 10);
    # one 10 m north of it at site (-10, 0).
    site = SiteCrs(32632, origin_easting_m=500_000.0, origin_northing_m=5_300_000.0, rotation_deg=90.0)
    transform = SiteTransform(parse_crs("EPSG:32632", what="test"), site)
    x_m, y_m = transform.forward(np.array([500_010.0, 500_000.0]), np.array([5_300_000.0, 5_300_010.0]))
    np.testing.assert_allclose(x_m, [0.0, -10.0], atol=1e-9)
    np.testing.assert_allclose(y_m, [10.0, 0.0], atol=1e-9)
    east, north = transform.inverse(x_m, y_m)
    np.testing.assert_allclose(east, [500_010.0, 500_000.0], atol=1e-9)
    np.testing.assert_allclose(north, [5_300_000.0, 5_300_010.0], atol=1e-9)
    assert site.kind == "local_grid" and "clockwise from grid north" in site.describe()


@pytest.mark.parametrize(
    ("make", "words"),
    [
        (lambda: SiteCrs(99999), r"EPSG:99999 is not a coordinate reference system the planner knows"),
        (lambda: SiteCrs(4326), r"EPSG:4326 \(WGS 84\) is geographic \(longitude/latitude in degrees\)"),
        (lambda: SiteCrs(3857), r"web-map Pseudo-Mercator\) cannot be a site's CRS"),
        (lambda: SiteCrs(4978), r"EPSG:4978 \(WGS 84\) is not a projected map grid"),
        (lambda: SiteCrs(7405), r"is a compound CRS .*give the code of its horizontal CRS"),
        (lambda: SiteCrs(2065), r"has axes pointing south and west, not east and north"),
        (lambda: SiteCrs(None, origin_easting_m=10.0), r"origin and rotation are on a base CRS; give its EPSG code"),
        (lambda: SiteCrs(32632, rotation_deg=float("nan")), r"must be finite numbers"),
        (lambda: parse_crs("EPSG:326320", what="The upload's crs"), r"^The upload's crs is 'EPSG:326320', which is"),
    ],
)
def test_unusable_crs_are_refused_with_a_sentence(make: object, words: str) -> None:
    with pytest.raises(CrsError, match=words) as caught:
        make()  # type: ignore[operator]
    assert isinstance(caught.value, SiteFileError)
    assert str(caught.value).endswith(".")


def test_a_northing_first_crs_is_a_site_crs_with_x_east() -> None:
    # EPSG:3035 (LAEA Europe) lists northing first; its natural origin 52 N 10 E is at E 4,321,000, N 3,210,000.
    x_m, y_m = _forward("EPSG:4258", SiteCrs(3035), 10.0, 52.0)
    assert (x_m, y_m) == pytest.approx((4_321_000.0, 3_210_000.0), abs=1e-6)


def test_unreferenced_site_describes_itself() -> None:
    assert SiteCrs().kind == "unreferenced"
    assert "no geodetic reference" in SiteCrs().describe()


def test_a_compound_source_is_placed_by_its_horizontal_part_and_a_vertical_one_is_refused() -> None:
    # EPSG:7405 is British National Grid + ODN height: x, y are EPSG:27700's, heights are left as given.
    source = resolve_source_crs(Placement(SiteCrs(27700)), "EPSG:7405", label="The LandXML file")
    assert source.transform is not None and source.transform.is_similarity
    assert "vertical datums are not transformed" in source.note
    with pytest.raises(CrsError, match=r"EPSG:5773 \(EGM96 height\) gives no map position"):
        resolve_source_crs(Placement(SiteCrs(27700)), "EPSG:5773", label="The LandXML file")


def test_crs_site_is_refused_for_a_file_that_declares_a_crs() -> None:
    with pytest.raises(CrsError, match=r"declares EPSG:32632 .* but the upload says its coordinates are site"):
        resolve_source_crs(Placement(SiteCrs(32632), "site"), "EPSG:32632", label="The GeoTIFF")


def test_a_source_proj_cannot_reach_the_site_from_is_refused() -> None:
    mars = SiteTransform(parse_crs("IAU_2015:49900", what="The upload's crs"), SiteCrs(32632))
    with pytest.raises(CrsError, match=r"PROJ knows no way from IAU_2015:49900"):
        mars.forward(np.array([9.0]), np.array([48.0]))


def test_a_declared_crs_proj_cannot_read_gives_way_to_the_upload_s() -> None:
    with pytest.raises(
        CrsError, match=r"declared CRS is 'Bridgeton site grid', which is not .* Or give the file's CRS"
    ):
        resolve_source_crs(Placement(SiteCrs(32632)), "Bridgeton site grid", label="The LandXML file")
    source = resolve_source_crs(
        Placement(SiteCrs(32632), "EPSG:32632"), "Bridgeton site grid", label="The LandXML file"
    )
    assert source.transform is not None and "declares a CRS PROJ cannot read" in source.note
