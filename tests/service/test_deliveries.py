"""A job's trajectory delivered to a vehicle end to end: the API, ``worksite gateway`` and ``worksite vehicle``
as separate processes on a real udp_multicast bus, on SQLite and PostgreSQL.

The cycle is on the West Bijou survey's UTM site (issue 24): the plan goes out from the site's origin, and
the vehicle's relative telemetry comes back in site coordinates."""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from tests.bridge.bus_helpers import multicast_settings
from tests.service.conftest import REPO, Service, reference_scenario
from tests.shifted_scene import GULLY_CORNER_M, SHIFT_M, cycle_document, gully_asc

VEHICLE_ADDRESS = 0x85


def _process(args: list[str], env: dict[str, str]) -> subprocess.Popen[str]:
    return subprocess.Popen(
        [sys.executable, "-m", "backend.cli", *args],
        env={**os.environ, "PYTHONPATH": str(REPO), **env},
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


def _stop(process: subprocess.Popen[str]) -> None:
    process.terminate()
    try:
        process.wait(10)
    except subprocess.TimeoutExpired:
        process.kill()


def _wait(service: Service, url: str, done: Any, timeout_s: float = 60.0) -> dict[str, Any]:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        body = service.get(url).json()
        if done(body):
            return dict(body)
        time.sleep(0.05)
    raise AssertionError(f"{url} did not get there in {timeout_s} s: {body}")


@pytest.fixture
def cycle_job(service: Service) -> dict[str, Any]:
    site = service.post("/api/v1/sites", json={"name": "bridge", "crs": {"epsg": 32613}}).json()
    terrain = service.post(
        f"/api/v1/sites/{site['id']}/terrain", files={"file": ("gully.asc", gully_asc())}, data={"crs": "EPSG:32613"}
    )
    assert terrain.status_code == 201, terrain.text
    scenario = service.post(f"/api/v1/sites/{site['id']}/scenarios", json=cycle_document(*SHIFT_M)).json()
    job_url = service.post("/api/v1/jobs", json={"scenario_id": scenario["id"]}).headers["location"]
    job = service.wait_for_job(job_url)
    assert job["status"] == "succeeded", job["message"]
    return job


@pytest.fixture
def bus(service: Service, tmp_path: Path) -> Iterator[dict[str, str]]:
    settings = multicast_settings()
    env = {
        "WORKSITE_DATA_DIR": str(service.settings.data_dir),
        "WORKSITE_DATABASE_URL": service.settings.database_url,
        "WORKSITE_CAN_INTERFACE": settings.interface,
        "WORKSITE_CAN_CHANNEL": settings.channel,
        "WORKSITE_CAN_LOG_PATH": str(tmp_path / "gateway.log"),
    }
    yield env


def test_a_plan_reaches_the_vehicle_process_and_survives_a_gateway_restart(
    service: Service, cycle_job: dict[str, Any], bus: dict[str, str], tmp_path: Path
) -> None:
    created = service.post(
        "/api/v1/vehicles", json={"site_id": cycle_job["site_id"], "name": "loader 5", "can_address": VEHICLE_ADDRESS}
    )
    assert created.status_code == 201, created.text
    vehicle = created.json()
    key_file = tmp_path / "loader5.key"
    key_file.write_text(vehicle["key_hex"])
    assert "key_hex" not in service.get(vehicle["url"]).json()  # shown once
    channel = f"{bus['WORKSITE_CAN_INTERFACE']}:{bus['WORKSITE_CAN_CHANNEL']}"
    machine = _process(
        ["vehicle", "--bus", channel, "--vehicle-id", str(VEHICLE_ADDRESS), "--key-file", str(key_file)], {}
    )
    gateway = _process(["gateway"], bus)
    try:
        response = service.post(f"{cycle_job['url']}/result/deliveries", json={"vehicle_id": vehicle["id"]})
        assert response.status_code == 202, response.text
        delivery = response.json()
        assert delivery["status"] == "queued" and delivery["sequence"] == 1
        assert (delivery["origin_x_m"], delivery["origin_y_m"]) == GULLY_CORNER_M
        # The gateway is stopped in the middle of the transfer and started again: the transfer resumes.
        sending = _wait(service, delivery["url"], lambda d: d["status"] != "queued" and d["chunks_acked"] > 100)
        assert sending["status"] == "sending" and sending["chunks_total"] > sending["chunks_acked"]
        gateway.kill()
        gateway.wait()
        gateway = _process(["gateway"], bus)
        done = _wait(service, delivery["url"], lambda d: d["status"] in ("delivered", "failed"))
        assert done["status"] == "delivered", done["reason"]
        assert done["chunks_acked"] == done["chunks_total"] and done["attempts"] == 2
        telemetry = _wait(
            service, f"{vehicle['url']}/telemetry", lambda t: t.get("plan_id") == delivery["id"], timeout_s=10
        )
        assert telemetry["state"] in ("preparing", "driving", "done")
        # Sent relative to the site's origin, it is stored in site coordinates: on the plan (tracking ~1 m).
        plan = service.get(f"{cycle_job['url']}/result/trajectory").json()["columns"]
        gap_m = min(
            math.hypot(x - telemetry["x_m"], y - telemetry["y_m"])
            for x, y in zip(plan["x_m"], plan["y_m"], strict=True)
        )
        assert gap_m < 2.0, (telemetry["x_m"], telemetry["y_m"])
        listed = service.get("/api/v1/vehicles").json()
        assert listed["count"] == 1 and listed["data"][0]["telemetry"]["plan_id"] == delivery["id"]
        with service.client.stream("GET", f"{vehicle['url']}/telemetry/events", headers=service.headers()) as events:
            first = next(line for line in events.iter_lines() if line.startswith("data:"))
        assert json.loads(first.removeprefix("data: "))["plan_id"] == delivery["id"]
    finally:
        _stop(gateway)
        _stop(machine)
    log = Path(bus["WORKSITE_CAN_LOG_PATH"])
    decoded = subprocess.run(
        [sys.executable, "-m", "cantools", "decode", str(log.with_suffix(".dbc"))],
        stdin=log.open(),
        capture_output=True,
        text=True,
        check=True,
    ).stdout
    assert "PlanTransfer_80_85(" in decoded and "SitePosition_85_FF(" in decoded and "Unknown frame" not in decoded


def test_delivery_refusals_store_nothing(service: Service) -> None:
    # A transport solution: quick to solve, and its trajectory has no bucket angle to send.
    site_id = service.post("/api/v1/sites", json={"name": "refusals"}).json()["id"]
    scenario = service.post(f"/api/v1/sites/{site_id}/scenarios", json=reference_scenario()).json()
    job_url = service.post("/api/v1/jobs", json={"scenario_id": scenario["id"]}).headers["location"]
    cycle_job = service.wait_for_job(job_url)
    vehicle = service.post("/api/v1/vehicles", json={"site_id": site_id, "name": "a", "can_address": 0x89}).json()
    taken = service.post("/api/v1/vehicles", json={"site_id": site_id, "name": "b", "can_address": 0x89})
    assert taken.status_code == 409 and "already vehicle" in taken.json()["detail"]
    other_site = service.post("/api/v1/sites", json={"name": "elsewhere"}).json()
    outsider = service.make_key("site_manager", (other_site["id"],))
    fleet = service.make_key("fleet", (site_id,))
    url = f"{cycle_job['url']}/result/deliveries"
    assert service.get(vehicle["url"], key=outsider).status_code == 404
    assert service.post(url, key=outsider, json={"vehicle_id": vehicle["id"]}).status_code == 404
    assert service.post(url, key=fleet, json={"vehicle_id": vehicle["id"]}).status_code == 403
    assert service.get(vehicle["url"], key=fleet).status_code == 200
    assert service.get("/api/v1/vehicles", key=outsider).json()["count"] == 0
    stranger = service.post(
        "/api/v1/vehicles", json={"site_id": other_site["id"], "name": "c", "can_address": 0x8A}
    ).json()
    wrong_site = service.post(url, json={"vehicle_id": stranger["id"]})
    assert wrong_site.status_code == 409 and "works on site" in wrong_site.json()["detail"]
    no_bucket = service.post(url, json={"vehicle_id": vehicle["id"]})
    assert no_bucket.status_code == 409 and "bucket_angle_rad" in no_bucket.json()["detail"]
    assert service.get(f"{vehicle['url']}/telemetry").status_code == 404
    assert service.get(url).json()["count"] == 0


def test_the_service_shows_delivered_only_for_a_plan_that_started(
    service: Service, cycle_job: dict[str, Any], bus: dict[str, str], tmp_path: Path
) -> None:
    """Issue 26: a vehicle killed while preparing runs the plan after its restart, and only then is it
    ``delivered``; a plan a vehicle holds in a safe stop is ``failed`` with the vehicle's reason."""
    from worksite_engine.bridge.bus.exchange import run_exchange
    from worksite_engine.bridge.bus.link import CanLink
    from worksite_engine.bridge.bus.settings import BusSettings
    from worksite_engine.bridge.command_sender import STOP, CommandSender, FreshnessCounter

    vehicle = service.post(
        "/api/v1/vehicles", json={"site_id": cycle_job["site_id"], "name": "loader 5", "can_address": VEHICLE_ADDRESS}
    ).json()
    key_file = tmp_path / "loader5.key"
    key_file.write_text(vehicle["key_hex"])
    channel = f"{bus['WORKSITE_CAN_INTERFACE']}:{bus['WORKSITE_CAN_CHANNEL']}"
    args = ["vehicle", "--bus", channel, "--vehicle-id", str(VEHICLE_ADDRESS), "--key-file", str(key_file)]
    machine = _process(args, {})
    gateway = _process(["gateway"], bus)
    url = f"{cycle_job['url']}/result/deliveries"
    try:
        first = service.post(url, json={"vehicle_id": vehicle["id"]}).json()
        transferred = _wait(
            service, first["url"], lambda d: d["chunks_total"] and d["chunks_acked"] == d["chunks_total"]
        )
        machine.kill()  # preparing takes seconds: the vehicle dies before the plan starts
        machine.wait()
        assert service.get(first["url"]).json()["status"] == "sending", transferred
        machine = _process(args, {})
        done = _wait(service, first["url"], lambda d: d["status"] in ("delivered", "failed"), timeout_s=90)
        assert done["status"] == "delivered", done["reason"]
        # The stored telemetry follows within a write period (0.5 s) and a burst: the plan runs.
        _wait(
            service,
            f"{vehicle['url']}/telemetry",
            lambda t: t.get("plan_id") == first["id"] and t.get("state") in ("driving", "done"),
            timeout_s=10,
        )
        # An authenticated Stop (as a site's safety system would send it), then another plan: it is held.
        settings = BusSettings(bus["WORKSITE_CAN_INTERFACE"], bus["WORKSITE_CAN_CHANNEL"])
        with CanLink(settings) as link:
            stop = CommandSender(FreshnessCounter(bytes.fromhex(vehicle["key_hex"]), 0x80, VEHICLE_ADDRESS), STOP)
            run_exchange(link, stop)
        assert stop.state == "done", stop.reason
        second = service.post(url, json={"vehicle_id": vehicle["id"]}).json()
        held = _wait(service, second["url"], lambda d: d["status"] in ("delivered", "failed"), timeout_s=90)
        assert held["status"] == "failed" and "holds a safe stop" in held["reason"], held
    finally:
        _stop(gateway)
        _stop(machine)
