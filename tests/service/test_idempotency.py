"""Idempotent submission (issue 23, item 3): ``Idempotency-Key`` on ``POST /jobs`` and ``POST /sites/{id}/plans``.

On SQLite and PostgreSQL: a retry answers with the first request's job, also when the requests race
(in one process, and through a real ``worksite serve`` process); another request under the same key is
a 422; keys are per API key; a malformed key is a 400 with a sentence; an expired key names a new request.
The service here only queues jobs (``run_jobs=False``): no test needs one solved.
"""

from __future__ import annotations

import re
import threading
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import httpx
import pytest
from fastapi.testclient import TestClient
from sqlalchemy import func, select

from api_schemas.job_resource import JobCreate
from backend.app import create_app
from backend.auth import Caller
from backend.idempotency import submission
from backend.idempotency_orm import IdempotencyRecord
from backend.orm import Job
from tests.service.conftest import Service, make_settings, reference_scenario
from tests.service.server_process import free_port, start_server
from tests.service.test_plans import plan_body, site_with_surfaces

RACERS = 16  # requests sent at once with one key: more than the service's request threads' share of a burst


@pytest.fixture
def queue(tmp_path: Path, database_url: str) -> Iterator[Service]:
    keys: list[str] = []
    settings = make_settings(tmp_path / "data", database_url, run_jobs=False, idempotency_retention_s=2.0)
    with TestClient(create_app(settings, announce=keys.append)) as client:
        yield Service(client, keys[0], settings)


def _submit(service: Service, url: str, body: dict[str, Any], key: str | None, api_key: str | None = None) -> Any:
    headers = service.headers(api_key)
    if key is not None:
        headers["Idempotency-Key"] = key
    return service.client.post(url, json=body, headers=headers)


def _scenario(service: Service) -> int:
    site = service.post("/api/v1/sites", json={"name": "idempotent"}).json()
    scenario = service.post(f"/api/v1/sites/{site['id']}/scenarios", json=reference_scenario()).json()
    return int(scenario["id"])


def _job_count(service: Service) -> int:
    return int(service.get("/api/v1/jobs").json()["total"])


def test_a_retried_job_submission_answers_with_the_first_job(queue: Service) -> None:
    scenario_id = _scenario(queue)
    body = {"scenario_id": scenario_id}
    first = _submit(queue, "/api/v1/jobs", body, "retry-1")
    assert first.status_code == 202, first.text
    assert "idempotent-replayed" not in first.headers
    again = _submit(queue, "/api/v1/jobs", body, "retry-1")
    assert again.status_code == 202
    assert again.json()["id"] == first.json()["id"]
    assert again.headers["location"] == first.headers["location"] == f"/api/v1/jobs/{first.json()['id']}"
    assert again.headers["idempotent-replayed"] == "true"
    assert _job_count(queue) == 1
    # Without a key every request is a new job, as before; another key is another request.
    assert _submit(queue, "/api/v1/jobs", body, None).json()["id"] != first.json()["id"]
    assert _submit(queue, "/api/v1/jobs", body, "retry-2").json()["id"] != first.json()["id"]
    assert _job_count(queue) == 3


def test_the_same_key_with_another_request_is_refused_with_a_sentence(queue: Service) -> None:
    first_scenario, second_scenario = _scenario(queue), _scenario(queue)
    assert _submit(queue, "/api/v1/jobs", {"scenario_id": first_scenario}, "k").status_code == 202
    other = _submit(queue, "/api/v1/jobs", {"scenario_id": second_scenario}, "k")
    assert other.status_code == 422
    assert "was used with another request" in other.json()["detail"] and other.json()["field"] == "Idempotency-Key"
    # The same key on the other operation is another request too.
    site_id = queue.get(f"/api/v1/scenarios/{first_scenario}").json()["site_id"]
    as_plan = _submit(queue, f"/api/v1/sites/{site_id}/plans", plan_body(), "k")
    assert as_plan.status_code == 422 and "was used with another request" in as_plan.json()["detail"]
    assert _job_count(queue) == 1


def test_keys_belong_to_their_api_key(queue: Service) -> None:
    scenario_id = _scenario(queue)
    site_id = queue.get(f"/api/v1/scenarios/{scenario_id}").json()["site_id"]
    manager = queue.make_key("site_manager", (site_id,))
    body = {"scenario_id": scenario_id}
    mine = _submit(queue, "/api/v1/jobs", body, "shared-key").json()
    theirs = _submit(queue, "/api/v1/jobs", body, "shared-key", manager)
    assert theirs.status_code == 202 and theirs.json()["id"] != mine["id"]
    assert "idempotent-replayed" not in theirs.headers
    assert _submit(queue, "/api/v1/jobs", body, "shared-key", manager).json()["id"] == theirs.json()["id"]
    # Another client's key with another body is its own business, not a conflict with ours.
    other_scenario = queue.post(f"/api/v1/sites/{site_id}/scenarios", json=reference_scenario()).json()["id"]
    assert _submit(queue, "/api/v1/jobs", {"scenario_id": other_scenario}, "k2", manager).status_code == 202
    assert _submit(queue, "/api/v1/jobs", body, "k2").status_code == 202
    assert _job_count(queue) == 4


def test_malformed_keys_are_refused_with_a_sentence(queue: Service) -> None:
    body = {"scenario_id": _scenario(queue)}
    auth = queue.headers()
    cases: list[tuple[list[tuple[str, str | bytes]], str]] = [
        ([("Idempotency-Key", "")], "is empty"),
        ([("Idempotency-Key", "x" * 256)], "256 characters long"),
        ([("Idempotency-Key", "tab\there")], "printable ASCII"),
        ([("Idempotency-Key", b"caf\xe9")], "printable ASCII"),
        ([("Idempotency-Key", "one"), ("Idempotency-Key", "two")], "send one Idempotency-Key header"),
        ([("Idempotency-Key", " padded")], "starts or ends with a space"),  # only in-process: HTTP strips it
    ]
    for headers, words in cases:
        answer = queue.client.post("/api/v1/jobs", json=body, headers=[*auth.items(), *headers])
        assert answer.status_code == 400, (headers, answer.text)
        assert words in answer.json()["detail"] and answer.json()["field"] == "Idempotency-Key"
    assert _submit(queue, "/api/v1/jobs", body, "x" * 255).status_code == 202
    document = queue.client.get("/openapi.json").json()
    (parameter,) = [p for p in document["paths"]["/api/v1/jobs"]["post"]["parameters"] if p["in"] == "header"]
    pattern = re.compile(parameter["schema"]["pattern"])
    assert parameter["name"] == "Idempotency-Key" and parameter["schema"]["maxLength"] == 255
    assert pattern.search("x" * 255) and pattern.search("a b") and not pattern.search(" a") and not pattern.search("")
    assert _submit(queue, "/api/v1/jobs", body, '"8e03978e-40d5-43e8-bc93-6894a57f9324"').status_code == 202
    assert _job_count(queue) == 2


def test_an_expired_key_names_a_new_request(queue: Service) -> None:
    body = {"scenario_id": _scenario(queue)}
    first = _submit(queue, "/api/v1/jobs", body, "old").json()
    time.sleep(queue.settings.idempotency_retention_s + 0.5)
    later = _submit(queue, "/api/v1/jobs", {"scenario_id": _scenario(queue)}, "old")
    assert later.status_code == 202 and later.json()["id"] != first["id"]
    with queue.client.app.state.sessions() as session:  # type: ignore[attr-defined]
        records = list(session.scalars(select(IdempotencyRecord)))
    assert [record.job_id for record in records] == [later.json()["id"]]  # the expired one was pruned


def test_a_retried_plan_submission_answers_with_the_first_plan(queue: Service) -> None:
    site_id = site_with_surfaces(queue)
    url = f"/api/v1/sites/{site_id}/plans"
    first = _submit(queue, url, plan_body(), "plan-1")
    assert first.status_code == 202, first.text
    again = _submit(queue, url, plan_body(), "plan-1")
    assert again.status_code == 202 and again.headers["idempotent-replayed"] == "true"
    assert again.json()["id"] == first.json()["id"] and again.json()["job_id"] == first.json()["job_id"]
    assert again.headers["location"] == first.headers["location"] == f"/api/v1/plans/{first.json()['id']}"
    assert queue.get(url).json()["total"] == 1
    bigger = _submit(queue, url, plan_body(tonnes=130.0), "plan-1")
    assert bigger.status_code == 422 and "was used with another request" in bigger.json()["detail"]
    # A request refused before anything is stored keeps no key: the corrected request may use it.
    refused = _submit(queue, url, plan_body(tonnes=90_000), "plan-2")
    assert refused.status_code == 422 and "cut region C1 holds" in refused.json()["detail"]
    assert _submit(queue, url, plan_body(tonnes=100.0), "plan-2").status_code == 202
    assert queue.get(url).json()["total"] == 2


def test_racing_requests_with_one_key_make_one_job(queue: Service) -> None:
    """The race, step by step: the loser looks before the winner commits, and writes after."""
    scenario_id = _scenario(queue)
    site_id = queue.get(f"/api/v1/scenarios/{scenario_id}").json()["site_id"]
    admin = Caller(key_id=1, role="admin", site_ids=None)  # the first key of a fresh database
    once = submission(admin, "race", "POST /api/v1/jobs", JobCreate(scenario_id=scenario_id), 60.0)
    sessions = queue.client.app.state.sessions  # type: ignore[attr-defined]
    with sessions() as loser_session, sessions() as winner_session:
        assert once.earlier_job(loser_session) is None  # the loser finds no key yet ...
        winner_job = Job(site_id=site_id, scenario_id=scenario_id)
        winner_session.add(winner_job)
        winner, replayed = once.commit(winner_session, winner_job)  # ... the winner commits its job and key ...
        assert not replayed
        loser_job = Job(site_id=site_id, scenario_id=scenario_id)
        loser_session.add(loser_job)
        answer, replayed = once.commit(loser_session, loser_job)  # ... and the constraint refuses the loser's
        assert replayed and answer.id == winner.id
        assert loser_session.scalar(select(func.count()).select_from(Job)) == 1


def test_a_burst_of_retries_through_a_real_server_makes_one_job(tmp_path: Path, database_url: str) -> None:
    port = free_port()
    server = start_server(tmp_path / "data", database_url, port, tmp_path / "server.log", WORKSITE_RUN_JOBS="false")
    base = f"http://127.0.0.1:{port}"
    try:
        auth = {"Authorization": f"Bearer {server.key}"}
        with httpx.Client(base_url=base, headers=auth, timeout=60) as client:
            site = client.post("/api/v1/sites", json={"name": "burst"}).json()
            scenario = client.post(f"/api/v1/sites/{site['id']}/scenarios", json=reference_scenario()).json()
        answers: list[httpx.Response] = []
        start = threading.Barrier(RACERS)

        def racer() -> None:
            with httpx.Client(base_url=base, headers={**auth, "Idempotency-Key": "burst-1"}, timeout=60) as client:
                start.wait()
                answers.append(client.post("/api/v1/jobs", json={"scenario_id": scenario["id"]}))

        threads = [threading.Thread(target=racer) for _ in range(RACERS)]
        for thread in threads:
            thread.start()
        for thread in threads:
            thread.join(90)
        assert len(answers) == RACERS
        assert {answer.status_code for answer in answers} == {202}, [a.text for a in answers if a.status_code != 202]
        assert len({answer.json()["id"] for answer in answers}) == 1
        assert len({answer.headers["location"] for answer in answers}) == 1
        assert sum(answer.headers.get("idempotent-replayed") == "true" for answer in answers) == RACERS - 1
        with httpx.Client(base_url=base, headers=auth, timeout=60) as client:
            assert client.get("/api/v1/jobs").json()["total"] == 1
    finally:
        server.process.terminate()
        server.process.wait(30)
