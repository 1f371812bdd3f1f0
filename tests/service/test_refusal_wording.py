"""Upload notes and refusals say what was done and name their field (issue 24's held-out probe, items b-d).

On SQLite and PostgreSQL (tests/service/conftest.py), through the real parsers and routes.
"""

from __future__ import annotations

import re

import numpy as np

from tests.service.conftest import TERRAIN_DIR, Service
from tests.service.test_surveys import _counts, _lowered, _utm_site
from worksite_engine.site.linear_units import M_PER_US_SURVEY_FOOT
from worksite_engine.site.terrain_formats import parse_terrain

API = "/api/v1"
S5 = (TERRAIN_DIR / "abrman_landxml_S5.xml").read_bytes()
SF_TIF = (TERRAIN_DIR / "heremaps_tin-terrain_valid_raster.tif").read_bytes()


def _lv95_site(service: Service) -> int:
    created = service.post(f"{API}/sites", json={"name": "LV95", "crs": {"epsg": 2056}})
    assert created.status_code == 201, created.text
    return int(created.json()["id"])


def test_a_us_foot_landxml_read_in_lv95_says_once_how_x_y_and_elevations_were_read(service: Service) -> None:
    site_id = _lv95_site(service)
    uploaded = service.post(f"{API}/sites/{site_id}/terrain", files={"file": ("S5.xml", S5)}, data={"crs": "EPSG:2056"})
    assert uploaded.status_code == 201, uploaded.text
    summary = uploaded.json()["summary"]
    # The file's lowest elevation, read from its text (the third number of each <P>), in US survey feet.
    lowest_ft = min(float(p.split()[2]) for p in re.findall(rb"<P id=\"\d+\">([^<]+)</P>", S5))
    assert abs(summary["elevation_min_m"] - lowest_ft * M_PER_US_SURVEY_FOOT) < 1e-9
    notes = summary["notes"]
    assert not any(note.startswith("Converted") for note in notes), notes  # x, y were not converted from feet
    assert not any("stay in" in note for note in notes), notes  # the elevations were
    assert (
        "The LandXML file's x and y were read in its CRS's unit (1 unit = 1.0 m), not in USSurveyFoot; its "
        f"elevations were converted from USSurveyFoot to metres (1 USSurveyFoot = {M_PER_US_SURVEY_FOOT!r} m)."
    ) in notes


def test_a_geotiff_outside_the_site_crs_area_is_refused_naming_both_crs(service: Service) -> None:
    site_id = _lv95_site(service)
    before = _counts(service, site_id)
    refused = service.post(f"{API}/sites/{site_id}/terrain", files={"file": ("sf.tif", SF_TIF)})
    assert refused.status_code == 422, refused.text
    body = refused.json()
    assert body["field"] == "crs"
    assert body["detail"].startswith("The GeoTIFF, read in EPSG:3857 (WGS 84 / Pseudo-Mercator), lies at 37.7")
    assert "-122.49" in body["detail"]  # San Francisco, located through the file's own CRS
    assert "outside the area the site's EPSG:2056 (CH1903+ / LV95) is defined for" in body["detail"]
    assert _counts(service, site_id) == before


def test_a_placed_face_in_a_survey_hole_is_refused_beside_its_row(service: Service) -> None:
    site_id = _utm_site(service)
    design, _ = _lowered()
    uploaded = service.post(f"{API}/sites/{site_id}/design", files={"file": ("d.asc", design)}, data={"crs": "site"})
    assert uploaded.status_code == 201, uploaded.text
    gully = parse_terrain("gully.asc", (TERRAIN_DIR / "landlab_west_bijou_gully.asc").read_bytes())
    assert gully.elevation_m is not None and gully.cell_size_m is not None
    # A no-data cell inside the survey's extent whose neighbours are no-data too (no interpolation reaches it).
    rows, cols = np.nonzero(np.isnan(gully.elevation_m))
    row, col = next(
        (r, c)
        for r, c in zip(rows, cols, strict=True)
        if 0 < r < gully.elevation_m.shape[0] - 1
        and 0 < c < gully.elevation_m.shape[1] - 1
        and np.isnan(gully.elevation_m[r - 1 : r + 2, c - 1 : c + 2]).all()
    )
    x_m = gully.x0_m + (col + 0.5) * gully.cell_size_m
    y_m = gully.y0_m + (gully.elevation_m.shape[0] - row - 0.5) * gully.cell_size_m
    before = _counts(service, site_id)
    request = {
        "goals": [{"goal_id": "G", "region_id": "C1", "dump_ids": ["T1"], "tonnes": 200}],
        "fleet": [{"machine_model": "reference-midsize", "count": 1, "machine_rate_per_h": 90}],
        "dumps": [
            {
                "dump_id": "T1",
                "kind": "truck",
                "x_m": gully.x0_m + 60.0,
                "y_m": gully.y0_m + 130.0,
                "heading_rad": 0.0,
                "truck_count": 2,
                "haul_rate_t_per_h": 300,
            }
        ],
        "faces": [{"face_id": "W1", "x_m": x_m, "y_m": y_m, "region_id": "C1"}],
    }
    refused = service.post(f"{API}/sites/{site_id}/plans", json=request)
    assert refused.status_code == 422, refused.text
    assert refused.json()["field"] == "faces.0"
    assert refused.json()["detail"] == (
        f"face W1's toe ({x_m:.1f}, {y_m:.1f}) m is off the surveyed terrain (a hole or a no-data edge of the "
        "survey): move it onto surveyed ground"
    )
    assert _counts(service, site_id) == before
