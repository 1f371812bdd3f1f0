"""Uploads over HTTP: the real sample files' summaries agree with their README, and bad files are refused
with a sentence, leaving no row and no file behind."""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np
import pytest
from fastapi.testclient import TestClient

from backend.app import create_app
from tests.service.conftest import TERRAIN_DIR, Service, make_settings

US_SURVEY_FOOT_M = 1200.0 / 3937.0
FOOT_M = 0.3048


def _site(service: Service, name: str = "uploads", epsg: int | None = None) -> int:
    body: dict[str, object] = {"name": name} if epsg is None else {"name": name, "crs": {"epsg": epsg}}
    return int(service.post("/api/v1/sites", json=body).json()["id"])


def _upload(service: Service, site_id: int, kind: str, name: str, data: bytes, **form: str) -> object:
    return service.post(f"/api/v1/sites/{site_id}/{kind}", files={"file": (name, data)}, data=form)


def _stored_files(service: Service) -> list[Path]:
    return [path for path in service.settings.upload_dir.rglob("*") if path.is_file()]


def test_landxml_s5_in_us_survey_feet_with_an_invisible_face(service: Service) -> None:
    site = _site(service)
    response = _upload(service, site, "terrain", "S5.xml", (TERRAIN_DIR / "abrman_landxml_S5.xml").read_bytes())
    assert response.status_code == 201, response.text
    summary = response.json()["summary"]
    # README: 7,747 points, 15,246 visible faces plus 1 with i="1"; 3,031,113.95 ft^2; z 447.391-549.370 ft.
    assert (summary["point_count"], summary["face_count"], summary["skipped_invisible_face_count"]) == (7747, 15246, 1)
    assert summary["planimetric_area_m2"] == pytest.approx(3_031_113.95 * US_SURVEY_FOOT_M**2, abs=1.0)
    assert summary["elevation_min_m"] == pytest.approx(447.391 * US_SURVEY_FOOT_M, abs=5e-4)
    assert summary["elevation_max_m"] == pytest.approx(549.370 * US_SURVEY_FOOT_M, abs=5e-4)
    assert summary["source_linear_unit"] == "USSurveyFoot"
    # The stored file is the upload, byte for byte.
    content = service.get(f"/api/v1/sites/{site}/files/{response.json()['id']}/content")
    assert content.content == (TERRAIN_DIR / "abrman_landxml_S5.xml").read_bytes()


def test_a_file_with_two_surfaces_asks_which_and_takes_the_named_one(service: Service) -> None:
    site = _site(service)
    data = (TERRAIN_DIR / "nathancrews_LandXML2glTF_subdivision.xml").read_bytes()
    asked = _upload(service, site, "terrain", "subdivision.xml", data)
    assert asked.status_code == 422
    assert asked.json()["field"] == "surface_name"
    assert "EG" in asked.json()["detail"] and "FG" in asked.json()["detail"]
    chosen = _upload(service, site, "terrain", "subdivision.xml", data, surface_name="FG")
    assert chosen.status_code == 201, chosen.text
    summary = chosen.json()["summary"]
    # README: FG 2,716 points, 5,241 faces, 2,768,515.77 ft^2 (1 ft = 0.3048 m), z 1,150.000-1,403.566 ft.
    assert (summary["point_count"], summary["face_count"]) == (2716, 5241)
    assert summary["planimetric_area_m2"] == pytest.approx(2_768_515.77 * FOOT_M**2, abs=1.0)
    assert summary["elevation_max_m"] == pytest.approx(1403.566 * FOOT_M, abs=5e-4)
    assert len(service.get(f"/api/v1/sites/{site}/files").json()["data"]) == 1


def test_dem_grids_honour_their_nodata(service: Service) -> None:
    site = _site(service)
    asc = _upload(service, site, "terrain", "gully.asc", (TERRAIN_DIR / "landlab_west_bijou_gully.asc").read_bytes())
    summary = asc.json()["summary"]
    # README: 1,088 valid cells (9,792 m^2), 2,739 NODATA(=0) cells, z 1,680.779-1,725.433.
    assert (summary["valid_cell_count"], summary["nodata_cell_count"]) == (1088, 2739)
    assert summary["planimetric_area_m2"] == pytest.approx(9792.0)
    assert summary["elevation_min_m"] == pytest.approx(1680.779, abs=5e-4)
    assert summary["elevation_max_m"] == pytest.approx(1725.433, abs=5e-4)
    raster = (TERRAIN_DIR / "heremaps_tin-terrain_valid_raster.tif").read_bytes()
    # The GeoTIFF declares EPSG:3857; a site without a CRS cannot place it, and says so.
    refused = _upload(service, site, "terrain", "raster.tif", raster)
    assert refused.status_code == 422 and refused.json()["field"] == "crs"
    assert "no coordinate reference system" in refused.json()["detail"]
    utm_site = _site(service, "San Francisco", epsg=32610)
    tif = _upload(service, utm_site, "terrain", "raster.tif", raster)
    assert tif.status_code == 201, tif.text
    summary = tif.json()["summary"]
    # README: z 26.579-44.073 (mean 35.235); about 67,400 m^2 on the ground. Resampled onto UTM 10N.
    assert summary["crs"] == "EPSG:3857 (WGS 84 / Pseudo-Mercator)"
    assert summary["site_crs"].startswith("EPSG:32610 (WGS 84 / UTM zone 10N)")
    assert summary["elevation_mean_m"] == pytest.approx(35.235, abs=0.05)
    assert summary["planimetric_area_m2"] == pytest.approx(67_400, rel=0.005)


def test_geojson_material_polygons_with_a_class_mapping(service: Service) -> None:
    site = _site(service, "Bangor", epsg=5070)  # NAD83 / Conus Albers: equal-area, so grid areas are ground areas
    mapping = '{"t": "silty_sand", "m": "lean_clay", "s": "fat_clay", "ge": "gravel", "wa": null}'
    response = _upload(
        service,
        site,
        "materials",
        "bangor.geojson",
        (TERRAIN_DIR / "mainehackerclub_bangor_surficialGeology.geojson").read_bytes(),
        class_property="CODE",
        class_mapping=mapping,
    )
    assert response.status_code == 201, response.text
    areas = response.json()["summary"]["area_by_class_m2"]
    # README geodesic areas: t 5,773 ha, m 2,212 ha, s 542 ha, ge 325 ha (water left out).
    for soil, hectares in (("silty_sand", 5773), ("lean_clay", 2212), ("fat_clay", 542), ("gravel", 325)):
        assert areas[soil] / 1e4 == pytest.approx(hectares, abs=0.5)


@pytest.mark.parametrize(
    ("name", "data", "form", "words"),
    [
        ("broken.xml", b"<LandXML><Surfaces><Surface name='a'>\n<Definition>\n</Surfaces>", {}, "line"),
        ("short.asc", b"ncols 3\nnrows 3\nxllcorner 0\nyllcorner 0\ncellsize 1\nNODATA_value -9999\n1 2 3\n", {}, ""),
        ("grid.csv", b"1,2,3\n4,nan,6\n", {"cell_size_m": "1"}, "row 2"),
        ("grid.csv", b"1,2\n3,4\n", {}, "cell_size_m"),
        ("terrain.dwg", b"\x00\x01", {}, "upload one of"),
        (
            "flat.asc",
            b"ncols 2\nnrows 1\nxllcorner 0\nyllcorner 0\ncellsize 1\nNODATA_value -9999\n-9999 -9999\n",
            {},
            "",
        ),
    ],
)
def test_malformed_terrain_is_refused_and_nothing_is_kept(
    service: Service, name: str, data: bytes, form: dict[str, str], words: str
) -> None:
    site = _site(service)
    response = _upload(service, site, "terrain", name, data, **form)
    assert response.status_code == 422, response.text
    body = response.json()
    assert body["detail"] and "Traceback" not in body["detail"]
    assert words.lower() in (body["detail"] + str(body["line"]) + str(body["field"])).lower()
    assert service.get(f"/api/v1/sites/{site}/files").json()["count"] == 0
    assert _stored_files(service) == []


def test_unknown_soil_class_and_mismatched_extent_are_refused(service: Service) -> None:
    site = _site(service)
    terrain = b"ncols 2\nnrows 2\nxllcorner 0\nyllcorner 0\ncellsize 10\nNODATA_value -9999\n1 2\n3 4\n"
    assert _upload(service, site, "terrain", "pad.asc", terrain).status_code == 201
    unknown = _upload(service, site, "materials", "soil.csv", b"sand,peat\nsand,sand\n", cell_size_m="10")
    assert unknown.status_code == 422 and "peat" in unknown.json()["detail"]
    shifted = _upload(
        service, site, "materials", "soil.csv", b"sand,sand\nsand,sand\n", cell_size_m="10", origin_x_m="500"
    )
    assert shifted.status_code == 422 and "covers" in shifted.json()["detail"]
    fitting = _upload(service, site, "materials", "soil.csv", b"sand,gravel\nsand,sand\n", cell_size_m="10")
    assert fitting.status_code == 201, fitting.text
    assert fitting.json()["summary"]["class_shares"] == {"sand": 0.75, "gravel": 0.25}
    assert service.get(f"/api/v1/sites/{site}/files").json()["count"] == 2


def test_a_height_grid_from_npy_and_a_mesh(service: Service) -> None:
    import trimesh

    site = _site(service)
    heights = np.array([[1.0, 2.0], [3.0, 4.0]])
    buffer = io.BytesIO()
    np.save(buffer, heights)
    grid = _upload(service, site, "terrain", "heights.npy", buffer.getvalue(), cell_size_m="2")
    assert grid.status_code == 201, grid.text
    # Four 2 m cells; volume above the lowest cell (1 m): (0 + 1 + 2 + 3) m x 4 m^2.
    assert grid.json()["summary"]["volume_above_datum_m3"] == pytest.approx(24.0)
    mesh = trimesh.Trimesh(vertices=[[0, 0, 0], [10, 0, 0], [0, 10, 3]], faces=[[0, 1, 2]])
    stl = _upload(service, site, "terrain", "tri.stl", mesh.export(file_type="stl"))
    assert stl.status_code == 201, stl.text
    # A tilted triangle over a 50 m^2 plan, rising linearly from 0 to 3 m at one corner: volume 50 x 3 / 3.
    assert stl.json()["summary"]["volume_above_datum_m3"] == pytest.approx(50.0)


def test_an_upload_over_the_limit_gets_413_and_leaves_nothing(tmp_path: Path, database_url: str) -> None:
    keys: list[str] = []
    settings = make_settings(tmp_path / "data", database_url, max_upload_mb=0.01)
    with TestClient(create_app(settings, announce=keys.append)) as client:
        service = Service(client, keys[0], settings)
        site = _site(service)
        response = _upload(service, site, "terrain", "S5.xml", (TERRAIN_DIR / "abrman_landxml_S5.xml").read_bytes())
        assert response.status_code == 413
        assert "limit" in response.json()["detail"]
        assert service.get(f"/api/v1/sites/{site}/files").json()["count"] == 0
        assert _stored_files(service) == []
