"""A reference-cycle job on an idle service, from ``POST /jobs`` to ``succeeded`` (issue 14).

Run: python -m benchmarks.service_job [--runs 5]

Starts the real service (``python -m backend.cli serve --demo``, SQLite in a temporary data
folder, the default two warm workers) on a free loopback port, waits for its workers to be warm
(one job run unmeasured), then submits the demo site's ``cycle_reference`` scenario ``--runs``
times, one at a time, each time polling ``GET /jobs/{id}`` every 10 ms until the job is final.
Prints each job's wall time and the median, with a same-run baseline: the median of
``GET /api/v1/jobs/{id}`` round trips, the floor any client-observed job time includes.

Target: median <= 2.0 s. The script reports; it exits 0 whether the target is met or not.
"""

from __future__ import annotations

import argparse
import os
import signal
import socket
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import httpx

TARGET_S = 2.0
POLL_S = 0.01
FINAL = {"succeeded", "failed", "cancelled"}
ROOT = Path(__file__).resolve().parents[1]


def _free_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return int(probe.getsockname()[1])


def start_service(
    data_dir: Path, port: int, demo: bool = True, settings: dict[str, str] | None = None
) -> tuple[subprocess.Popen[bytes], str]:
    """The service on SQLite in ``data_dir`` (with ``settings`` as WORKSITE_* variables) and its admin key,
    its output going to a log file (a pipe left unread would fill and stall it)."""
    env = {**os.environ, "WORKSITE_DATA_DIR": str(data_dir), "WORKSITE_DATABASE_URL": "", **(settings or {})}
    log_path = data_dir / "service.log"
    with log_path.open("wb") as log:
        server = subprocess.Popen(
            [sys.executable, "-m", "backend.cli", "serve", *(["--demo"] if demo else []), "--port", str(port)],
            env=env,
            cwd=ROOT,
            stdout=log,
            stderr=subprocess.STDOUT,
        )
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and server.poll() is None:
        text = log_path.read_text(errors="replace")
        keys = [line.rsplit(" ", 1)[-1].strip() for line in text.splitlines() if "admin API key" in line]
        if keys and "Application startup complete" in text:
            return server, keys[-1]
        time.sleep(0.1)
    server.kill()
    raise SystemExit(f"the service did not start; its log is {log_path}")


def _run_job(client: httpx.Client, scenario_id: int) -> tuple[float, str]:
    started = time.perf_counter()
    url = client.post("/api/v1/jobs", json={"scenario_id": scenario_id}).headers["location"]
    while True:
        job = client.get(url).json()
        if job["status"] in FINAL:
            return time.perf_counter() - started, f"{job['status']}: {job['message']}"
        time.sleep(POLL_S)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=5)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as data:
        port = _free_port()
        server, key = start_service(Path(data), port)
        try:
            headers = {"Authorization": f"Bearer {key}"}
            with httpx.Client(base_url=f"http://127.0.0.1:{port}", headers=headers, timeout=60) as client:
                site = client.get("/api/v1/sites").json()["data"][0]
                scenarios = client.get(f"/api/v1/sites/{site['id']}/scenarios").json()["data"]
                scenario_id = next(s["id"] for s in scenarios if s["name"] == "cycle_reference")
                warm_up, outcome = _run_job(client, scenario_id)
                print(f"warm-up job (workers still warming, not counted): {warm_up:.2f} s, {outcome}")
                times = []
                for k in range(args.runs):
                    elapsed, outcome = _run_job(client, scenario_id)
                    times.append(elapsed)
                    print(f"  job {k + 1}: {elapsed:.2f} s, {outcome}")
                probe = client.get("/api/v1/jobs").json()["data"][0]["url"]
                round_trips = []
                for _ in range(50):
                    started = time.perf_counter()
                    client.get(probe)
                    round_trips.append(time.perf_counter() - started)
        finally:
            server.send_signal(signal.SIGTERM)
            server.wait(timeout=30)
    median, base = statistics.median(times), statistics.median(round_trips)
    print(f"baseline: GET /jobs/{{id}} round trip median {1000 * base:.1f} ms")
    print(
        f"reference cycle job, POST /jobs to final: median {median:.2f} s over {args.runs} "
        f"(target {TARGET_S} s: median/target = {median / TARGET_S:.2f}; median/baseline = {median / base:.0f})"
    )
    print("target met" if median <= TARGET_S else "TARGET NOT MET")


if __name__ == "__main__":
    main()
