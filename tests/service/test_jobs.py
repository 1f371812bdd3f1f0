"""Jobs: failures are reported as failures, cancellation stops the solve, and a restart loses nothing."""

from __future__ import annotations

import signal
import time
from pathlib import Path

import httpx

from tests.service.conftest import FINISHED, Service, reference_scenario
from tests.service.server_process import free_port, start_server


def _submit(service: Service, document: dict) -> str:
    site = service.post("/api/v1/sites", json={"name": "jobs"}).json()
    scenario = service.post(f"/api/v1/sites/{site['id']}/scenarios", json=document)
    assert scenario.status_code == 201, scenario.text
    response = service.post("/api/v1/jobs", json={"scenario_id": scenario.json()["id"]})
    assert response.status_code == 202
    return str(response.headers["location"])


def test_unreachable_pose_fails_with_the_reason_and_no_trajectory(service: Service) -> None:
    # Ten iterations cannot reach the far pose: the solver stops unconverged, which is a failure.
    document = reference_scenario(solver={"max_iterations": 10})
    job = service.wait_for_job(_submit(service, document))
    assert job["status"] == "failed"
    assert "no plan" in job["message"] and "iteration budget" in job["message"]
    result = service.get(job["result_url"]).json()
    assert result["status"] == "failed" and result["trajectory_url"] is None and result["fuel_g"] is None
    assert service.get(f"{job['url']}/result/trajectory").status_code == 404


def test_cancel_stops_a_running_job(service: Service) -> None:
    # A long, fine mesh so the job is still iterating when the cancellation arrives.
    document = reference_scenario(mesh={"intervals_per_stage": 120, "collocation_degree": 3})
    job_url = _submit(service, document)
    deadline = time.monotonic() + 60
    while service.get(job_url).json()["message"].find("IPOPT iteration") < 0:
        assert time.monotonic() < deadline, "the job never started iterating"
        time.sleep(0.05)
    cancelled = service.post(f"{job_url}/cancel")
    assert cancelled.status_code == 200
    job = service.wait_for_job(job_url, timeout_s=30)
    assert job["status"] == "cancelled", job
    assert service.get(f"{job_url}/result").status_code == 404


def test_cancel_of_a_queued_job_is_immediate(service: Service) -> None:
    site = service.post("/api/v1/sites", json={"name": "queue"}).json()
    scenario = service.post(f"/api/v1/sites/{site['id']}/scenarios", json=reference_scenario()).json()
    urls = [service.post("/api/v1/jobs", json={"scenario_id": scenario["id"]}).headers["location"] for _ in range(4)]
    last = service.post(f"{urls[-1]}/cancel").json()  # two workers: the fourth job is still waiting
    assert last["status"] == "cancelled"
    for url in urls[:-1]:
        assert service.wait_for_job(url)["status"] == "succeeded"


def test_a_job_running_when_the_service_stops_completes_after_restart(tmp_path: Path, database_url: str) -> None:
    port, log_path = free_port(), tmp_path / "server.log"
    base = f"http://127.0.0.1:{port}"
    first = start_server(tmp_path / "data", database_url, port, log_path)
    server = first.process
    headers = {"Authorization": f"Bearer {first.key}"}
    try:
        with httpx.Client(base_url=base, headers=headers, timeout=30) as client:
            site = client.post("/api/v1/sites", json={"name": "restart"}).json()
            document = reference_scenario(mesh={"intervals_per_stage": 90, "collocation_degree": 3})
            scenario = client.post(f"/api/v1/sites/{site['id']}/scenarios", json=document).json()
            job_url = client.post("/api/v1/jobs", json={"scenario_id": scenario["id"]}).headers["location"]
            deadline = time.monotonic() + 60
            while client.get(job_url).json()["status"] != "running":
                assert time.monotonic() < deadline
                time.sleep(0.05)
        server.send_signal(signal.SIGTERM)  # the service stops while the job runs
        server.wait(timeout=30)
    finally:
        if server.poll() is None:
            server.kill()
    server = start_server(tmp_path / "data", database_url, port, log_path).process
    try:
        with httpx.Client(base_url=base, headers=headers, timeout=30) as client:
            deadline = time.monotonic() + 180
            job = client.get(job_url).json()
            while job["status"] not in FINISHED:
                assert time.monotonic() < deadline, job
                time.sleep(0.2)
                job = client.get(job_url).json()
            assert job["status"] == "succeeded", job
            assert job["attempts"] == 2
            assert client.get(f"{job_url}/result").json()["status"] == "optimal"
    finally:
        server.send_signal(signal.SIGTERM)
        server.wait(timeout=30)
