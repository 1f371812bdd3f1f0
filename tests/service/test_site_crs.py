"""Sites with a CRS over HTTP: validated at POST /sites, stored, and used to place every upload.

On SQLite and PostgreSQL (tests/service/conftest.py), with the real S5 LandXML and Bangor GeoJSON.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from alembic import command
from alembic.config import Config
from fastapi.testclient import TestClient
from sqlalchemy import text

from backend.app import create_app
from backend.database import MIGRATIONS_DIR, make_engine
from tests.service.conftest import TERRAIN_DIR, Service, make_settings

M_PER_US_SURVEY_FOOT = 1200.0 / 3937.0


def _upload(service: Service, site_id: int, kind: str, name: str, data: bytes, **form: str) -> object:
    return service.post(f"/api/v1/sites/{site_id}/{kind}", files={"file": (name, data)}, data=form)


def test_a_site_keeps_its_crs_and_says_what_its_coordinates_are(service: Service) -> None:
    created = service.post("/api/v1/sites", json={"name": "Stuttgart", "crs": {"epsg": 32632}})
    assert created.status_code == 201, created.text
    site = service.get(f"/api/v1/sites/{created.json()['id']}").json()
    assert site["crs"] == {"epsg": 32632, "origin_easting_m": 0.0, "origin_northing_m": 0.0, "rotation_deg": 0.0}
    assert site["crs_description"] == "EPSG:32632 (WGS 84 / UTM zone 32N), in metres"
    plain = service.post("/api/v1/sites", json={"name": "yard"}).json()
    assert plain["crs"] is None and "no geodetic reference" in plain["crs_description"]


@pytest.mark.parametrize(
    ("crs", "words"),
    [
        ({"epsg": 99999}, "EPSG:99999 is not a coordinate reference system the planner knows"),
        ({"epsg": 4326}, "is geographic (longitude/latitude in degrees), so it cannot be a site's CRS"),
        ({"epsg": 3857}, "Pseudo-Mercator) cannot be a site's CRS"),
    ],
)
def test_an_unusable_crs_is_refused_with_a_sentence_and_nothing_is_stored(
    service: Service, crs: dict[str, int], words: str
) -> None:
    response = service.post("/api/v1/sites", json={"name": "bad", "crs": crs})
    assert response.status_code == 422, response.text
    assert words in response.json()["detail"]
    assert response.json()["field"] == "crs"
    assert service.get("/api/v1/sites").json()["count"] == 0


def test_s5_needs_its_crs_on_a_site_with_one_and_is_transformed(service: Service) -> None:
    site = service.post("/api/v1/sites", json={"name": "Bridgeton", "crs": {"epsg": 26915}}).json()["id"]
    data = (TERRAIN_DIR / "abrman_landxml_S5.xml").read_bytes()
    asked = _upload(service, site, "terrain", "S5.xml", data)
    assert asked.status_code == 422 and asked.json()["field"] == "crs"
    assert "does not say which coordinate reference system" in asked.json()["detail"]
    placed = _upload(service, site, "terrain", "S5.xml", data, crs="ESRI:102696")
    assert placed.status_code == 201, placed.text
    summary = placed.json()["summary"]
    assert summary["crs"] == "ESRI:102696 (NAD_1983_StatePlane_Missouri_East_FIPS_2401_Feet)"
    assert summary["site_crs"] == "EPSG:26915 (NAD83 / UTM zone 15N), in metres"
    # README 3,031,113.95 ft^2 on the state plane; on UTM 15N the grid area is 0.055 % larger there.
    assert summary["planimetric_area_m2"] == pytest.approx(3_031_113.95 * M_PER_US_SURVEY_FOOT**2 * 1.00055, rel=1e-4)
    assert 720_000 < summary["min_x_m"] < 725_000  # UTM 15N easting of Bridgeton, Missouri


def test_a_local_grid_site_places_lonlat_polygons_about_its_origin(service: Service) -> None:
    # A local grid on UTM 19N with its origin at the Bangor map's middle, turned 10 degrees.
    crs = {"epsg": 32619, "origin_easting_m": 518_000.0, "origin_northing_m": 4_963_000.0, "rotation_deg": 10.0}
    site = service.post("/api/v1/sites", json={"name": "Bangor grid", "crs": crs}).json()["id"]
    mapping = {"t": "silty_sand", "m": "lean_clay", "s": "fat_clay", "ge": "gravel", "wa": None}
    response = _upload(
        service,
        site,
        "materials",
        "bangor.geojson",
        (TERRAIN_DIR / "mainehackerclub_bangor_surficialGeology.geojson").read_bytes(),
        class_property="CODE",
        class_mapping=json.dumps(mapping),
    )
    assert response.status_code == 201, response.text
    summary = response.json()["summary"]
    assert summary["crs"] == "OGC:CRS84 (WGS 84 (CRS84))"
    assert "local grid on EPSG:32619" in summary["site_crs"]
    assert summary["min_x_m"] < 0 < summary["max_x_m"] and summary["min_y_m"] < 0 < summary["max_y_m"]
    # README geodesic areas (t 5,773 ha), times UTM 19N's areal scale there (0.99921); a rotation keeps areas.
    assert summary["area_by_class_m2"]["silty_sand"] / 1e4 == pytest.approx(5773 * 0.99921, abs=1.0)


def test_an_upload_crs_that_proj_does_not_know_is_refused(service: Service) -> None:
    site = service.post("/api/v1/sites", json={"name": "Bridgeton", "crs": {"epsg": 26915}}).json()["id"]
    data = (TERRAIN_DIR / "abrman_landxml_S1.xml").read_bytes()
    response = _upload(service, site, "terrain", "S1.xml", data, crs="EPSG:0")
    assert response.status_code == 422 and response.json()["field"] == "crs"
    assert "not a coordinate reference system the planner knows" in response.json()["detail"]


def test_a_site_from_before_migration_0002_keeps_working_without_a_crs(tmp_path: Path, database_url: str) -> None:
    # Bring a fresh database to revision 0001 only, store a site and an upload's row as the old schema
    # had them, then start the service, which migrates to 0002.
    engine = make_engine(database_url)
    config = Config()
    config.set_main_option("script_location", str(MIGRATIONS_DIR))
    with engine.begin() as connection:
        config.attributes["connection"] = connection
        command.upgrade(config, "0001")
        connection.execute(
            text(
                "INSERT INTO sites (name, origin_x_m, origin_y_m, origin_elevation_m, notes, created_at) "
                "VALUES ('old yard', 0, 0, 0, '', CURRENT_TIMESTAMP)"
            )
        )
    engine.dispose()
    keys: list[str] = []
    settings = make_settings(tmp_path / "data", database_url)
    with TestClient(create_app(settings, announce=keys.append)) as client:
        service = Service(client, keys[0], settings)
        (site,) = service.get("/api/v1/sites").json()["data"]
        assert (site["name"], site["crs"]) == ("old yard", None)
        pad = b"ncols 2\nnrows 2\nxllcorner 0\nyllcorner 0\ncellsize 10\nNODATA_value -9999\n1 2\n3 4\n"
        assert _upload(service, site["id"], "terrain", "pad.asc", pad).status_code == 201
