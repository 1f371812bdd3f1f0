"""A site in UTM 13N with the gully survey: cut/fill over its ragged no-data edges, and refusals that store nothing.

On SQLite and PostgreSQL (tests/service/conftest.py). The gully survey is tests/data/terrain's
landlab_west_bijou_gully.asc: 43 x 89 cells of 3 m from (559705, 4380220), 1,088 valid cells
(9,792 m^2) and 2,739 NODATA (= 0) cells, in UTM zone 13N (inferred; the README says why).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from tests.service.conftest import TERRAIN_DIR, Service, reference_scenario
from worksite_engine.site.terrain_formats import parse_terrain

API = "/api/v1"
GULLY = (TERRAIN_DIR / "landlab_west_bijou_gully.asc").read_bytes()
SURVEYED_M2 = 1088 * 9.0
WEST, SOUTH, EAST, NORTH = 559_705.0, 4_380_220.0, 559_705.0 + 43 * 3.0, 4_380_220.0 + 89 * 3.0
EXTENT = f"x {WEST:.1f} to {EAST:.1f} m, y {SOUTH:.1f} to {NORTH:.1f} m"


def _lowered(keep_west_of_m: float = math.inf) -> tuple[bytes, int]:
    """The gully 0.5 m lower as an ESRI grid (nodata -9999), its cells east of ``keep_west_of_m`` dropped;
    and how many valid cells it keeps."""
    gully = parse_terrain("gully.asc", GULLY)
    assert gully.elevation_m is not None
    centres_x = gully.x0_m + (np.arange(43) + 0.5) * 3.0
    z = np.where(centres_x[None, :] < keep_west_of_m, gully.elevation_m - 0.5, np.nan)
    header = f"ncols 43\nnrows 89\nxllcorner {gully.x0_m}\nyllcorner {gully.y0_m}\ncellsize 3\nNODATA_value -9999\n"
    rows = "\n".join(" ".join("-9999" if not np.isfinite(v) else repr(float(v)) for v in row) for row in z)
    return (header + rows + "\n").encode(), int(np.isfinite(z).sum())  # every digit kept: the closed form is exact


def _utm_site(service: Service) -> int:
    created = service.post(f"{API}/sites", json={"name": "West Bijou", "crs": {"epsg": 32613}})
    assert created.status_code == 201, created.text
    site_id = int(created.json()["id"])
    terrain = service.post(
        f"{API}/sites/{site_id}/terrain", files={"file": ("gully.asc", GULLY)}, data={"crs": "EPSG:32613"}
    )
    assert terrain.status_code == 201, terrain.text
    summary = terrain.json()["summary"]
    assert (summary["kind"], summary["valid_cell_count"], summary["nodata_cell_count"]) == ("grid", 1088, 2739)
    assert summary["planimetric_area_m2"] == pytest.approx(SURVEYED_M2, rel=1e-12)
    return site_id


def _counts(service: Service, site_id: int) -> tuple[int, int, int, int]:
    def count(url: str) -> int:
        response = service.get(url)
        assert response.status_code == 200, response.text
        return int(response.json()["count"])

    return (
        count(f"{API}/sites/{site_id}/files"),
        count(f"{API}/sites/{site_id}/scenarios"),
        count(f"{API}/sites/{site_id}/plans"),
        count(f"{API}/jobs?site_id={site_id}"),
    )


def test_the_gully_and_a_design_half_a_metre_below_cut_half_a_metre_over_its_surveyed_area(service: Service) -> None:
    site_id = _utm_site(service)
    design, _ = _lowered()
    uploaded = service.post(
        f"{API}/sites/{site_id}/design", files={"file": ("design.asc", design)}, data={"crs": "site"}
    )
    assert uploaded.status_code == 201, uploaded.text
    on_upload = uploaded.json()["summary"]["cut_fill"]
    assert on_upload["cut_bank_m3"] == pytest.approx(0.5 * SURVEYED_M2, rel=1e-9)  # 4,896 m^3, not 4,338
    for cell_size_m in (0.7, 1.0, 5.0):
        report = service.get(f"{API}/sites/{site_id}/cutfill", params={"cell_size_m": cell_size_m})
        assert report.status_code == 200, report.text
        volumes = report.json()["volumes"]
        assert volumes["cut_bank_m3"] == pytest.approx(0.5 * SURVEYED_M2, rel=1e-9)
        assert volumes["compared_area_m2"] == pytest.approx(SURVEYED_M2, rel=1e-9)
        assert volumes["terrain_surveyed_area_m2"] == pytest.approx(SURVEYED_M2, rel=1e-12)
        assert volumes["design_surveyed_area_m2"] == pytest.approx(SURVEYED_M2, rel=1e-12)
        assert report.json()["notes"] == []
    csv_rows = service.get(f"{API}/sites/{site_id}/cutfill", params={"format": "csv"}).text.strip().splitlines()
    assert csv_rows[0] == "x_m,y_m,current_m,design_m,cut_m,area_m2"
    columns = np.array([[float(v) for v in row.split(",")] for row in csv_rows[1:]])
    assert float((columns[:, 4] * columns[:, 5]).sum()) == pytest.approx(0.5 * SURVEYED_M2, rel=1e-4)  # 4 decimals


def test_a_design_over_part_of_the_survey_is_compared_on_the_overlap_and_says_how_much(service: Service) -> None:
    site_id = _utm_site(service)
    design, kept_cells = _lowered(keep_west_of_m=559_770.0)
    uploaded = service.post(f"{API}/sites/{site_id}/design", files={"file": ("west.asc", design)}, data={"crs": "site"})
    assert uploaded.status_code == 201, uploaded.text
    overlap_m2 = kept_cells * 9.0
    sentence = (
        f"The design covers {overlap_m2:,.0f} m2 of the terrain survey's {SURVEYED_M2:,.0f} m2 "
        f"({100 * overlap_m2 / SURVEYED_M2:.1f} %): cut and fill are compared on that overlap only."
    )
    assert sentence in uploaded.json()["summary"]["notes"]
    report = service.get(f"{API}/sites/{site_id}/cutfill").json()
    assert report["notes"] == [sentence]
    assert report["volumes"]["compared_area_m2"] == pytest.approx(overlap_m2, rel=1e-9)
    assert report["volumes"]["terrain_surveyed_area_m2"] == pytest.approx(SURVEYED_M2, rel=1e-12)
    assert report["volumes"]["design_surveyed_area_m2"] == pytest.approx(overlap_m2, rel=1e-12)
    # Within the design's last half cell, inside the survey, the terrain interpolates towards its next cell and the
    # design along its own edge (one-sided slope): on this curved ground the depth there is not 0.5 m exactly.
    assert report["volumes"]["cut_bank_m3"] == pytest.approx(0.5 * overlap_m2, rel=0.005)


def test_a_scenario_off_the_terrain_is_refused_with_the_pose_and_the_extent_and_nothing_is_stored(
    service: Service,
) -> None:
    site_id = _utm_site(service)
    before = _counts(service, site_id)
    scene = reference_scenario()  # the report's scene about (0, 0), in local metres
    refused = service.post(f"{API}/sites/{site_id}/scenarios", json=scene)
    assert refused.status_code == 422, refused.text
    assert refused.json()["field"] == "start"
    start = scene["start"]
    assert refused.json()["detail"] == (
        f"the start pose ({start['x_m']:.1f}, {start['y_m']:.1f}) m is off the site's terrain, which covers {EXTENT}: "
        "give it in the site's coordinates, on the terrain"
    )
    assert _counts(service, site_id) == before
    # The same scene moved onto the gully is taken.
    document = reference_scenario()
    for pose in ("start", "end"):
        document[pose] = {**document[pose], "x_m": document[pose]["x_m"] + 559_760.0}
        document[pose]["y_m"] += 4_380_330.0
    assert service.post(f"{API}/sites/{site_id}/scenarios", json=document).status_code == 201
    # A site with no terrain keeps taking any pose (the report's scene on a local grid).
    plain = service.post(f"{API}/sites", json={"name": "yard"}).json()["id"]
    assert service.post(f"{API}/sites/{plain}/scenarios", json=reference_scenario()).status_code == 201


def test_a_plan_with_a_truck_stand_off_the_terrain_is_refused_and_nothing_is_stored(service: Service) -> None:
    site_id = _utm_site(service)
    design, _ = _lowered()
    uploaded = service.post(f"{API}/sites/{site_id}/design", files={"file": ("d.asc", design)}, data={"crs": "site"})
    assert uploaded.status_code == 201, uploaded.text
    before = _counts(service, site_id)
    request = {
        "goals": [{"goal_id": "G", "region_id": "C1", "dump_ids": ["T1"], "tonnes": 200}],
        "fleet": [{"machine_model": "reference-midsize", "count": 1, "machine_rate_per_h": 90}],
        "dumps": [
            {
                "dump_id": "T1",
                "kind": "truck",
                "x_m": 14.0,
                "y_m": -4.0,
                "heading_rad": 0.0,
                "truck_count": 2,
                "haul_rate_t_per_h": 300,
            }
        ],
    }
    refused = service.post(f"{API}/sites/{site_id}/plans", json=request)
    assert refused.status_code == 422, refused.text
    assert refused.json()["field"] == "dumps.0"
    assert refused.json()["detail"] == (
        f"truck stand T1 (14.0, -4.0) m is off the site's terrain, which covers {EXTENT}: "
        "give it in the site's coordinates, on the terrain"
    )
    assert _counts(service, site_id) == before


def test_a_crs_the_file_and_the_request_disagree_on_is_refused_with_both_named(service: Service) -> None:
    site_id = service.post(f"{API}/sites", json={"name": "San Francisco", "crs": {"epsg": 32610}}).json()["id"]
    raster = (TERRAIN_DIR / "heremaps_tin-terrain_valid_raster.tif").read_bytes()  # declares EPSG:3857
    refused = service.post(
        f"{API}/sites/{site_id}/terrain", files={"file": ("raster.tif", raster)}, data={"crs": "EPSG:32610"}
    )
    assert refused.status_code == 422, refused.text
    assert refused.json()["field"] == "crs"
    detail = refused.json()["detail"]
    assert "declares EPSG:3857 (WGS 84 / Pseudo-Mercator) but the upload says EPSG:32610 (WGS 84 / UTM zone 10N)" in (
        detail
    )
    assert _counts(service, site_id) == (0, 0, 0, 0)
