"""Bursts of simultaneous requests against a real ``worksite serve`` process (issue 23, item 2).

Run: python -m benchmarks.request_burst [--requests 1000] [--database-url URL] [--runs 3]

Starts the service (SQLite in a temporary folder unless ``--database-url`` names an empty
PostgreSQL database; jobs only queued, so the burst measures the service and not solves), seeds a
site, a scenario and a queued job, and measures the quiet service first: the median latency of
``GET /me`` and ``GET /health``, one request at a time (the baseline of this run). Then, in turn,
it sends ``--requests`` requests at once, each on its own connection:

* ``reads``: ``GET /api/v1/me``;
* ``submissions``: ``POST /api/v1/jobs``;
* ``streams``: ``GET /api/v1/jobs/{id}/events`` (answered when its headers arrive; then closed);
* ``mixed``: a third of each.

While a burst runs, ``/health`` is asked every 50 ms. For each burst it prints: how many requests
got a result, a 429 or a 503, or no answer at all; the median and the slowest time to an answer
and the share answered within 5 s (the target: all); the slowest ``/health`` during the burst and
its ratio to the quiet baseline; and the recovery: the time from the burst's last answer until a
``GET /me`` answers 200 within 3 times the quiet median (the target: within 1 s). The client runs
on the same machine, so its own work is part of every figure. Exits 1 if a target is missed.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import statistics
import sys
import tempfile
import time
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path

import httpx

from tests.service.server_process import free_port, start_server

ROOT = Path(__file__).resolve().parents[1]
ANSWER_TARGET_S = 5.0
RECOVERY_TARGET_S = 1.0
HEALTH_EVERY_S = 0.05
NORMAL_FACTOR = 3.0  # "back to normal": a read answers within this many times the quiet median
GIVE_UP_S = 120.0  # a request unanswered after this long counts as no answer


@dataclass
class Burst:
    name: str
    statuses: Counter[int | str] = field(default_factory=Counter)
    answer_s: list[float] = field(default_factory=list)
    health_s: list[float] = field(default_factory=list)
    health_failures: int = 0
    recovery_s: float = float("nan")


async def _quiet_median_s(client: httpx.AsyncClient, url: str, count: int = 30) -> float:
    times = []
    for _ in range(count):
        start = time.perf_counter()
        answer = await client.get(url)
        times.append(time.perf_counter() - start)
        assert answer.status_code == 200, answer.text
    return statistics.median(times)


async def _one(port: int, key: str, kind: str, scenario_id: int, job_id: int) -> tuple[int | str, float]:
    """One request on its own connection, written and read by hand: httpx's pool costs the client
    seconds of CPU with a thousand connections open, which would be counted against the service."""
    if kind == "reads":
        head, body = "GET /api/v1/me", b""
    elif kind == "submissions":
        head, body = "POST /api/v1/jobs", json.dumps({"scenario_id": scenario_id}).encode()
    else:
        head, body = f"GET /api/v1/jobs/{job_id}/events", b""
    request = (
        f"{head} HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nAuthorization: Bearer {key}\r\nConnection: close\r\n"
        f"Content-Type: application/json\r\nContent-Length: {len(body)}\r\n\r\n"
    ).encode() + body
    start = time.perf_counter()
    try:
        reader, writer = await asyncio.wait_for(asyncio.open_connection("127.0.0.1", port), GIVE_UP_S)
        try:
            writer.write(request)
            await writer.drain()
            status_line = await asyncio.wait_for(reader.readline(), GIVE_UP_S)  # the answer has started
            status: int | str = int(status_line.split()[1]) if status_line else "no answer (closed)"
        finally:
            writer.close()
    except (OSError, TimeoutError) as exc:
        status = f"no answer ({type(exc).__name__})"
    return status, time.perf_counter() - start


async def _health_watch(client: httpx.AsyncClient, burst: Burst, stop: asyncio.Event) -> None:
    while not stop.is_set():
        start = time.perf_counter()
        try:
            answer = await client.get("/api/v1/health", timeout=30.0)
            if answer.status_code != 200:
                burst.health_failures += 1
        except httpx.HTTPError:
            burst.health_failures += 1
        burst.health_s.append(time.perf_counter() - start)
        await asyncio.sleep(HEALTH_EVERY_S)


async def _recovery_s(client: httpx.AsyncClient, normal_s: float) -> float:
    ended = time.perf_counter()
    while time.perf_counter() - ended < 60.0:
        start = time.perf_counter()
        answer = await client.get("/api/v1/me")
        if answer.status_code == 200 and time.perf_counter() - start <= normal_s:
            return time.perf_counter() - ended
        await asyncio.sleep(0.01)
    return float("inf")


async def _run_burst(
    base_url: str, key: str, kind: str, count: int, scenario_id: int, job_id: int, me_normal_s: float
) -> Burst:
    headers = {"Authorization": f"Bearer {key}"}
    port = int(base_url.rsplit(":", 1)[1])
    burst = Burst(kind)
    kinds = ["reads", "submissions", "streams"] * (count // 3 + 1) if kind == "mixed" else [kind] * count
    async with httpx.AsyncClient(base_url=base_url, headers=headers, timeout=30.0) as one:
        stop = asyncio.Event()
        watch = asyncio.create_task(_health_watch(one, burst, stop))
        answers = await asyncio.gather(*(_one(port, key, k, scenario_id, job_id) for k in kinds[:count]))
        stop.set()
        await watch
        burst.recovery_s = await _recovery_s(one, me_normal_s)
    for status, seconds in answers:
        burst.statuses[status] += 1
        burst.answer_s.append(seconds)
    return burst


def _seed(base_url: str, key: str) -> tuple[int, int]:
    with httpx.Client(base_url=base_url, headers={"Authorization": f"Bearer {key}"}, timeout=60.0) as client:
        site = client.post("/api/v1/sites", json={"name": "request burst"}).json()
        document = json.loads((ROOT / "scenarios" / "transport_reference.json").read_text())
        scenario = client.post(f"/api/v1/sites/{site['id']}/scenarios", json=document).json()
        job = client.post("/api/v1/jobs", json={"scenario_id": scenario["id"]}).json()
        return int(scenario["id"]), int(job["id"])


def _report(burst: Burst, health_quiet_s: float) -> bool:
    answered = sorted(burst.answer_s)
    within = sum(1 for s in answered if s <= ANSWER_TARGET_S) / len(answered)
    unanswered = sum(n for status, n in burst.statuses.items() if isinstance(status, str))
    statuses = ", ".join(f"{status}: {n}" for status, n in sorted(burst.statuses.items(), key=str))
    health_max_s = max(burst.health_s) if burst.health_s else float("nan")
    print(
        f"{burst.name:12s} {statuses}\n"
        f"{'':12s} answer median {statistics.median(answered):.3f} s, slowest {answered[-1]:.3f} s, "
        f"within {ANSWER_TARGET_S:g} s: {100 * within:.1f} %\n"
        f"{'':12s} /health during the burst: {len(burst.health_s)} asked, {burst.health_failures} failed, "
        f"slowest {health_max_s:.3f} s ({health_max_s / health_quiet_s:.0f} x quiet)\n"
        f"{'':12s} back to normal {burst.recovery_s:.3f} s after the burst"
    )
    met = within == 1.0 and unanswered == 0 and burst.health_failures == 0 and burst.recovery_s <= RECOVERY_TARGET_S
    met = met and all(isinstance(s, int) and (s < 500 or s == 503) for s in burst.statuses)
    return met


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--requests", type=int, default=1000)
    parser.add_argument("--runs", type=int, default=1, help="repeat every burst this many times")
    parser.add_argument("--database-url", default="", help="an empty PostgreSQL database (default: SQLite)")
    args = parser.parse_args()
    all_met = True
    with tempfile.TemporaryDirectory(prefix="worksite-burst-") as folder:
        data_dir = Path(folder) / "data"
        database_url = args.database_url or f"sqlite:///{data_dir / 'worksite.db'}"
        port = free_port()
        server = start_server(data_dir, database_url, port, Path(folder) / "server.log", WORKSITE_RUN_JOBS="false")
        base_url = f"http://127.0.0.1:{port}"
        try:
            scenario_id, job_id = _seed(base_url, server.key)

            async def quiet() -> tuple[float, float]:
                headers = {"Authorization": f"Bearer {server.key}"}
                async with httpx.AsyncClient(base_url=base_url, headers=headers, timeout=30.0) as client:
                    return await _quiet_median_s(client, "/api/v1/me"), await _quiet_median_s(client, "/api/v1/health")

            me_quiet_s, health_quiet_s = asyncio.run(quiet())
            print(
                f"quiet service ({'PostgreSQL' if args.database_url else 'SQLite'}): GET /me median "
                f"{1000 * me_quiet_s:.1f} ms, /health {1000 * health_quiet_s:.1f} ms; "
                f"bursts of {args.requests} simultaneous requests"
            )
            for run in range(args.runs):
                for kind in ("reads", "submissions", "streams", "mixed"):
                    burst = asyncio.run(
                        _run_burst(
                            base_url,
                            server.key,
                            kind,
                            args.requests,
                            scenario_id,
                            job_id,
                            NORMAL_FACTOR * me_quiet_s,
                        )
                    )
                    all_met &= _report(burst, health_quiet_s)
                    time.sleep(2.0)  # let the write buckets refill, so each burst starts alike
                if args.runs > 1:
                    print(f"(run {run + 1} of {args.runs})")
        finally:
            server.process.terminate()
            server.process.wait(timeout=30)
    print("targets met" if all_met else "a target was missed")
    return 0 if all_met else 1


if __name__ == "__main__":
    sys.exit(main())
