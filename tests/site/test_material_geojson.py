"""GeoJSON material maps: the Bangor surficial geology agrees with the README's geodesic areas."""

from __future__ import annotations

import json
from collections.abc import Callable

import pytest

from worksite_engine.site.errors import CrsError, MaterialMapError, UnknownSoilClassError
from worksite_engine.site.material_geojson import parse_material_geojson
from worksite_engine.site.material_map import summarize_material
from worksite_engine.site.site_crs import SiteCrs
from worksite_engine.site.site_placement import Placement
from worksite_engine.site.soil_classes import SOIL_CLASS_IDS

BANGOR = "mainehackerclub_bangor_surficialGeology.geojson"
# One class per map unit so each unit's area can be read back; the pairing is for the test, not geology advice.
CODE_TO_CLASS = {"t": "clayey_sand", "m": "lean_clay", "s": "fat_clay", "ge": "gravel", "wa": "silty_sand"}
# README: "total geodesic area 88,582,370 m² (8,858 ha: t 5,773 ha, m 2,212 ha, s 542 ha, ge 325 ha, wa 6 ha)".
README_TOTAL_M2 = 88_582_370.0
README_UNIT_HA = {"t": 5_773, "m": 2_212, "s": 542, "ge": 325, "wa": 6}
M2_PER_HA = 10_000.0
# On NAD83 / Conus Albers (EPSG:5070), an equal-area projection: what remains is that polygon edges are
# straight in the projection but geodesics in the README's computation. For these edges (tens to hundreds
# of metres) that moves each edge by well under a millimetre, so 1e-6 of the total (89 m^2) bounds it.
TOTAL_REL_TOL = 1e-6
ALBERS = Placement(SiteCrs(5070))
# UTM zone 19N's areal scale at Bangor (pyproj Proj("EPSG:32619").get_factors(-68.79, 44.83).areal_scale).
UTM_19N_AREAL_SCALE = 0.999207
UNIT_ABS_TOL_M2 = 0.5 * M2_PER_HA  # README unit areas are rounded to the hectare


def test_bangor_areas_match_readme(read_sample: Callable[[str], bytes]) -> None:
    material = parse_material_geojson(
        read_sample(BANGOR), class_property="CODE", class_mapping=CODE_TO_CLASS, placement=ALBERS
    )
    summary = summarize_material(material)
    assert material.crs == "OGC:CRS84 (WGS 84 (CRS84))"
    assert any("Transformed into the site's EPSG:5070" in note for note in material.notes)
    assert summary.mapped_area_m2 == pytest.approx(README_TOTAL_M2, rel=TOTAL_REL_TOL)
    for code, hectares in README_UNIT_HA.items():
        assert summary.area_by_class_m2[CODE_TO_CLASS[code]] == pytest.approx(hectares * M2_PER_HA, abs=UNIT_ABS_TOL_M2)
    assert summary.area_by_class_m2["sand"] == 0.0
    assert sum(summary.share_by_class.values()) == pytest.approx(1.0, rel=1e-12)
    assert set(summary.share_by_class) == set(SOIL_CLASS_IDS)
    # About 11 km x 11 km (README bbox: 0.14 deg of longitude, 0.10 deg of latitude at 44.8 N).
    assert summary.max_x_m - summary.min_x_m == pytest.approx(11_000, rel=0.1)
    json.dumps(summary.as_dict())


def test_bangor_on_utm_has_the_projection_s_area_scale(read_sample: Callable[[str], bytes]) -> None:
    # Site areas are grid areas: on UTM 19N they are the ground's times the zone's areal scale (k^2).
    material = parse_material_geojson(
        read_sample(BANGOR), class_property="CODE", class_mapping=CODE_TO_CLASS, placement=Placement(SiteCrs(32619))
    )
    area_m2 = summarize_material(material).mapped_area_m2
    assert area_m2 == pytest.approx(README_TOTAL_M2 * UTM_19N_AREAL_SCALE, rel=2e-5)
    # Bangor (68.86-68.72 W) lies just east of zone 19N's central meridian, 69 W (easting 500,000 m).
    assert 500_000 < summarize_material(material).min_x_m < 520_000


def test_unknown_soil_class_is_refused_naming_values_and_features(read_sample: Callable[[str], bytes]) -> None:
    mapping = {key: value for key, value in CODE_TO_CLASS.items() if key not in ("wa", "s")}
    with pytest.raises(UnknownSoilClassError, match=r"'s' \(feature\(s\) 6, 7, 8\); 'wa' \(feature\(s\) 9\)") as caught:
        parse_material_geojson(read_sample(BANGOR), class_property="CODE", class_mapping=mapping)
    assert caught.value.values == ("s", "wa")
    assert caught.value.locations == (("6", "7", "8"), ("9",))


def test_missing_class_property_lists_the_properties(read_sample: Callable[[str], bytes]) -> None:
    with pytest.raises(MaterialMapError, match=r"no 'soil_class' property.*properties are CODE, DESCRIPTIO") as caught:
        parse_material_geojson(read_sample(BANGOR))
    assert caught.value.field == "class_property"


def test_mapping_to_nothing_leaves_features_out(read_sample: Callable[[str], bytes]) -> None:
    mapping: dict[str, str | None] = {**CODE_TO_CLASS, "wa": None}
    summary = summarize_material(
        parse_material_geojson(read_sample(BANGOR), class_property="CODE", class_mapping=mapping, placement=ALBERS)
    )
    without_water_m2 = sum(README_UNIT_HA[code] for code in ("t", "m", "s", "ge")) * M2_PER_HA
    assert summary.area_by_class_m2["silty_sand"] == 0.0
    assert summary.mapped_area_m2 == pytest.approx(without_water_m2, abs=4 * UNIT_ABS_TOL_M2)


def _collection(features: list[tuple[str, list[list[float]]]], crs: str | None = None) -> bytes:
    document: dict = {
        "type": "FeatureCollection",
        "features": [
            {
                "type": "Feature",
                "properties": {"soil_class": name},
                "geometry": {"type": "Polygon", "coordinates": [ring]},
            }
            for name, ring in features
        ],
    }
    if crs is not None:
        document["crs"] = {"type": "name", "properties": {"name": crs}}
    return json.dumps(document).encode()


def _square(x0: float, y0: float, side: float) -> list[list[float]]:
    return [[x0, y0], [x0 + side, y0], [x0 + side, y0 + side], [x0, y0 + side], [x0, y0]]


def test_site_metre_polygons_and_clipping_to_a_terrain_extent() -> None:
    data = _collection([("Lean clay", _square(0, 0, 100)), ("gravel", _square(100, 0, 100))])
    material = parse_material_geojson(data, placement=Placement(requested_crs="site"))
    assert material.crs is None
    assert summarize_material(material).area_by_class_m2["lean_clay"] == pytest.approx(10_000.0)
    # Within x 50-150, y 0-50: 50 x 50 m of each class; the extent (100 x 50 m) is fully covered.
    within = summarize_material(material, (50.0, 0.0, 150.0, 50.0))
    assert within.area_by_class_m2["lean_clay"] == pytest.approx(2_500.0)
    assert within.area_by_class_m2["gravel"] == pytest.approx(2_500.0)
    assert within.share_by_class["gravel"] == pytest.approx(0.5)
    assert within.extent_coverage == pytest.approx(1.0)


def test_without_a_crs_member_it_is_lonlat_as_rfc_7946_says() -> None:
    material = parse_material_geojson(
        _collection([("sand", _square(-68.8, 44.8, 0.001))]), placement=Placement(SiteCrs(32619))
    )
    assert material.crs == "OGC:CRS84 (WGS 84 (CRS84))"
    assert any("the format's default" in note for note in material.notes)
    # About 111 m north-south by 79 m east-west at 44.8 N.
    assert summarize_material(material).mapped_area_m2 == pytest.approx(111.1 * 79.0, rel=0.01)


def test_site_metres_without_a_crs_member_need_crs_site() -> None:
    # An unreferenced site cannot place RFC 7946 lon/lat; the sentence says how to upload site metres.
    with pytest.raises(CrsError, match=r"OGC:CRS84 .*no coordinate reference system.*crs=site") as caught:
        parse_material_geojson(_collection([("sand", _square(0, 0, 100))]))
    assert caught.value.field == "crs"


def test_overlapping_classes_are_refused() -> None:
    data = _collection([("sand", _square(0, 0, 100)), ("gravel", _square(50, 0, 100))])
    with pytest.raises(MaterialMapError, match=r"overlap by 5,000 m\^2"):
        parse_material_geojson(data, placement=Placement(requested_crs="site"))


@pytest.mark.parametrize(
    ("ring", "reason"),
    [
        ([[0, 0], [100, 100], [100, 0], [0, 100], [0, 0]], "Self-intersection"),  # a bowtie
        ([[0, 0], [100, 0], [0, 100], [100, 100], [50, -20], [0, 0]], "Self-intersection"),
    ],
)
def test_an_invalid_polygon_is_refused_not_repaired(ring: list[list[float]], reason: str) -> None:
    data = _collection([("gravel", _square(200, 0, 10)), ("sand", ring)])
    with pytest.raises(MaterialMapError, match=rf"feature 1: .*not a valid polygon \({reason}") as caught:
        parse_material_geojson(data, placement=Placement(requested_crs="site"))
    assert caught.value.field == "file"


def test_pseudo_mercator_polygons_are_transformed_to_ground_metres() -> None:
    # A 1,000 x 1,000 Mercator-metre square at 45 N (y = 5,591,295.9 m) is about 707 x 707 ground metres.
    data = _collection([("sand", _square(1_000_000, 5_591_295.9, 1000))], crs="urn:ogc:def:crs:EPSG::3857")
    material = parse_material_geojson(data, placement=Placement(SiteCrs(32632)))
    assert material.crs == "EPSG:3857 (WGS 84 / Pseudo-Mercator)"
    assert summarize_material(material).mapped_area_m2 == pytest.approx(707.1**2, rel=0.01)


def test_a_crs_member_and_a_different_upload_crs_are_refused() -> None:
    data = _collection([("sand", _square(500_000, 5_000_000, 100))], crs="urn:ogc:def:crs:EPSG::32632")
    with pytest.raises(CrsError, match=r"declares EPSG:32632 .* but the upload says EPSG:32633"):
        parse_material_geojson(data, placement=Placement(SiteCrs(32632), "EPSG:32633"))


def test_points_are_not_zones() -> None:
    document = {
        "type": "FeatureCollection",
        "features": [
            {
                "type": "Feature",
                "properties": {"soil_class": "sand"},
                "geometry": {"type": "Point", "coordinates": [0, 0]},
            }
        ],
    }
    with pytest.raises(MaterialMapError, match=r"feature 0 is a Point"):
        parse_material_geojson(json.dumps(document).encode())


def test_invalid_json_names_its_line() -> None:
    with pytest.raises(MaterialMapError, match=r"^GeoJSON line 3, column \d+: the file is not valid JSON") as caught:
        parse_material_geojson(b'{\n"type": "FeatureCollection",\n"features": [,]}')
    assert caught.value.line == 3
