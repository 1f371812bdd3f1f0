"""The Dask engine on a real ``distributed.LocalCluster`` with worker processes (issue 18).

The service runs with ``job_engine="dask"``; jobs solve in the cluster's worker processes, which
write progress and results to the database (SQLite file and PostgreSQL) under the job's lease.
"""

from __future__ import annotations

import os
import signal
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
from distributed import Client, LocalCluster
from fastapi.testclient import TestClient
from pydantic import ValidationError
from sqlalchemy import create_engine, select
from sqlalchemy.pool import NullPool

from backend.app import create_app
from backend.jobs.dask_engine import DaskRunner
from backend.orm import JobAttempt, Result
from backend.settings import Settings
from tests.service.conftest import Service, make_settings, reference_scenario
from tests.service.server_process import SolverWatch

SLOW_SCENARIO = reference_scenario(mesh={"intervals_per_stage": 90, "collocation_degree": 3})


@pytest.fixture(scope="module")
def cluster() -> Iterator[LocalCluster]:
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as local:
        yield local


@pytest.fixture
def dask_service(tmp_path: Path, database_url: str, cluster: LocalCluster) -> Iterator[Service]:
    keys: list[str] = []
    settings = make_settings(
        tmp_path / "data",
        database_url,
        job_engine="dask",
        dask_scheduler=cluster.scheduler_address,
        job_poll_interval_s=0.05,
        job_lease_s=4.0,
        job_max_attempts=3,
    )
    with TestClient(create_app(settings, announce=keys.append)) as client:
        assert isinstance(client.app.state.runner, DaskRunner)  # type: ignore[attr-defined]
        yield Service(client, keys[0], settings)


def _worker_pids(cluster: LocalCluster) -> set[int]:
    with Client(cluster) as client:
        return set(client.run(os.getpid).values())


def _submit(service: Service, document: dict[str, Any]) -> str:
    site = service.post("/api/v1/sites", json={"name": "dask"}).json()
    scenario = service.post(f"/api/v1/sites/{site['id']}/scenarios", json=document)
    assert scenario.status_code == 201, scenario.text
    response = service.post("/api/v1/jobs", json={"scenario_id": scenario.json()["id"]})
    assert response.status_code == 202, response.text
    return str(response.headers["location"])


def _rows(database_url: str, query: Any) -> list[Any]:
    engine = create_engine(database_url, poolclass=NullPool)
    try:
        with engine.connect() as connection:
            return list(connection.execute(query).all())
    finally:
        engine.dispose()


def _wait_for_message(service: Service, url: str, text: str, attempt: int = 1, timeout_s: float = 180) -> None:
    deadline = time.monotonic() + timeout_s
    while True:
        job = service.get(url).json()
        if job["status"] == "running" and job["attempts"] == attempt and text in job["message"]:
            return
        assert time.monotonic() < deadline, f"{url} never showed {text!r} in attempt {attempt}: {job}"
        time.sleep(0.05)


def test_a_job_runs_in_a_dask_worker_process_single_threaded(dask_service: Service, cluster: LocalCluster) -> None:
    url = _submit(dask_service, reference_scenario())
    job = dask_service.wait_for_job(url)
    assert job["status"] == "succeeded" and job["attempts"] == 1, job
    job_id = int(url.rsplit("/", 1)[-1])
    (attempt,) = _rows(dask_service.settings.sqlalchemy_url, select(JobAttempt).where(JobAttempt.job_id == job_id))
    assert attempt.solver_pid in _worker_pids(cluster) and attempt.solver_pid != os.getpid()
    assert attempt.outcome == "succeeded" and attempt.claimed_by.startswith("dask-runner@")
    assert dask_service.get(f"{url}/result").json()["status"] == "optimal"
    with Client(cluster) as client:  # the plugin limited BLAS/OpenMP to one thread in every worker
        assert set(client.run(lambda: os.environ.get("OMP_NUM_THREADS")).values()) == {"1"}


def test_a_dask_job_is_cancelled_while_it_iterates(dask_service: Service) -> None:
    url = _submit(dask_service, SLOW_SCENARIO)
    _wait_for_message(dask_service, url, "IPOPT iteration")
    assert dask_service.post(f"{url}/cancel").status_code == 200
    job = dask_service.wait_for_job(url, timeout_s=60)
    assert job["status"] == "cancelled" and job["progress"] < 1.0, job
    no_result = dask_service.get(f"{url}/result")
    assert no_result.status_code == 404 and "was cancelled" in no_result.json()["detail"]


def test_a_killed_dask_worker_means_a_retry_in_another_process(dask_service: Service, cluster: LocalCluster) -> None:
    database_url = dask_service.settings.sqlalchemy_url
    url = _submit(dask_service, SLOW_SCENARIO)
    job_id = int(url.rsplit("/", 1)[-1])
    with SolverWatch(database_url) as watch:
        _wait_for_message(dask_service, url, "IPOPT iteration")
        (first,) = _rows(database_url, select(JobAttempt.solver_pid).where(JobAttempt.job_id == job_id))
        os.kill(first.solver_pid, signal.SIGKILL)
        job = dask_service.wait_for_job(url, timeout_s=240)
    assert job["status"] == "succeeded" and job["attempts"] == 2, job
    assert watch.samples > 20 and watch.overlaps == []
    attempts = _rows(database_url, select(JobAttempt).where(JobAttempt.job_id == job_id).order_by(JobAttempt.attempt))
    assert [a.attempt for a in attempts] == [1, 2] and attempts[0].solver_pid != attempts[1].solver_pid
    assert (
        attempts[0].outcome.startswith("the Dask task ended without finishing the job")
        or attempts[0].outcome == "lease expired"
    )
    assert attempts[0].ended_at <= attempts[1].started_at
    assert _rows(database_url, select(Result.attempt).where(Result.job_id == job_id)) == [(2,)]


@pytest.mark.parametrize("database_url", ["sqlite"], indirect=True)
def test_a_plan_fans_its_candidate_solves_out_over_the_cluster(dask_service: Service, cluster: LocalCluster) -> None:
    from tests.service.test_plans import plan_body, site_with_surfaces

    site_id = site_with_surfaces(dask_service)
    created = dask_service.post(f"/api/v1/sites/{site_id}/plans", json=plan_body())
    assert created.status_code == 202, created.text
    plan = created.json()
    job = dask_service.wait_for_job(f"/api/v1/jobs/{plan['job_id']}", timeout_s=300)
    assert job["status"] == "succeeded", job["message"]
    summary = dask_service.get(plan["url"]).json()["summary"]
    assert summary["status"] == "planned" and summary["totals"]["tonnes"] >= 120.0
    with Client(cluster) as client:  # the candidate solves ran as tasks of their own (client.map)
        prefixes = client.run_on_scheduler(lambda dask_scheduler: list(dask_scheduler.task_prefixes))
    assert "solve_cost_group" in prefixes, prefixes


def test_the_dask_engine_needs_a_scheduler_address() -> None:
    with pytest.raises(ValidationError, match="WORKSITE_DASK_SCHEDULER"):
        Settings(job_engine="dask")


def test_an_unreachable_scheduler_stops_the_start_with_a_sentence(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from backend.jobs import dask_engine

    monkeypatch.setattr(dask_engine, "SCHEDULER_TIMEOUT_S", 2.0)  # nothing listens on port 9: no need to wait 30 s
    settings = make_settings(
        tmp_path / "data", f"sqlite:///{tmp_path / 'db.sqlite'}", job_engine="dask", dask_scheduler="tcp://127.0.0.1:9"
    )
    with pytest.raises(dask_engine.DaskSchedulerUnreachableError, match="WORKSITE_DASK_SCHEDULER"):
        with TestClient(create_app(settings, announce=lambda _key: None)):
            pass
