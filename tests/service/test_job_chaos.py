"""Chaos on a real server process with real worker processes, on SQLite and PostgreSQL (issue 18).

One job lives through ``kill -9`` of the server while its problem is being built, ``kill -9`` of
the server while IPOPT iterates, and SIGTERM of the server, each followed by a restart on the same
data; a second job has its worker killed. Throughout, a watch samples the processes recorded per
attempt: never two alive solving one job. At the end each job is final with a reason, and its one
result row was written by its last attempt.
"""

from __future__ import annotations

import os
import signal
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import httpx
from sqlalchemy import create_engine, select
from sqlalchemy.pool import NullPool

from backend.orm import JobAttempt, Result
from tests.service.conftest import FINISHED, reference_scenario
from tests.service.server_process import (
    ServerProcess,
    SolverWatch,
    free_port,
    process_alive,
    start_server,
    wait_until_dead,
)

# Short leases so a killed server's job is free again within seconds; enough attempts for three stops.
CHAOS_ENV = {"WORKSITE_JOB_LEASE_S": "3", "WORKSITE_JOB_MAX_ATTEMPTS": "4", "WORKSITE_JOB_POLL_INTERVAL_S": "0.05"}
# A fine mesh: seconds of building and of iterating, so each can be interrupted.
SLOW_SCENARIO = reference_scenario(mesh={"intervals_per_stage": 90, "collocation_degree": 3})


def _attempts(database_url: str, job_id: int) -> list[Any]:
    engine = create_engine(database_url, poolclass=NullPool)
    try:
        with engine.connect() as connection:
            return list(
                connection.execute(
                    select(JobAttempt).where(JobAttempt.job_id == job_id).order_by(JobAttempt.attempt)
                ).all()
            )
    finally:
        engine.dispose()


def _results(database_url: str, job_id: int) -> list[Any]:
    engine = create_engine(database_url, poolclass=NullPool)
    try:
        with engine.connect() as connection:
            return list(connection.execute(select(Result.attempt, Result.status).where(Result.job_id == job_id)))
    finally:
        engine.dispose()


def _wait(client: httpx.Client, url: str, done: Callable[[dict[str, Any]], bool], timeout_s: float) -> dict[str, Any]:
    deadline = time.monotonic() + timeout_s
    job: dict[str, Any] = client.get(url).json()
    while not done(job):
        assert time.monotonic() < deadline, f"{url} never reached the state waited for: {job}"
        time.sleep(0.05)
        job = client.get(url).json()
    return job


def _solver_pid(database_url: str, job_id: int, attempt: int, timeout_s: float = 30) -> int:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        rows = [row for row in _attempts(database_url, job_id) if row.attempt == attempt and row.solver_pid]
        if rows:
            return int(rows[0].solver_pid)
        time.sleep(0.05)
    raise AssertionError(f"job {job_id} attempt {attempt} never recorded its solver")


def _running(attempt: int, message: str) -> Callable[[dict[str, Any]], bool]:
    return lambda job: job["status"] == "running" and job["attempts"] == attempt and message in job["message"]


def _kill_server_and_see_its_worker_die(server: ServerProcess, solver_pid: int) -> None:
    server.process.kill()
    server.process.wait(timeout=10)
    assert wait_until_dead(solver_pid, 5.0), "the worker outlived its killed server"


def test_jobs_survive_killed_servers_and_workers_exactly_once(tmp_path: Path, database_url: str) -> None:
    port, data_dir, log_path = free_port(), tmp_path / "data", tmp_path / "server.log"
    base = f"http://127.0.0.1:{port}"
    servers: list[ServerProcess] = []

    def serve() -> httpx.Client:
        servers.append(start_server(data_dir, database_url, port, log_path, **CHAOS_ENV))
        return httpx.Client(base_url=base, headers={"Authorization": f"Bearer {servers[0].key}"}, timeout=30)

    try:
        with SolverWatch(database_url) as watch:
            client = serve()
            site = client.post("/api/v1/sites", json={"name": "chaos"}).json()
            scenario = client.post(f"/api/v1/sites/{site['id']}/scenarios", json=SLOW_SCENARIO).json()
            job_url = client.post("/api/v1/jobs", json={"scenario_id": scenario["id"]}).headers["location"]
            job_id = int(job_url.rsplit("/", 1)[-1])

            # 1. kill -9 of the server while the problem is built: its worker dies with it.
            _wait(client, job_url, _running(1, "building the optimization problem"), 120)
            _kill_server_and_see_its_worker_die(servers[-1], _solver_pid(database_url, job_id, 1))

            # 2. restart; the job runs again once its lease expired; kill -9 while IPOPT iterates.
            client = serve()
            _wait(client, job_url, _running(2, "IPOPT iteration"), 180)
            _kill_server_and_see_its_worker_die(servers[-1], _solver_pid(database_url, job_id, 2))

            # 3. restart; SIGTERM while it runs: the stopping server gives the lease up.
            client = serve()
            _wait(client, job_url, _running(3, "IPOPT iteration"), 180)
            servers[-1].process.send_signal(signal.SIGTERM)
            servers[-1].process.wait(timeout=30)

            # 4. restart; the fourth attempt finishes.
            client = serve()
            job = _wait(client, job_url, lambda job: job["status"] in FINISHED, 240)
            assert job["status"] == "succeeded" and job["attempts"] == 4, job

            # 5. kill -9 of a worker: that job fails with the reason, and the pool carries on.
            killed_url = client.post("/api/v1/jobs", json={"scenario_id": scenario["id"]}).headers["location"]
            killed_id = int(killed_url.rsplit("/", 1)[-1])
            _wait(client, killed_url, _running(1, "IPOPT iteration"), 180)
            os.kill(_solver_pid(database_url, killed_id, 1), signal.SIGKILL)
            killed = _wait(client, killed_url, lambda job: job["status"] in FINISHED, 60)
            assert killed["status"] == "failed" and "exit code -9" in killed["message"], killed
        assert watch.samples > 100
        assert watch.overlaps == [], f"two processes solved one job at once: {watch.overlaps[:5]}"

        attempts = _attempts(database_url, job_id)
        assert [row.attempt for row in attempts] == [1, 2, 3, 4]
        assert len({row.solver_pid for row in attempts}) == 4  # a new process for each attempt
        outcomes = [row.outcome for row in attempts]
        assert outcomes == ["lease expired", "lease expired", "the service stopped", "succeeded"]
        for earlier, later in zip(attempts, attempts[1:], strict=False):  # one attempt after another
            assert earlier.ended_at is not None and earlier.ended_at <= later.started_at
        assert _results(database_url, job_id) == [(4, "optimal")]  # written once, by the last attempt
        assert _results(database_url, killed_id) == []
        assert not any(process_alive(int(row.solver_pid)) for row in attempts[:3])
    finally:
        for server in servers:
            if server.process.poll() is None:
                server.process.send_signal(signal.SIGTERM)
                server.process.wait(timeout=30)
