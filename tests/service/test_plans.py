"""Design, cut/fill and shift plans over HTTP, on SQLite and PostgreSQL: the flow, access, bad input."""

from __future__ import annotations

import csv
import io

import tifffile

from tests.scheduling.plan_factories import MOUND_SITE, plan_request_document
from tests.service.conftest import Service
from worksite_engine.site.synthetic_site import SyntheticSite, esri_ascii_text

SITE = MOUND_SITE


def plan_body(tonnes: float = 120.0, machine: str = "reference-midsize") -> dict[str, object]:
    return plan_request_document(tonnes, machine=machine)


def site_with_surfaces(service: Service) -> int:
    site = service.post("/api/v1/sites", json={"name": "mound"}).json()
    terrain = service.post(
        f"/api/v1/sites/{site['id']}/terrain", files={"file": ("terrain.asc", esri_ascii_text(SITE.terrain()))}
    )
    assert terrain.status_code == 201, terrain.text
    design = service.post(
        f"/api/v1/sites/{site['id']}/design", files={"file": ("design.asc", esri_ascii_text(SITE.design()))}
    )
    assert design.status_code == 201, design.text
    assert abs(design.json()["summary"]["cut_fill"]["cut_bank_m3"] - SITE.mounds[0].volume_m3) < 0.01 * 1281
    return int(site["id"])


def test_site_design_cut_fill_plan_and_downloads(service: Service) -> None:
    site_id = site_with_surfaces(service)
    cut_fill = service.get(f"/api/v1/sites/{site_id}/cutfill").json()
    assert cut_fill["regions"][0]["region_id"] == "C1"
    assert cut_fill["heatmap"]["row_count"] == 60 and cut_fill["heatmap"]["column_count"] == 80
    rows = list(csv.DictReader(io.StringIO(service.get(f"/api/v1/sites/{site_id}/cutfill?format=csv").text)))
    assert len(rows) == 80 * 60
    tiff = service.get(f"/api/v1/sites/{site_id}/cutfill?format=geotiff")
    assert tiff.headers["content-type"] == "image/tiff"
    assert tifffile.imread(io.BytesIO(tiff.content)).shape == (60, 80)

    created = service.post(f"/api/v1/sites/{site_id}/plans", json=plan_body())
    assert created.status_code == 202, created.text
    plan = created.json()
    job = service.wait_for_job(f"/api/v1/jobs/{plan['job_id']}", timeout_s=240)
    assert job["status"] == "succeeded", job["message"]
    assert job["plan_id"] == plan["id"] and job["result_url"] == f"/api/v1/plans/{plan['id']}"
    # /jobs/{id}/result of a finished plan job points to the plan (See Other), not "no result yet".
    result = service.client.get(f"{job['url']}/result", headers=service.headers(), follow_redirects=False)
    assert result.status_code == 303 and result.headers["location"] == plan["url"]
    assert f"makes plan {plan['id']}" in result.json()["detail"] and plan["url"] in result.json()["detail"]
    assert service.get(f"{job['url']}/result").json()["id"] == plan["id"]  # a client that follows gets the plan
    for part in ("trajectory", "trajectory.csv", "solution.json"):
        refused = service.get(f"{job['url']}/result/{part}")
        assert refused.status_code == 409 and plan["url"] in refused.json()["detail"], part
    fetched = service.get(plan["url"]).json()
    summary = fetched["summary"]
    assert summary["status"] == "planned" and summary["totals"]["tonnes"] >= 120.0
    cycles = service.get(f"{plan['url']}/cycles").json()
    assert cycles["count"] == summary["totals"]["cycle_count"] and "control" in cycles["fuel_model"]
    first = cycles["data"][0]
    solution = service.get(f"{plan['url']}/trajectories/{first['trajectory_key']}").json()
    assert solution["status"] == "optimal" and solution["verification"]["passed"]
    table = list(csv.DictReader(io.StringIO(service.get(f"{plan['url']}/cycles?format=csv").text)))
    assert len(table) == cycles["count"] and table[0]["face_id"] == "W"
    vehicles = service.get(f"{plan['url']}/vehicles").json()
    vehicle_id = vehicles["data"][0]["vehicle_id"]
    trajectory = service.get(f"{plan['url']}/vehicles/{vehicle_id}/trajectory").json()
    assert trajectory["columns"]["t_s"] == sorted(trajectory["columns"]["t_s"])
    paths = service.get(f"{plan['url']}/paths").json()
    assert len(paths["features"]) == cycles["count"]
    listed = service.get(f"/api/v1/sites/{site_id}/plans").json()
    assert listed["count"] == 1
    other = service.post("/api/v1/sites", json={"name": "another site"}).json()
    outsider = service.make_key("site_manager", (other["id"],))
    fleet = service.make_key("fleet", (site_id,))
    for url in (
        plan["url"],
        f"{plan['url']}/vehicles",
        f"{plan['url']}/cycles",
        f"{plan['url']}/paths",
        f"{plan['url']}/trajectories/{first['trajectory_key']}",
        f"{plan['url']}/vehicles/{vehicle_id}/trajectory",
        f"/api/v1/sites/{site_id}/plans",
    ):
        assert service.get(url, outsider).status_code == 404, url
        assert service.get(url, fleet).status_code == 200, url  # fleet systems read plans
    assert service.get(f"{plan['url']}/trajectories/{'0' * 64}").status_code == 404
    assert service.get(f"{plan['url']}/vehicles/nobody/trajectory").status_code == 404


def test_plans_are_invisible_across_sites_and_read_only_for_fleet_keys(service: Service) -> None:
    site_id = site_with_surfaces(service)
    other = service.post("/api/v1/sites", json={"name": "elsewhere"}).json()
    outsider = service.make_key("site_manager", (other["id"],))
    fleet = service.make_key("fleet", (site_id,))
    assert service.get(f"/api/v1/sites/{site_id}/cutfill", outsider).status_code == 404
    assert service.post(f"/api/v1/sites/{site_id}/plans", outsider, json=plan_body()).status_code == 404
    assert service.post(f"/api/v1/sites/{site_id}/plans", fleet, json=plan_body()).status_code == 403
    assert service.get(f"/api/v1/sites/{site_id}/cutfill", fleet).status_code == 200
    assert service.get("/api/v1/plans/999").status_code == 404


def test_bad_plan_input_is_refused_with_a_sentence_and_nothing_is_stored(service: Service) -> None:
    site = service.post("/api/v1/sites", json={"name": "empty"}).json()
    no_design = service.post(f"/api/v1/sites/{site['id']}/plans", json=plan_body())
    assert no_design.status_code == 409 and "terrain" in no_design.json()["detail"]
    site_id = site_with_surfaces(service)
    too_much = service.post(f"/api/v1/sites/{site_id}/plans", json=plan_body(tonnes=90_000))
    assert too_much.status_code == 422 and "cut region C1 holds" in too_much.json()["detail"]
    unknown = service.post(f"/api/v1/sites/{site_id}/plans", json=plan_body(machine="tonka"))
    assert unknown.status_code == 422 and "tonka" in unknown.json()["detail"]
    empty_fleet = dict(plan_body(), fleet=[])
    assert service.post(f"/api/v1/sites/{site_id}/plans", json=empty_fleet).status_code == 422
    negative = plan_body()
    negative["fleet"] = [{"machine_model": "reference-midsize", "count": 1, "machine_rate_per_h": -5}]
    assert service.post(f"/api/v1/sites/{site_id}/plans", json=negative).status_code == 422
    assert service.get(f"/api/v1/sites/{site_id}/plans").json()["count"] == 0
    elsewhere = SyntheticSite(50.0, 50.0, (), x0_m=10_000.0, y0_m=10_000.0)
    design = service.post(
        f"/api/v1/sites/{site_id}/design", files={"file": ("far.asc", esri_ascii_text(elsewhere.design()))}
    )
    assert design.status_code == 422 and "does not overlap the terrain" in design.json()["detail"]
    files = service.get(f"/api/v1/sites/{site_id}/files").json()
    assert [f["kind"] for f in files["data"]] == ["terrain", "design"]
