"""The dashboard is served at ``/`` beside the API: built files, the SPA fallback, caching, and a missing build."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from fastapi.testclient import TestClient

from backend.app import create_app
from tests.service.conftest import TERRAIN_DIR, Service, make_settings

INDEX = "<!doctype html><title>Worksite Planner</title><div id=root></div>"


def _build(folder: Path) -> Path:
    (folder / "assets").mkdir(parents=True)
    (folder / "index.html").write_text(INDEX)
    (folder / "assets" / "index-abc123.js").write_text("console.log('dashboard')")
    (folder / "favicon.svg").write_text("<svg xmlns='http://www.w3.org/2000/svg'/>")
    return folder


def _client(tmp_path: Path, dashboard_dir: Path) -> TestClient:
    settings = make_settings(tmp_path / "data", f"sqlite:///{tmp_path / 'app.db'}", dashboard_dir=dashboard_dir)
    return TestClient(create_app(settings, announce=lambda _key: None))


def test_built_files_deep_links_and_api_misses(tmp_path: Path) -> None:
    with _client(tmp_path, _build(tmp_path / "dist")) as client:
        root = client.get("/")
        assert root.status_code == 200 and root.text == INDEX
        assert root.headers["cache-control"] == "no-cache"
        deep = client.get("/sites/3/results/7")  # a client route: the app's page, which routes itself
        assert deep.status_code == 200 and deep.text == INDEX
        asset = client.get("/assets/index-abc123.js")
        assert asset.status_code == 200 and "dashboard" in asset.text
        assert asset.headers["cache-control"] == "public, max-age=31536000, immutable"
        assert client.get("/favicon.svg").status_code == 200
        assert client.get("/assets/index-gone.js").status_code == 404  # never HTML in place of a script
        miss = client.get("/api/v1/no-such-route")
        assert miss.status_code == 404 and "does not exist" in miss.json()["detail"]
        assert client.get("/api/v1/health").json() == {"status": "ok"}
        assert client.get("/openapi.json").status_code == 200
        assert client.get("/../../etc/passwd").text in (INDEX, "")  # no escape from the build folder


def test_a_missing_build_says_how_to_make_it(tmp_path: Path) -> None:
    with _client(tmp_path, tmp_path / "not-built") as client:
        page = client.get("/sites")
        assert page.status_code == 503
        assert "scripts/build_frontend.sh" in page.text
        assert client.get("/api/v1/health").status_code == 200


def test_me_names_the_role_and_sites(service: Service) -> None:
    site = service.post("/api/v1/sites", json={"name": "one"}).json()["id"]
    assert service.get("/api/v1/me").json() == {"key_id": 1, "role": "admin", "can_write": True, "site_ids": None}
    fleet = service.make_key("fleet", (site,))
    me = service.get("/api/v1/me", fleet).json()
    assert (me["role"], me["can_write"], me["site_ids"]) == ("fleet", False, [site])
    assert service.client.get("/api/v1/me").status_code == 401


def test_rasters_give_the_terrain_elevation_and_soil_classes(service: Service) -> None:
    site = service.post("/api/v1/sites", json={"name": "gully"}).json()["id"]
    assert service.get(f"/api/v1/sites/{site}/rasters").status_code == 409
    terrain = (TERRAIN_DIR / "landlab_west_bijou_gully.asc").read_bytes()
    uploaded = service.post(f"/api/v1/sites/{site}/terrain", files={"file": ("gully.asc", terrain)})
    assert uploaded.status_code == 201, uploaded.text
    summary = uploaded.json()["summary"]
    grids = service.get(f"/api/v1/sites/{site}/rasters").json()
    assert max(grids["row_count"], grids["column_count"]) <= 257
    assert len(grids["elevation_m"]) == grids["row_count"]
    assert {len(row) for row in grids["elevation_m"]} == {grids["column_count"]}
    low, high = grids["elevation_range_m"]
    # Sampled points lie within the surveyed range, and span most of it. At the survey's edge the
    # surface carries a cell's slope out to its edge (decision 721: planes exact up to the edge), so a
    # point may pass the outermost centres by at most half a cell's step along each axis.
    survey = np.loadtxt(TERRAIN_DIR / "landlab_west_bijou_gully.asc", skiprows=6)
    survey[survey == 0.0] = np.nan  # the file's NODATA_value
    half_steps_m = sum(float(np.nanmax(np.abs(np.diff(survey, axis=axis)))) / 2.0 for axis in (0, 1))
    assert summary["elevation_min_m"] - half_steps_m <= low < high <= summary["elevation_max_m"] + half_steps_m
    assert high - low > 0.8 * (summary["elevation_max_m"] - summary["elevation_min_m"])
    assert grids["soil_classes"] == [] and {v for row in grids["soil_class_index"] for v in row} == {-1}
    other = service.post("/api/v1/sites", json={"name": "other"}).json()["id"]
    fleet = service.make_key("fleet", (other,))
    assert service.get(f"/api/v1/sites/{site}/rasters", fleet).status_code == 404


def test_rasters_map_soil_classes_from_a_material_grid(service: Service) -> None:
    cells = 64
    site = service.post("/api/v1/sites", json={"name": "grid"}).json()["id"]
    heights = "\n".join(",".join(str(1.0 + 0.01 * c) for c in range(cells)) for _ in range(cells))
    service.post(
        f"/api/v1/sites/{site}/terrain", files={"file": ("t.csv", heights.encode())}, data={"cell_size_m": "1"}
    )
    west_gravel = "\n".join(
        ",".join("gravel" if c < cells // 2 else "lean_clay" for c in range(cells)) for _ in range(cells)
    )
    materials = service.post(
        f"/api/v1/sites/{site}/materials", files={"file": ("m.csv", west_gravel.encode())}, data={"cell_size_m": "1"}
    )
    assert materials.status_code == 201, materials.text
    grids = service.get(f"/api/v1/sites/{site}/rasters").json()
    assert sorted(grids["soil_classes"]) == ["gravel", "lean_clay"]
    middle = grids["soil_class_index"][grids["row_count"] // 2]
    west, east = grids["soil_classes"][middle[0]], grids["soil_classes"][middle[-1]]
    assert (west, east) == ("gravel", "lean_clay")
