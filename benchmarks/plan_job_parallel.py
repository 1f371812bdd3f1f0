"""A plan job's candidate-solve phase on the service's local pool with 1 and with 2 warm workers (issue 25, item 4).

Run: python -m benchmarks.plan_job_parallel [--runs 3]

For each worker count, starts a real service (``python -m backend.cli serve``, not ``--demo``, whose
queued demo plan would hold a worker for minutes; SQLite in a fresh
temporary data folder, ``WORKSITE_WORKERS`` set) on a free loopback port, warms every worker with
as many reference-cycle jobs at once (unmeasured), uploads the one-mound site of the plan tests with a
loader of each of two machine models (the machine fixes the NLP's structure, so two candidate groups
of 3 and 2 solves), and submits the plan ``--runs``
times, one at a time, the two services' runs interleaved (both services stay up; an idle one only
waits). Each run moves the truck stands by a further centimetre, so its candidates
miss the cost store and are solved afresh; run k is the same problem under both worker counts. The
figure is the plan's own ``timings_s.candidate_costs_s`` (the candidate-solve phase, in the job's
process), median over the runs; the ratio 2 workers / 1 worker is the same run's baseline. The
load average is printed before and after, as the machine is shared.

The script reports; it exits 0 whatever the ratio.
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import statistics
import tempfile
import time
from pathlib import Path
from typing import Any

import httpx

from benchmarks.service_job import ROOT, _free_port, start_service
from tests.scheduling.plan_factories import MOUND_SITE, two_model_request_document
from worksite_engine.site.synthetic_site import SyntheticSite, esri_ascii_text

FINAL = {"succeeded", "failed", "cancelled"}


def _wait(client: httpx.Client, url: str) -> dict[str, Any]:
    while (job := client.get(url).json())["status"] not in FINAL:
        time.sleep(0.1)
    return dict(job)


def _warm(client: httpx.Client, workers: int) -> None:
    """Run ``workers`` reference-cycle jobs at once, so every worker is warm before the plans."""
    site = client.post("/api/v1/sites", json={"name": "warm-up"}).json()
    scenario = json.loads((ROOT / "scenarios" / "cycle_reference.json").read_text())
    scenario_id = client.post(f"/api/v1/sites/{site['id']}/scenarios", json=scenario).json()["id"]
    urls = [client.post("/api/v1/jobs", json={"scenario_id": scenario_id}).headers["location"] for _ in range(workers)]
    for url in urls:
        _wait(client, url)


class Service:
    """One service of ``workers`` warm workers, warmed, with the mound-row site uploaded."""

    def __init__(self, workers: int, site_grid: SyntheticSite, data_dir: Path) -> None:
        self.workers = workers
        port = _free_port()
        self.server, key = start_service(data_dir, port, demo=False, settings={"WORKSITE_WORKERS": str(workers)})
        headers = {"Authorization": f"Bearer {key}"}
        self.client = httpx.Client(base_url=f"http://127.0.0.1:{port}", headers=headers, timeout=120)
        _warm(self.client, workers)
        self.site_id = self.client.post("/api/v1/sites", json={"name": "mound row"}).json()["id"]
        for kind, grid in (("terrain", site_grid.terrain()), ("design", site_grid.design())):
            files = {"file": (f"{kind}.asc", esri_ascii_text(grid))}
            assert self.client.post(f"/api/v1/sites/{self.site_id}/{kind}", files=files).status_code == 201

    def plan(self, request: dict[str, Any]) -> tuple[float, float, str]:
        """(candidate-solve phase s, job wall time s, outcome)."""
        started = time.perf_counter()
        plan = self.client.post(f"/api/v1/sites/{self.site_id}/plans", json=request).json()
        job = _wait(self.client, f"/api/v1/jobs/{plan['job_id']}")
        wall = time.perf_counter() - started
        document = self.client.get(f"/api/v1/plans/{plan['id']}").json()
        timings = (document.get("summary") or {}).get("timings_s") or {}
        return float(timings.get("candidate_costs_s", float("nan"))), wall, f"{job['status']}: {job['message']}"

    def close(self) -> None:
        self.client.close()
        self.server.send_signal(signal.SIGTERM)
        self.server.wait(timeout=30)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=3)
    args = parser.parse_args()
    print(f"load average before: {' '.join(f'{x:.2f}' for x in os.getloadavg())} on {os.cpu_count()} cores")
    runs: dict[int, list[tuple[float, float, str]]] = {1: [], 2: []}
    with tempfile.TemporaryDirectory() as one, tempfile.TemporaryDirectory() as two:
        services = [Service(1, MOUND_SITE, Path(one)), Service(2, MOUND_SITE, Path(two))]
        try:
            for k in range(args.runs):  # interleaved, so a change in the machine's load falls on both alike
                request = two_model_request_document()
                for dump in request["dumps"]:
                    dump["y_m"] += 0.01 * (k + 1)  # new candidates each run: nothing from the cost store
                for service in services:
                    phase, wall, outcome = service.plan(request)
                    runs[service.workers].append((phase, wall, outcome))
                    load = os.getloadavg()[0]
                    print(
                        f"  run {k + 1}, {service.workers} worker(s): candidate solves {phase:.1f} s, "
                        f"job {wall:.1f} s, load {load:.2f}, {outcome.split(':')[0]}",
                        flush=True,
                    )
                    if not outcome.startswith("succeeded"):
                        print(f"    {outcome}")
        finally:
            for service in services:
                service.close()
    medians = {w: (statistics.median(r[0] for r in rs), statistics.median(r[1] for r in rs)) for w, rs in runs.items()}
    print(f"load average after: {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    for workers, (phase, wall) in medians.items():
        print(f"{workers} worker(s): candidate-solve phase median {phase:.1f} s, job wall time median {wall:.1f} s")
    print(
        f"2 candidate groups (3 and 2 solves), {args.runs} runs: 2 workers / 1 worker = "
        f"{medians[2][0] / medians[1][0]:.2f} (candidate solves), {medians[2][1] / medians[1][1]:.2f} (job)"
    )


if __name__ == "__main__":
    main()
