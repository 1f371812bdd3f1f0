"""Bursts against a real ``worksite serve`` process: every request is answered, the service never locks up.

A probe once sent 400 simultaneous ``GET /me``: 40 got 500 (the connection pool's overflow), 327
timed out, ``/health`` did not answer for 30 s and the service came back 82 s later; 200
simultaneous ``POST /jobs`` acknowledged none, yet 63 jobs appeared a minute later. These tests
send such bursts over real sockets and check what each request got back: a result, or 503/429
with ``Retry-After`` (backend/admission.py). How fast the answers come is measured by
``benchmarks/request_burst.py``, not here; the timeouts below only stop a test that would hang.
"""

from __future__ import annotations

import asyncio
import json
from collections import Counter
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import httpx
import pytest
from fastapi.testclient import TestClient
from sqlalchemy import create_engine, func, select
from sqlalchemy.pool import NullPool

from backend.app import create_app
from backend.orm import Job
from tests.service.conftest import SCENARIO_DIR, Service, make_settings
from tests.service.server_process import ServerProcess, free_port, start_server

# Far above any answer a working service gives; a request still unanswered then counts as hung.
HANG_S = 60.0
QUEUE_ONLY = {"WORKSITE_RUN_JOBS": "false"}  # jobs are only queued: the burst measures the service, not solves


@pytest.fixture
def server(tmp_path: Path, database_url: str) -> Iterator[tuple[ServerProcess, str]]:
    port = free_port()
    started = start_server(tmp_path / "data", database_url, port, tmp_path / "server.log", **QUEUE_ONLY)
    try:
        yield started, f"http://127.0.0.1:{port}"
    finally:
        started.process.terminate()
        started.process.wait(timeout=30)


def _seed_scenario(base_url: str, key: str) -> int:
    headers = {"Authorization": f"Bearer {key}"}
    with httpx.Client(base_url=base_url, headers=headers, timeout=HANG_S) as client:
        site = client.post("/api/v1/sites", json={"name": "burst"}).json()
        scenario = json.loads((SCENARIO_DIR / "transport_reference.json").read_text())
        created = client.post(f"/api/v1/sites/{site['id']}/scenarios", json=scenario)
        assert created.status_code == 201, created.text
        return int(created.json()["id"])


async def _burst(base_url: str, key: str, requests: list[tuple[str, str, Any]]) -> list[httpx.Response | str]:
    """Send every request at once, each on its own connection; a request that fails to get an answer gives its error."""
    limits = httpx.Limits(max_connections=None, max_keepalive_connections=0)
    headers = {"Authorization": f"Bearer {key}"}
    async with httpx.AsyncClient(base_url=base_url, headers=headers, limits=limits, timeout=HANG_S) as client:

        async def one(method: str, url: str, body: Any) -> httpx.Response | str:
            try:
                return await client.request(method, url, json=body)
            except httpx.HTTPError as exc:
                return f"{type(exc).__name__}: {exc}"

        return await asyncio.gather(*(one(*request) for request in requests))


def _statuses(answers: list[httpx.Response | str]) -> Counter[int | str]:
    return Counter(a.status_code if isinstance(a, httpx.Response) else "no answer" for a in answers)


def _refusals_say_when(answers: list[httpx.Response | str]) -> None:
    for answer in answers:
        if isinstance(answer, httpx.Response) and answer.status_code in (429, 503):
            assert int(answer.headers["Retry-After"]) >= 1
            assert answer.json()["detail"]


def test_a_burst_of_reads_is_answered_and_the_service_recovers(server: tuple[ServerProcess, str]) -> None:
    started, base_url = server
    answers = asyncio.run(_burst(base_url, started.key, [("GET", "/api/v1/me", None)] * 400))
    statuses = _statuses(answers)
    assert set(statuses) <= {200, 503}, statuses  # no 500, no timeout, no dropped connection
    assert statuses[200] > 0, statuses
    _refusals_say_when(answers)
    with httpx.Client(base_url=base_url, headers={"Authorization": f"Bearer {started.key}"}, timeout=HANG_S) as c:
        assert c.get("/api/v1/me").status_code == 200
        assert c.get("/api/v1/health").status_code == 200


def test_a_burst_of_submissions_acknowledges_every_job_it_makes(
    server: tuple[ServerProcess, str], database_url: str
) -> None:
    started, base_url = server
    scenario_id = _seed_scenario(base_url, started.key)
    answers = asyncio.run(_burst(base_url, started.key, [("POST", "/api/v1/jobs", {"scenario_id": scenario_id})] * 200))
    statuses = _statuses(answers)
    assert set(statuses) <= {202, 429, 503}, statuses
    assert statuses[202] > 0, statuses
    _refusals_say_when(answers)
    engine = create_engine(database_url, poolclass=NullPool)
    try:
        with engine.connect() as connection:
            stored = connection.scalar(select(func.count()).select_from(Job))
    finally:
        engine.dispose()
    assert stored == statuses[202], f"{stored} jobs stored, {statuses[202]} acknowledged"


def test_streams_are_limited_per_key(tmp_path: Path, database_url: str) -> None:
    port = free_port()
    started = start_server(
        tmp_path / "data", database_url, port, tmp_path / "server.log", WORKSITE_MAX_STREAMS_PER_KEY="3", **QUEUE_ONLY
    )
    base_url = f"http://127.0.0.1:{port}"
    try:
        scenario_id = _seed_scenario(base_url, started.key)

        async def scenario() -> tuple[list[int], int, int]:
            headers = {"Authorization": f"Bearer {started.key}"}
            limits = httpx.Limits(max_connections=None)
            async with httpx.AsyncClient(base_url=base_url, headers=headers, limits=limits, timeout=HANG_S) as client:
                job = (await client.post("/api/v1/jobs", json={"scenario_id": scenario_id})).json()
                url = f"/api/v1/jobs/{job['id']}/events"
                async with (  # a queued job's stream stays open: three of them are this key's limit
                    client.stream("GET", url) as first,
                    client.stream("GET", url) as second,
                    client.stream("GET", url) as third,
                ):
                    opened = [first.status_code, second.status_code, third.status_code]
                    fourth = await client.get(url)
                    assert fourth.status_code == 429, fourth.text
                    assert int(fourth.headers["Retry-After"]) >= 1
                    reads = (await client.get(f"/api/v1/jobs/{job['id']}")).status_code  # reads still go through
                # The three closed: a stream opens again once the service has seen them go (at its next poll).
                for _attempt in range(100):
                    async with client.stream("GET", url) as again:
                        after = again.status_code
                    if after != 429:
                        break
                    await asyncio.sleep(0.1)
                return opened, reads, after

        opened, reads, after = asyncio.run(scenario())
        assert opened == [200, 200, 200]
        assert reads == 200
        assert after == 200
    finally:
        started.process.terminate()
        started.process.wait(timeout=30)


def test_writes_are_rate_limited_per_key(tmp_path: Path, database_url: str) -> None:
    settings = make_settings(tmp_path / "data", database_url, write_burst_per_key=3, write_rate_per_key_per_s=0.01)
    keys: list[str] = []
    with TestClient(create_app(settings, announce=keys.append)) as client:
        service = Service(client, keys[0], settings)
        other = service.make_key("site_manager")
        made = [service.post("/api/v1/sites", json={"name": f"site {n}"}).status_code for n in range(3)]
        refused = service.post("/api/v1/sites", json={"name": "one too many"})
        assert made == [201, 201, 201]
        assert refused.status_code == 429, refused.text
        assert int(refused.headers["Retry-After"]) >= 1
        assert "nothing was done" in refused.json()["detail"]
        assert service.get("/api/v1/sites").status_code == 200  # reads are not writes
        assert service.post("/api/v1/sites", json={"name": "another key"}, key=other).status_code == 201
        names = [site["name"] for site in service.get("/api/v1/sites").json()["data"]]
        assert "one too many" not in names and len(names) == 4
