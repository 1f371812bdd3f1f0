"""The whole flow over HTTP: site -> terrain and materials -> scenario -> job -> progress -> result -> files."""

from __future__ import annotations

import csv
import io
import json

import numpy as np

from tests.service.conftest import TERRAIN_DIR, Service, reference_scenario


def _material_grid_for_asc() -> bytes:
    """A soil-class grid on the West Bijou DEM's own extent (43 x 89 cells of 3 m): sand west, gravel east."""
    rows = [",".join("sand" if column < 20 else "gravel" for column in range(43)) for _ in range(89)]
    return ("\n".join(rows) + "\n").encode()


def test_site_to_downloaded_trajectory(service: Service) -> None:
    site = service.post("/api/v1/sites", json={"name": "West Bijou pit", "notes": "flow test"}).json()
    terrain = service.post(
        f"/api/v1/sites/{site['id']}/terrain",
        files={"file": ("west_bijou_gully.asc", (TERRAIN_DIR / "landlab_west_bijou_gully.asc").read_bytes())},
    )
    assert terrain.status_code == 201, terrain.text
    assert terrain.json()["summary"]["valid_cell_count"] == 1088
    materials = service.post(
        f"/api/v1/sites/{site['id']}/materials",
        files={"file": ("soil.csv", _material_grid_for_asc())},
        data={"cell_size_m": "3", "origin_x_m": "559705", "origin_y_m": "4380220"},
    )
    assert materials.status_code == 201, materials.text
    shares = materials.json()["summary"]["class_shares"]
    assert abs(shares["sand"] - 20 / 43) < 1e-9 and abs(shares["gravel"] - 23 / 43) < 1e-9
    fetched = service.get(f"/api/v1/sites/{site['id']}").json()
    assert fetched["terrain_file_id"] == terrain.json()["id"]
    assert fetched["material_file_id"] == materials.json()["id"]

    # The report's scene lies off the gully's terrain (refused, 422); moved onto it, it is taken.
    scene = reference_scenario()
    assert service.post(f"/api/v1/sites/{site['id']}/scenarios", json=scene).status_code == 422
    for pose in ("start", "end"):
        scene[pose]["x_m"] += 559_760.0
        scene[pose]["y_m"] += 4_380_330.0
    scenario = service.post(f"/api/v1/sites/{site['id']}/scenarios", json=scene)
    assert scenario.status_code == 201, scenario.text
    submitted = service.post("/api/v1/jobs", json={"scenario_id": scenario.json()["id"]})
    assert submitted.status_code == 202
    job_url = submitted.headers["location"]
    assert submitted.json()["status"] == "queued"

    # Follow the job over Server-Sent Events until it ends; progress never runs backwards.
    events = []
    with service.client.stream("GET", f"{job_url}/events", headers=service.headers()) as stream:
        kind = None
        for line in stream.iter_lines():
            if line.startswith("event: "):
                kind = line.removeprefix("event: ")
            elif line.startswith("data: ") and kind == "job":
                events.append(json.loads(line.removeprefix("data: ")))
    statuses = [event["status"] for event in events]
    assert statuses[-1] == "succeeded", events[-1]
    progress = [event["progress"] for event in events]
    assert progress == sorted(progress) and progress[-1] == 1.0
    # Progress short of the end is a real milestone, never a timer (a fast solve may show no iteration).
    milestones = [event["message"] for event in events if event["status"] == "running" and event["progress"] < 1.0]
    real = ("starting", "building the optimization problem")
    assert all(m in real or m.startswith("IPOPT iteration") for m in milestones), milestones

    result = service.get(f"{job_url}/result").json()
    assert result["status"] == "optimal"
    assert result["verification"]["passed"]
    trajectory = service.get(result["trajectory_url"]).json()
    columns = trajectory["columns"]
    assert trajectory["point_count"] == result["point_count"] == len(columns["t_s"])

    csv_response = service.get(result["csv_url"])
    disposition = csv_response.headers["content-disposition"]
    assert 'filename="West-Bijou-pit_transport-reference_' in disposition and '.csv"; filename*=' in disposition
    rows = list(csv.DictReader(io.StringIO(csv_response.text)))
    assert len(rows) == len(columns["t_s"])
    for name, values in columns.items():
        if name == "stage":
            assert [row[name] for row in rows] == values
        else:
            np.testing.assert_allclose([float(row[name]) for row in rows], values, rtol=1e-5, atol=1e-9)

    json_response = service.get(result["json_url"])
    assert '.json"; filename*=' in json_response.headers["content-disposition"]
    solution = json_response.json()
    assert solution["fuel_g"] == result["fuel_g"] and solution["trajectory"] == columns
    # The time column's end is the cycle time the summary reports, to the stored 7 significant digits.
    assert abs(columns["t_s"][-1] - result["cycle_time_s"]) <= 5e-7 * result["cycle_time_s"]


def test_gzip_trajectory_is_the_same_document(service: Service) -> None:
    site = service.post("/api/v1/sites", json={"name": "gzip"}).json()
    scenario = service.post(f"/api/v1/sites/{site['id']}/scenarios", json=reference_scenario()).json()
    job_url = service.post("/api/v1/jobs", json={"scenario_id": scenario["id"]}).headers["location"]
    assert service.wait_for_job(job_url)["status"] == "succeeded"
    plain = service.client.get(
        f"{job_url}/result/trajectory", headers={**service.headers(), "Accept-Encoding": "identity"}
    )
    assert "content-encoding" not in plain.headers
    zipped = service.client.get(
        f"{job_url}/result/trajectory", headers={**service.headers(), "Accept-Encoding": "gzip"}
    )
    assert zipped.headers.get("content-encoding") == "gzip"
    assert zipped.json() == plain.json()


def test_a_gear_search_reaches_the_fleet_system(service: Service) -> None:
    site = service.post("/api/v1/sites", json={"name": "gears"}).json()
    document = reference_scenario(gear_selection="search")
    scenario = service.post(f"/api/v1/sites/{site['id']}/scenarios", json=document).json()
    job_url = service.post("/api/v1/jobs", json={"scenario_id": scenario["id"]}).headers["location"]
    assert service.wait_for_job(job_url)["status"] == "succeeded"
    result = service.get(f"{job_url}/result").json()
    trials = result["gear_search"]
    assert len(trials) > 1 and trials[0]["kept"]
    assert all(len(trial["gears"]) == len(result["stages"]) for trial in trials)
    solved = [trial["cost"] for trial in trials if trial["status"] == "optimal"]
    assert result["cost"] == min(solved)
    assert all(stage["gear"] >= 1 and stage["gear_ratio"] > 0 for stage in result["stages"])
