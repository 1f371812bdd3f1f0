"""Plan requests bounded at submission, and plan jobs held to their budgets (issue 23, item 4).

On SQLite and PostgreSQL: a request that would make a plan job allocate unbounded work is refused
with a 422 and a sentence before anything is stored; a plan job that goes over its wall-clock or
memory budget (set small through the settings) fails with the reason, and the same worker process
then runs the next job; a cancelled plan stops by itself, without its worker being killed.
"""

from __future__ import annotations

import copy
import math
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import pytest
from fastapi.testclient import TestClient

from backend.app import create_app
from backend.jobs.local_pool import LocalProcessPool
from tests.service.conftest import Service, make_settings, reference_scenario
from tests.service.test_plans import plan_body, site_with_surfaces


def _changed(path: tuple[Any, ...], value: Any) -> dict[str, Any]:
    body = copy.deepcopy(plan_body())
    target: Any = body
    for part in path[:-1]:
        target = target.setdefault(part, {}) if isinstance(part, str) else target[part]
    target[path[-1]] = value
    return body


def _truck(dump_id: str) -> dict[str, Any]:
    return {
        "dump_id": dump_id,
        "kind": "truck",
        "x_m": 15.5,
        "y_m": 34.0,
        "heading_rad": -math.pi / 2,
        "truck_count": 3,
        "haul_rate_t_per_h": 400,
    }


def _many_dumps(count: int, **changes: Any) -> dict[str, Any]:
    body = copy.deepcopy(plan_body())
    body["dumps"] = [_truck(f"T{k}") for k in range(count)]
    body["goals"][0]["dump_ids"] = [f"T{k}" for k in range(count)]
    for key, value in changes.items():
        body[key] = {**body.get(key, {}), **value}
    return body


# Each is what the probe sent (or its kind), and the words the refusal must contain.
UNBOUNDED_REQUESTS: dict[str, tuple[dict[str, Any], str]] = {
    "a block of a microsecond": (_changed(("shift", "block_length_h"), 1e-6), "greater than or equal to 0.1"),
    "a block of 1e9 h": (_changed(("shift", "block_length_h"), 1e9), "less than or equal to 24"),
    "a block longer than the shift": (
        _changed(("shift",), {"shift_length_h": 4.0, "block_length_h": 6.0}),
        "give a block no longer than the shift",
    ),
    "240 blocks": (
        _changed(("shift",), {"shift_length_h": 24.0, "block_length_h": 0.1}),
        "240 blocks, more than the 100",
    ),
    "10,000 duplicate goals": (
        dict(plan_body(), goals=[plan_body()["goals"][0]] * 10_000),
        "at most 50 items",
    ),
    "two goals of one id": (
        dict(plan_body(), goals=[plan_body()["goals"][0]] * 2),
        "goal id G is given more than once",
    ),
    "10,000 dump ids": (_changed(("goals", 0, "dump_ids"), ["T"] * 10_000), "at most 50 items"),
    "a dump id twice": (_changed(("goals", 0, "dump_ids"), ["T", "T"]), "names dump point T more than once"),
    "an unknown dump id": (_changed(("goals", 0, "dump_ids"), ["T", "nowhere"]), "the request's dumps do not have"),
    "seed 2**80": (_changed(("options", "seed"), 2**80), "less than or equal to 4294967295"),
    "a negative seed": (_changed(("options", "seed"), -1), "greater than or equal to 0"),
    "1e-300 tonnes": (_changed(("goals", 0, "tonnes"), 1e-300), "greater than or equal to 1"),
    "1e308 tonnes": (_changed(("goals", 0, "tonnes"), 1e308), "less than or equal to 10000000"),
    "a fuel price of 1e308": (_changed(("shift", "fuel_price_per_l"), 1e308), "fuel_price_per_l"),
    "a machine rate of 1e308": (_changed(("fleet", 0, "machine_rate_per_h"), 1e308), "machine_rate_per_h"),
    "a haul rate of 1e308": (_changed(("dumps", 0, "haul_rate_t_per_h"), 1e308), "haul_rate_t_per_h"),
    "a cost limit of 1e308": (_changed(("shift", "max_operating_cost"), 1e308), "max_operating_cost"),
    "one model twice in the fleet": (
        dict(plan_body(), fleet=[plan_body()["fleet"][0]] * 2),
        "lists machine model reference-midsize more than once",
    ),
    "200 loaders": (
        dict(
            plan_body(),
            fleet=[
                {"machine_model": "reference-midsize", "count": 100, "machine_rate_per_h": 90},
                {"machine_model": "large-30t", "count": 100, "machine_rate_per_h": 90},
            ],
        ),
        "200 loaders, more than the 100",
    ),
    # Schema-valid, but checked against the site: 50 dumps at 9 advance points are 458 cycle solves.
    "458 cycle solves": (_many_dumps(50, options={"advance_points": 9}), "458 cycle solves"),
    # 100 loaders over 100 blocks with 25 dump points: 270,000 allocation variables.
    "270,000 allocation variables": (
        _many_dumps(25, shift={"shift_length_h": 10.0, "block_length_h": 0.1})
        | {"fleet": [{"machine_model": "reference-midsize", "count": 100, "machine_rate_per_h": 90}]},
        "270,000 variables",
    ),
}


def test_unbounded_plan_requests_are_refused_at_submission_and_nothing_is_stored(service: Service) -> None:
    site_id = site_with_surfaces(service)
    for name, (body, words) in UNBOUNDED_REQUESTS.items():
        answer = service.post(f"/api/v1/sites/{site_id}/plans", json=body)
        assert answer.status_code == 422, (name, answer.status_code, answer.text[:300])
        assert words in answer.json()["detail"], (name, answer.json()["detail"][:500])
    assert service.get(f"/api/v1/sites/{site_id}/plans").json()["count"] == 0
    assert service.get("/api/v1/jobs").json()["count"] == 0


@contextmanager
def _one_worker(tmp_path: Path, database_url: str, **budget: Any) -> Iterator[Service]:
    keys: list[str] = []
    settings = make_settings(tmp_path / "data", database_url, workers=1, job_poll_interval_s=0.05, **budget)
    with TestClient(create_app(settings, announce=keys.append)) as client:
        yield Service(client, keys[0], settings)


def _pool(service: Service) -> LocalProcessPool:
    runner = service.client.app.state.runner  # type: ignore[attr-defined]
    assert isinstance(runner, LocalProcessPool)
    return runner


def _worker_pid(service: Service) -> int:
    pool = _pool(service)
    (worker,) = [*pool._idle, *pool._running.values()]
    assert worker.process.pid is not None
    return worker.process.pid


def _plan_job(service: Service, site_id: int) -> str:
    created = service.post(f"/api/v1/sites/{site_id}/plans", json=plan_body())
    assert created.status_code == 202, created.text
    return f"/api/v1/jobs/{created.json()['job_id']}"


def _next_job_runs_in_the_same_worker(service: Service, pid: int) -> None:
    site = service.post("/api/v1/sites", json={"name": "next"}).json()
    scenario = service.post(f"/api/v1/sites/{site['id']}/scenarios", json=reference_scenario())
    assert scenario.status_code == 201, scenario.text
    submitted = service.post("/api/v1/jobs", json={"scenario_id": scenario.json()["id"]})
    assert submitted.status_code == 202, submitted.text
    job = service.wait_for_job(str(submitted.headers["location"]))
    assert job["status"] == "succeeded", job
    assert _worker_pid(service) == pid and _pool(service)._spawned == 1  # never replaced


@pytest.mark.parametrize(
    ("budget", "reason"),
    [
        ({"plan_job_wall_clock_s": 1.0}, "the plan job went over its wall-clock budget of 1 s"),
        ({"plan_job_memory_mb": 1}, "the plan job went over its memory budget of 1 MB"),
    ],
    ids=["wall clock", "memory"],
)
def test_a_plan_over_its_budget_fails_with_the_reason_and_its_worker_runs_the_next_job(
    tmp_path: Path, database_url: str, budget: dict[str, Any], reason: str
) -> None:
    with _one_worker(tmp_path, database_url, **budget) as service:
        site_id = site_with_surfaces(service)
        pid = _worker_pid(service)
        job = service.wait_for_job(_plan_job(service, site_id), timeout_s=240)
        assert job["status"] == "failed" and reason in job["message"], job
        plan = service.get(f"/api/v1/plans/{job['plan_id']}").json()
        assert plan["summary"] is None  # nothing of the stopped run is kept
        _next_job_runs_in_the_same_worker(service, pid)


def test_a_cancelled_plan_stops_by_itself_and_its_worker_is_not_killed(tmp_path: Path, database_url: str) -> None:
    with _one_worker(tmp_path, database_url) as service:
        site_id = site_with_surfaces(service)
        pid = _worker_pid(service)
        url = _plan_job(service, site_id)
        deadline = time.monotonic() + 120
        while "candidate cycles solved" not in service.get(url).json()["message"]:
            assert time.monotonic() < deadline, "the plan never started solving"
            time.sleep(0.05)
        assert service.post(f"{url}/cancel").status_code == 200
        job = service.wait_for_job(url, timeout_s=120)
        # "(the worker was stopped)" would mean the pool had to kill the process.
        assert job["status"] == "cancelled" and job["message"] == "cancelled while running", job
        _next_job_runs_in_the_same_worker(service, pid)
