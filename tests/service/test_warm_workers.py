"""Warm workers: one process serves job after job, and a worker that dies is replaced (issue 14)."""

from __future__ import annotations

import os
import signal
import time
from collections.abc import Iterator
from pathlib import Path

import pytest
from fastapi.testclient import TestClient

from backend.app import create_app
from backend.jobs.local_pool import LocalProcessPool
from tests.service.conftest import Service, make_settings, reference_scenario


@pytest.fixture
def one_worker(tmp_path: Path) -> Iterator[Service]:
    keys: list[str] = []
    settings = make_settings(
        tmp_path / "data", f"sqlite:///{tmp_path / 'service.db'}", workers=1, job_poll_interval_s=0.05
    )
    with TestClient(create_app(settings, announce=keys.append)) as client:
        yield Service(client, keys[0], settings)


def _pool(service: Service) -> LocalProcessPool:
    runner = service.client.app.state.runner  # type: ignore[attr-defined]
    assert isinstance(runner, LocalProcessPool)
    return runner


def _job(service: Service, scenario_id: int) -> str:
    response = service.post("/api/v1/jobs", json={"scenario_id": scenario_id})
    assert response.status_code == 202, response.text
    return str(response.headers["location"])


def _scenario(service: Service, **changes: object) -> int:
    site = service.post("/api/v1/sites", json={"name": "warm"}).json()
    created = service.post(f"/api/v1/sites/{site['id']}/scenarios", json=reference_scenario(**changes))
    assert created.status_code == 201, created.text
    return int(created.json()["id"])


def _worker_pids(pool: LocalProcessPool) -> set[int]:
    return {worker.process.pid for worker in [*pool._idle, *pool._running.values()] if worker.process.pid}


def test_one_warm_worker_runs_job_after_job(one_worker: Service) -> None:
    scenario_id = _scenario(one_worker)
    pids_before = _worker_pids(_pool(one_worker))
    for _ in range(3):
        assert one_worker.wait_for_job(_job(one_worker, scenario_id))["status"] == "succeeded"
    assert _worker_pids(_pool(one_worker)) == pids_before  # the same process, never respawned
    assert _pool(one_worker)._spawned == 1


def test_a_worker_killed_mid_job_fails_that_job_and_is_replaced(one_worker: Service) -> None:
    # A fine mesh keeps the job iterating long enough to be killed while it runs.
    slow = _scenario(one_worker, mesh={"intervals_per_stage": 120, "collocation_degree": 3})
    url = _job(one_worker, slow)
    deadline = time.monotonic() + 120
    while "IPOPT iteration" not in one_worker.get(url).json()["message"]:
        assert time.monotonic() < deadline, "the job never started iterating"
        time.sleep(0.05)
    (victim,) = _worker_pids(_pool(one_worker))
    os.kill(victim, signal.SIGKILL)
    job = one_worker.wait_for_job(url)
    assert job["status"] == "failed" and "exit code -9" in job["message"], job
    # The slot has a fresh worker, which takes the next job.
    assert one_worker.wait_for_job(_job(one_worker, _scenario(one_worker)))["status"] == "succeeded"
    assert victim not in _worker_pids(_pool(one_worker))
