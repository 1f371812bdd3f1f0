"""The same 40 cycle-candidate jobs on the local pool and on a Dask cluster of 1 and 2 workers (issue 18).

Run: python -m benchmarks.job_engines [--candidates 40] [--database-url URL]

Each run starts the real service in this process (``create_app`` behind Starlette's test client,
SQLite in a temporary folder unless ``--database-url`` names a PostgreSQL server), submits the
candidates as jobs at once, and waits until every job is final. The candidates are the report's
cycle (scenarios/cycle_reference.json) with the truck moved over a 3.5 m x 2 m grid, as a
scheduler's candidate cycles of one face are. Before the clock starts, every worker has solved
one job (unmeasured), so each engine's workers have built the problem once, as warm workers do.

Runs, in order:

* local: the embedded engine, one warm worker process;
* dask-1: ``WORKSITE_JOB_ENGINE=dask`` on a ``distributed.LocalCluster`` of one worker process
  (one thread, OMP_NUM_THREADS=1);
* dask-2: the same with two worker processes.

Prints each run's wall time, the jobs' summed solve time (per attempt, from ``job_attempts``),
and from those: the speed-up of dask-2 over dask-1 (target >= 1.7x on two cores), and the
scheduling overhead per job of each engine, (wall - solve time / workers) / jobs, dask against
local. The script reports; it exits 0 whether the target is met or not.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import tempfile
import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from fastapi.testclient import TestClient
from sqlalchemy import create_engine, select
from sqlalchemy.pool import NullPool

from backend.app import create_app
from backend.orm import JobAttempt
from backend.settings import Settings

TARGET_SPEEDUP = 1.7
FINAL = {"succeeded", "failed", "cancelled"}
ROOT = Path(__file__).resolve().parents[1]
# The site's job list is polled this often; it bounds each run's wall time to within a poll.
POLL_S = 0.1


def candidates(count: int) -> list[dict[str, Any]]:
    """The reference cycle with its truck on a grid 12-15.5 m along x and -5 to -3 m along y."""
    base: dict[str, Any] = json.loads((ROOT / "scenarios" / "cycle_reference.json").read_text())
    documents = []
    for index in range(count):
        document = json.loads(json.dumps(base))
        document["name"] = f"candidate-{index}"
        document["dump"]["x_m"] = 12.0 + 0.5 * (index % 8)
        document["dump"]["y_m"] = -5.0 + 0.5 * ((index // 8) % 5)
        documents.append(document)
    return documents


@dataclass
class Run:
    engine: str
    workers: int
    wall_s: float
    solve_s: float
    succeeded: int
    jobs: int
    # Why each job that did not succeed ended as it did.
    failures: list[str]

    def overhead_per_job_s(self) -> float:
        """Wall time beyond the solves themselves (spread over the workers), per job."""
        return (self.wall_s - self.solve_s / self.workers) / self.jobs


@contextmanager
def service(settings: Settings) -> Iterator[tuple[TestClient, dict[str, str]]]:
    keys: list[str] = []
    with TestClient(create_app(settings, announce=keys.append)) as client:
        yield client, {"Authorization": f"Bearer {keys[0]}"}


def _submit_and_wait(client: TestClient, headers: dict[str, str], site_id: int, scenario_ids: list[int]) -> list[int]:
    """Queue one job per scenario, then poll the site's job list (one request, not one per job)."""
    job_ids = [
        int(client.post("/api/v1/jobs", json={"scenario_id": sid}, headers=headers).json()["id"])
        for sid in scenario_ids
    ]
    pending = set(job_ids)
    while pending:
        time.sleep(POLL_S)
        jobs = client.get("/api/v1/jobs", params={"site_id": site_id, "limit": 500}, headers=headers).json()["data"]
        pending -= {job["id"] for job in jobs if job["status"] in FINAL}
    return job_ids


def _failures(client: TestClient, headers: dict[str, str], job_ids: list[int]) -> list[str]:
    jobs = [client.get(f"/api/v1/jobs/{job_id}", headers=headers).json() for job_id in job_ids]
    return [
        f"job {job['id']} {job['status']} after {job['attempts']} attempt(s): {job['message']}"
        for job in jobs
        if job["status"] != "succeeded"
    ]


def _solve_time_s(database_url: str, job_ids: list[int]) -> tuple[float, int]:
    """Summed time from each attempt's start in its worker to its final write, and the jobs succeeded."""
    engine = create_engine(database_url, poolclass=NullPool)
    try:
        with engine.connect() as connection:
            rows = connection.execute(
                select(JobAttempt.started_at, JobAttempt.ended_at, JobAttempt.outcome).where(
                    JobAttempt.job_id.in_(job_ids)
                )
            ).all()
    finally:
        engine.dispose()
    total = sum((ended - started).total_seconds() for started, ended, _ in rows if started and ended)
    return total, sum(1 for *_, outcome in rows if outcome == "succeeded")


def run(engine: str, workers: int, documents: list[dict[str, Any]], database_url: str | None) -> Run:
    with tempfile.TemporaryDirectory(prefix="job-engines-") as folder:
        url = database_url or f"sqlite:///{Path(folder) / 'bench.db'}"
        common: dict[str, Any] = {"data_dir": Path(folder) / "data", "database_url": url, "job_poll_interval_s": 0.02}
        if engine == "local":
            with service(Settings(workers=workers, **common)) as (client, headers):
                return _measure(engine, workers, client, headers, documents, url)
        from distributed import LocalCluster

        with LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
            settings = Settings(job_engine="dask", dask_scheduler=cluster.scheduler_address, **common)
            with service(settings) as (client, headers):
                return _measure(engine, workers, client, headers, documents, url)


def _measure(
    engine: str,
    workers: int,
    client: TestClient,
    headers: dict[str, str],
    documents: list[dict[str, Any]],
    database_url: str,
) -> Run:
    site = client.post("/api/v1/sites", json={"name": f"bench-{engine}-{workers}"}, headers=headers).json()
    scenario_ids = [
        int(client.post(f"/api/v1/sites/{site['id']}/scenarios", json=doc, headers=headers).json()["id"])
        for doc in documents
    ]
    _submit_and_wait(client, headers, site["id"], scenario_ids[:workers])  # every worker builds the problem once
    started = time.perf_counter()
    job_ids = _submit_and_wait(client, headers, site["id"], scenario_ids)
    wall_s = time.perf_counter() - started
    solve_s, succeeded = _solve_time_s(database_url, job_ids)
    return Run(engine, workers, wall_s, solve_s, succeeded, len(job_ids), _failures(client, headers, job_ids))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--candidates", type=int, default=40)
    parser.add_argument("--database-url", default=None, help="a PostgreSQL database to use (default: SQLite)")
    args = parser.parse_args()
    documents = candidates(args.candidates)
    print(f"load average at start: {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores", flush=True)
    runs = [run("local", 1, documents, args.database_url)]
    print(f"{runs[-1]}", flush=True)
    for workers in (1, 2):
        runs.append(run("dask", workers, documents, args.database_url))
        print(f"{runs[-1]}", flush=True)
    print(f"{'engine':<8} {'workers':>7} {'wall s':>8} {'solve s':>8} {'ok':>5} {'overhead/job s':>15}")
    for r in runs:
        print(
            f"{r.engine:<8} {r.workers:>7} {r.wall_s:>8.2f} {r.solve_s:>8.2f} {r.succeeded:>2}/{r.jobs:<2} "
            f"{r.overhead_per_job_s():>15.3f}"
        )
    print(f"load average at the end: {os.getloadavg()[0]:.1f} (other work on the machine slows every run)")
    for failure in (failure for r in runs for failure in r.failures):
        print(failure)
    local, dask_1, dask_2 = runs
    speedup = dask_1.wall_s / dask_2.wall_s
    print(f"median solve per job: {statistics.median([r.solve_s / r.jobs for r in runs]):.2f} s")
    verdict = "met" if speedup >= TARGET_SPEEDUP else "MISSED"
    print(f"speed-up, 2 Dask workers over 1: {speedup:.2f}x (target >= {TARGET_SPEEDUP}x: {verdict})")
    print(
        f"scheduling overhead per job: Dask {dask_1.overhead_per_job_s() * 1000:.0f} ms against the local pool's "
        f"{local.overhead_per_job_s() * 1000:.0f} ms (difference "
        f"{(dask_1.overhead_per_job_s() - local.overhead_per_job_s()) * 1000:+.0f} ms); "
        f"wall time Dask-1 over local: {dask_1.wall_s / local.wall_s:.2f}"
    )


if __name__ == "__main__":
    main()
