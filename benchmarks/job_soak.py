"""A soak of the job leases: 200 jobs through a real server under random kills (issue 18).

Run: python -m benchmarks.job_soak [--jobs 200] [--kills 30] [--seed 18] [--database-url URL]

Starts ``worksite serve`` (two warm workers, 3 s leases, up to 6 attempts; SQLite in a temporary
folder unless ``--database-url`` names an empty PostgreSQL database), queues ``--jobs`` jobs of the
reference transport scenario at once, and every 3-12 s (seeded) while a worker is solving (not
while a restarted server's workers warm up) does one of: ``kill -9`` of the server (30 %), SIGTERM
of the server (15 %), each followed by a restart on the same data, or ``kill -9`` of a worker
process while it solves (55 %); after ``--kills`` kills it lets the rest of the jobs finish (a
restart costs tens of seconds of start and warm-up, which would otherwise dominate). Meanwhile a watch samples
the solver pids recorded per attempt (``tests/service/server_process.py``).

At the end it checks, and prints: no job lost (every one final: succeeded, or failed or cancelled
with a reason), none duplicated (at most one result row per job, written by its last attempt, and
every succeeded job has one), and never two live solvers of one job. Exits 1 if any check fails.
Too long for the test suite (minutes), so it is a script.
"""

from __future__ import annotations

import argparse
import json
import os
import random
import signal
import sys
import tempfile
import time
from collections import Counter
from pathlib import Path

import httpx
from sqlalchemy import create_engine, func, select
from sqlalchemy.pool import NullPool

from backend.orm import Job, JobAttempt, Result
from tests.service.server_process import ServerProcess, SolverWatch, free_port, process_alive, start_server

ROOT = Path(__file__).resolve().parents[1]
SOAK_ENV = {"WORKSITE_JOB_LEASE_S": "3", "WORKSITE_JOB_MAX_ATTEMPTS": "6", "WORKSITE_WORKERS": "2"}
FINAL = ("succeeded", "failed", "cancelled")


def _solving_pids(database_url: str) -> list[int]:
    engine = create_engine(database_url, poolclass=NullPool)
    try:
        with engine.connect() as connection:
            rows = connection.execute(
                select(JobAttempt.solver_pid).where(JobAttempt.solver_pid.is_not(None), JobAttempt.ended_at.is_(None))
            ).all()
    finally:
        engine.dispose()
    return [pid for (pid,) in rows if pid is not None and process_alive(pid)]


def _counts(database_url: str) -> tuple[Counter[str], list[str]]:
    """Jobs by status, and every violation of exactly-once found in the tables."""
    engine = create_engine(database_url, poolclass=NullPool)
    problems: list[str] = []
    try:
        with engine.connect() as connection:
            jobs = connection.execute(select(Job.id, Job.status, Job.attempts, Job.message)).all()
            results = dict(
                connection.execute(select(Result.job_id, func.count()).group_by(Result.job_id)).all()  # type: ignore[arg-type]
            )
            writers = dict(connection.execute(select(Result.job_id, Result.attempt)).all())  # type: ignore[arg-type]
    finally:
        engine.dispose()
    statuses: Counter[str] = Counter()
    for job_id, status, attempts, message in jobs:
        statuses[status] += 1
        if status not in FINAL:
            problems.append(f"job {job_id} was left {status}")
        elif status != "succeeded" and not message:
            problems.append(f"job {job_id} is {status} without a reason")
        if results.get(job_id, 0) > 1:
            problems.append(f"job {job_id} has {results[job_id]} results")
        if status == "succeeded" and (results.get(job_id) != 1 or writers.get(job_id) != attempts):
            problems.append(f"job {job_id} succeeded but its result is not its last attempt's")
    return statuses, problems


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--jobs", type=int, default=200)
    parser.add_argument("--kills", type=int, default=30, help="kills before the rest is left to finish")
    parser.add_argument("--seed", type=int, default=18)
    parser.add_argument("--database-url", default=None, help="an empty PostgreSQL database (default: SQLite)")
    args = parser.parse_args()
    rng = random.Random(args.seed)
    document = json.loads((ROOT / "scenarios" / "transport_reference.json").read_text())
    with tempfile.TemporaryDirectory(prefix="job-soak-") as folder:
        database_url = args.database_url or f"sqlite:///{Path(folder) / 'soak.db'}"
        port, log_path = free_port(), Path(folder) / "server.log"
        kills: Counter[str] = Counter()
        started = time.monotonic()
        server: ServerProcess = start_server(Path(folder) / "data", database_url, port, log_path, **SOAK_ENV)
        headers = {"Authorization": f"Bearer {server.key}"}
        try:
            with (
                SolverWatch(database_url) as watch,
                httpx.Client(base_url=f"http://127.0.0.1:{port}", headers=headers, timeout=60) as client,
            ):
                site = client.post("/api/v1/sites", json={"name": "soak"}).json()
                scenario = client.post(f"/api/v1/sites/{site['id']}/scenarios", json=document).json()
                for _ in range(args.jobs):
                    client.post("/api/v1/jobs", json={"scenario_id": scenario["id"]}).raise_for_status()
                while True:
                    time.sleep(rng.uniform(3.0, 12.0))
                    statuses, _ = _counts(database_url)
                    if sum(statuses[s] for s in FINAL) == args.jobs:
                        break
                    if sum(kills.values()) >= args.kills or not _solving_pids(database_url):
                        continue  # done killing; or a server still starting, its workers warming up
                    action = rng.choices(("server -9", "server TERM", "worker -9"), weights=(30, 15, 55))[0]
                    if action == "worker -9":
                        pids = _solving_pids(database_url)
                        if pids:
                            os.kill(rng.choice(pids), signal.SIGKILL)
                            kills[action] += 1
                            print(f"{time.monotonic() - started:7.1f} s: {action}; {dict(statuses)}", flush=True)
                        continue
                    if action == "server -9":
                        server.process.kill()
                    else:
                        server.process.send_signal(signal.SIGTERM)
                    server.process.wait(timeout=60)
                    kills[action] += 1
                    server = start_server(Path(folder) / "data", database_url, port, log_path, **SOAK_ENV)
                    print(f"{time.monotonic() - started:7.1f} s: {action}; {dict(statuses)}", flush=True)
        finally:
            if server.process.poll() is None:
                server.process.send_signal(signal.SIGTERM)
                server.process.wait(timeout=60)
        statuses, problems = _counts(database_url)
        if watch.overlaps:
            problems.append(f"two live solvers of one job, {len(watch.overlaps)} samples: {watch.overlaps[:3]}")
        engine = create_engine(database_url, poolclass=NullPool)
        with engine.connect() as connection:
            attempts = Counter(a for (a,) in connection.execute(select(Job.attempts)).all())
        engine.dispose()
    print(f"{args.jobs} jobs in {time.monotonic() - started:.0f} s; kills: {dict(kills)}")
    print(f"final: {dict(statuses)}; attempts per job: {dict(sorted(attempts.items()))}; watch samples {watch.samples}")
    print("no job lost, none duplicated, never two solvers at once" if not problems else "\n".join(problems))
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
