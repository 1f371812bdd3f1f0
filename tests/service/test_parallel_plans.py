"""A plan job's candidate groups on the local pool's idle workers (issue 25, item 4): a real pool of two
spawned warm workers on an SQLite file, a plan of two independent candidate groups (one face, a loader of
each of two machine models).

The observable that groups ran in more than one process is the pool's own log line, written when the
plan's process closes its groups, naming the process that solved each one; its pids are checked to
be the pool's workers. The plan is compared with the same request planned in this process without
any executor (the serial path), less its timings.
"""

from __future__ import annotations

import json
import logging
import os
import re
import signal
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
from fastapi.testclient import TestClient

from api_schemas.plan_request import PlanRequest
from backend.app import create_app
from backend.jobs.group_lending import MAX_GROUP_RUNS, GroupBoard
from backend.jobs.group_messages import GroupTask
from backend.jobs.local_pool import LocalProcessPool
from backend.orm import Plan, Site, SiteFile
from backend.site_surfaces import load_inputs
from tests.scheduling.plan_factories import MOUND_SITE, two_model_request_document
from tests.service.conftest import Service, make_settings
from worksite_engine import api
from worksite_engine.scheduling.cycle_costs import MemoryCycleCostStore
from worksite_engine.site.synthetic_site import esri_ascii_text

SITE = MOUND_SITE
REQUEST = two_model_request_document()  # two machine models: two candidate groups (3 and 2 solves)
SOLVED_BY = re.compile(r"job (\d+): candidate groups solved: (\d+) groups in (\d+) processes: (.*)")


@pytest.fixture(scope="module")
def serial_documents() -> dict[str, dict[str, Any]]:
    """The serial plans, by request, once per module: every test uploads the same files."""
    return {}


def _serial_document(service: Service, job: dict[str, Any], cache: dict[str, dict[str, Any]]) -> dict[str, Any]:
    """The job's plan made again in this process without an executor, from the site files as the job read them."""
    with service.client.app.state.sessions() as session:  # type: ignore[attr-defined]
        plan = session.get(Plan, job["plan_id"])
        assert plan is not None
        key = json.dumps(plan.request, sort_keys=True)
        if key not in cache:
            site = session.get(Site, plan.site_id)
            terrain, design = session.get(SiteFile, plan.terrain_file_id), session.get(SiteFile, plan.design_file_id)
            assert site is not None and terrain is not None and design is not None
            inputs = load_inputs(service.settings.upload_dir, site, terrain, design, None)
            request = PlanRequest.model_validate(plan.request)
            document = api.plan(request, inputs.terrain, inputs.design, None, MemoryCycleCostStore())
            assert document.status == "planned", document.message
            cache[key] = _comparable(document.model_dump(mode="json"))
    return cache[key]


def _comparable(document: dict[str, Any]) -> dict[str, Any]:
    """The plan less its wall times (its timings, and HiGHS's time in the allocation), which differ run to run."""
    comparable = {name: value for name, value in document.items() if name != "timings_s"}
    allocation = {name: value for name, value in document["allocation"].items() if name != "solve_time_s"}
    allocation["message"] = re.sub(r"HiGHS, [0-9.]+ s", "HiGHS", allocation["message"])
    return comparable | {"allocation": allocation}


@pytest.fixture
def two_workers(tmp_path: Path, caplog: pytest.LogCaptureFixture) -> Iterator[Service]:
    caplog.set_level(logging.INFO, logger="worksite.jobs")
    keys: list[str] = []
    settings = make_settings(
        tmp_path / "data", f"sqlite:///{tmp_path / 'service.db'}", workers=2, job_poll_interval_s=0.05
    )
    with TestClient(create_app(settings, announce=keys.append)) as client:
        service = Service(client, keys[0], settings)
        pool = _pool(service)
        deadline = time.monotonic() + 120
        while not (len(pool._idle) == 2 and all(w.ready for w in pool._idle)):  # both warm, so both can take a group
            assert time.monotonic() < deadline, "the workers did not warm up"
            time.sleep(0.1)
        yield service


def _pool(service: Service) -> LocalProcessPool:
    runner = service.client.app.state.runner  # type: ignore[attr-defined]
    assert isinstance(runner, LocalProcessPool)
    return runner


def _worker_pids(pool: LocalProcessPool) -> set[int]:
    return {w.process.pid for w in [*pool._idle, *pool._running.values(), *pool._lent] if w.process.pid}


def _submit_plan(service: Service) -> str:
    site = service.post("/api/v1/sites", json={"name": "one mound, two machine models"}).json()
    for kind, grid in (("terrain", SITE.terrain()), ("design", SITE.design())):
        uploaded = service.post(
            f"/api/v1/sites/{site['id']}/{kind}", files={"file": (f"{kind}.asc", esri_ascii_text(grid))}
        )
        assert uploaded.status_code == 201, uploaded.text
    created = service.post(f"/api/v1/sites/{site['id']}/plans", json=REQUEST)
    assert created.status_code == 202, created.text
    return f"/api/v1/jobs/{created.json()['job_id']}"


def _plan_document(service: Service, job: dict[str, Any]) -> dict[str, Any]:
    with service.client.app.state.sessions() as session:  # type: ignore[attr-defined]
        plan = session.get(Plan, job["plan_id"])
        assert plan is not None and plan.document is not None
        return _comparable(plan.document)


def _wait_for_lent_worker(pool: LocalProcessPool, timeout_s: float = 120.0) -> int:
    deadline = time.monotonic() + timeout_s
    while not pool._lent:
        assert time.monotonic() < deadline, "no worker was lent a candidate group"
        time.sleep(0.02)
    pid = pool._lent[0].process.pid
    assert pid is not None
    return pid


def _solvers_logged(caplog: pytest.LogCaptureFixture, job_url: str) -> list[int]:
    job_id = job_url.rsplit("/", 1)[-1]
    lines = [m for r in caplog.records if (m := SOLVED_BY.match(r.getMessage())) and m.group(1) == job_id]
    assert len(lines) == 1, [r.getMessage() for r in caplog.records]
    return [int(part.split()[0]) for part in lines[0].group(4).split(", ")]


def test_a_plans_groups_run_in_both_workers_with_progress_and_give_the_serial_plan(
    two_workers: Service, caplog: pytest.LogCaptureFixture, serial_documents: dict[str, dict[str, Any]]
) -> None:
    pool = _pool(two_workers)
    pids = _worker_pids(pool)
    url = _submit_plan(two_workers)
    seen: list[str] = []
    deadline = time.monotonic() + 240
    while (job := two_workers.get(url).json())["status"] not in ("succeeded", "failed", "cancelled"):
        assert time.monotonic() < deadline, job
        if not seen or seen[-1] != job["message"]:
            seen.append(job["message"])
        time.sleep(0.05)
    assert job["status"] == "succeeded", job["message"]
    solvers = _solvers_logged(caplog, url)
    assert len(solvers) == 2 and set(solvers) == pids, (solvers, pids)  # one group in each warm worker
    counts = [
        tuple(map(int, m.groups())) for t in seen if (m := re.match(r"candidate cycles solved: (\d+) of (\d+)", t))
    ]
    assert any(0 < done < total for done, total in counts), seen  # progress after one group, before the other
    assert _plan_document(two_workers, job) == _serial_document(two_workers, job, serial_documents)


def test_a_lent_worker_killed_mid_group_costs_a_rerun_not_a_candidate(
    two_workers: Service, caplog: pytest.LogCaptureFixture, serial_documents: dict[str, dict[str, Any]]
) -> None:
    pool = _pool(two_workers)
    url = _submit_plan(two_workers)
    victim = _wait_for_lent_worker(pool)
    time.sleep(1.0)  # into its group's solves
    os.kill(victim, signal.SIGKILL)
    job = two_workers.wait_for_job(url, timeout_s=240)
    assert job["status"] == "succeeded", job["message"]
    deaths = [r.getMessage() for r in caplog.records if "died solving candidate group" in r.getMessage()]
    assert len(deaths) == 1 and str(victim) in deaths[0] and "the group runs again" in deaths[0], deaths
    assert victim not in _solvers_logged(caplog, url)
    assert _plan_document(two_workers, job) == _serial_document(
        two_workers, job, serial_documents
    )  # every candidate, solved as serially
    deadline = time.monotonic() + 10
    while len(pool._idle) < 2:  # the job's worker is back once the pool has read its last word
        assert time.monotonic() < deadline
        time.sleep(0.05)
    assert victim not in _worker_pids(pool) and pool._spawned == 3  # its slot has a fresh worker


def test_a_cancelled_parallel_plan_abandons_its_lent_group_and_ends_at_once(two_workers: Service) -> None:
    pool = _pool(two_workers)
    url = _submit_plan(two_workers)
    helper = _wait_for_lent_worker(pool)
    time.sleep(0.5)
    asked = time.monotonic()
    assert two_workers.post(f"{url}/cancel").status_code == 200
    job = two_workers.wait_for_job(url, timeout_s=60)
    assert job["status"] == "cancelled" and job["message"] == "cancelled while running", job
    assert time.monotonic() - asked < 10.0  # well inside CANCEL_GRACE_S: nobody was killed
    deadline = time.monotonic() + 10
    while pool._lent or pool._boards:  # the lent worker stops at its next IPOPT iteration and is idle again
        assert time.monotonic() < deadline, (pool._lent, pool._boards)
        time.sleep(0.05)
    assert helper in _worker_pids(pool) and pool._spawned == 2


def test_a_group_is_run_again_once_after_its_process_dies_and_then_fails_its_job() -> None:
    task = GroupTask(7, 1, api.solve_cost_group, [])
    board: GroupBoard[str] = GroupBoard("owner", (task,))
    for run in range(1, MAX_GROUP_RUNS + 1):
        assert board.next_task() == task
        board.lend(task, f"helper {run}")
        failure = board.lost(1, -9)
        if run < MAX_GROUP_RUNS:
            assert failure is None and list(board.pending) == [task]
    assert failure is not None and failure.results is None and failure.job_id == 7
    assert failure.error is not None and "candidate group 2 died 2 times (last exit code -9)" in failure.error
    assert board.next_task() is None
