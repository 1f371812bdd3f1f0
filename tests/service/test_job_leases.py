"""Job leases on a real SQLite file and a real PostgreSQL database: claims, fencing, expiry (issue 18)."""

from __future__ import annotations

import threading
import time
from collections.abc import Iterator

import pytest
from sqlalchemy import func, select
from sqlalchemy.orm import Session, sessionmaker

from backend.database import make_engine, migrate, session_factory
from backend.jobs import job_store
from backend.jobs.job_store import LeaseLostError
from backend.orm import Job, JobAttempt, Result, Scenario, Site
from tests.service.conftest import reference_scenario


@pytest.fixture
def sessions(database_url: str) -> Iterator[sessionmaker[Session]]:
    engine = make_engine(database_url)
    migrate(engine)
    yield session_factory(engine)
    engine.dispose()


def _queue(sessions: sessionmaker[Session], count: int) -> list[int]:
    with sessions() as session:
        site = Site(name="leases")
        session.add(site)
        session.flush()
        scenario = Scenario(site_id=site.id, name="s", kind="transport", document=reference_scenario())
        session.add(scenario)
        session.flush()
        jobs = [Job(site_id=site.id, scenario_id=scenario.id) for _ in range(count)]
        session.add_all(jobs)
        session.commit()
        return [job.id for job in jobs]


def _job(sessions: sessionmaker[Session], job_id: int) -> Job:
    with sessions() as session:
        job = session.get(Job, job_id)
        assert job is not None
        return job


def test_a_claim_takes_a_lease_whose_token_is_the_attempt(sessions: sessionmaker[Session]) -> None:
    (job_id,) = _queue(sessions, 1)
    with sessions() as session:
        lease = job_store.claim_next(session, "test-owner", lease_s=30.0)
        assert lease is not None and (lease.job_id, lease.token, lease.owner) == (job_id, 1, "test-owner")
        assert job_store.claim_next(session, "other", lease_s=30.0) is None  # nothing else is queued
        assert job_store.start_attempt(session, lease, 30.0, "host-a", 4242)
        assert not job_store.start_attempt(session, lease, 30.0, "host-b", 4343)  # a task delivered twice
    job = _job(sessions, job_id)
    assert job.status == "running" and job.lease_owner == "worker@host-a:4242" and job.lease_expires_at is not None
    with sessions() as session:
        (attempt,) = session.scalars(select(JobAttempt).where(JobAttempt.job_id == job_id))
        assert (attempt.attempt, attempt.claimed_by, attempt.solver_pid) == (1, "test-owner", 4242)


def test_a_stale_attempt_has_every_write_refused(sessions: sessionmaker[Session]) -> None:
    (job_id,) = _queue(sessions, 1)
    with sessions() as session:
        stale = job_store.claim_next(session, "first", lease_s=0.05)
        assert stale is not None
        time.sleep(0.1)
        # Only an expired lease is re-queued; the second claim gets a higher token.
        assert job_store.requeue_expired(session, max_attempts=3) == [(job_id, "queued")]
        current = job_store.claim_next(session, "second", lease_s=30.0)
        assert current is not None and current.token == stale.token + 1
        assert not job_store.renew(session, stale, 30.0)
        assert not job_store.start_attempt(session, stale, 30.0, "h", 1)
        with pytest.raises(LeaseLostError):
            job_store.record_progress(session, stale, 0.5, "stale progress")
        stale_result = Result(job_id=job_id, status="optimal", summary={"stale": True})
        assert not job_store.finish(session, stale, "succeeded", "stale", stale_result)
        assert job_store.record_progress(session, current, 0.25, "current progress") is False
        result = Result(job_id=job_id, status="optimal", summary={})
        assert job_store.finish(session, current, "succeeded", "done", result)
        assert not job_store.finish(session, current, "failed", "a second final write")
    job = _job(sessions, job_id)
    assert (job.status, job.message, job.attempts, job.lease_owner) == ("succeeded", "done", 2, None)
    with sessions() as session:
        results = session.scalars(select(Result).where(Result.job_id == job_id)).all()
        assert [(r.attempt, r.summary) for r in results] == [(2, {})]
        query = select(JobAttempt.attempt, JobAttempt.outcome).where(JobAttempt.job_id == job_id)
        outcomes = session.execute(query.order_by(JobAttempt.attempt)).all()
        assert [tuple(row) for row in outcomes] == [(1, "lease expired"), (2, "succeeded")]


def test_only_expired_leases_are_requeued_and_the_attempt_limit_holds(sessions: sessionmaker[Session]) -> None:
    live, dying = _queue(sessions, 2)
    with sessions() as session:
        assert job_store.claim_next(session, "a", lease_s=60.0) is not None
        lease = job_store.claim_next(session, "b", lease_s=0.05)
        assert lease is not None and lease.job_id == dying
        time.sleep(0.1)
        assert job_store.requeue_expired(session, max_attempts=1) == [(dying, "failed")]
    assert _job(sessions, live).status == "running"  # its holder is renewing: left alone
    failed = _job(sessions, dying)
    assert failed.status == "failed" and "not retried again" in failed.message


def test_a_cancelled_job_keeps_the_progress_it_had_reached(sessions: sessionmaker[Session]) -> None:
    (job_id,) = _queue(sessions, 1)
    with sessions() as session:
        lease = job_store.claim_next(session, "a", lease_s=30.0)
        assert lease is not None
        assert job_store.record_progress(session, lease, 0.4, "IPOPT iteration 40") is False
        job_store.request_cancel(session, job_id)
        assert job_store.record_progress(session, lease, 1.0, "closing report") is True
        assert job_store.finish(session, lease, "cancelled", "cancelled while running")
    job = _job(sessions, job_id)
    assert (job.status, job.progress, job.message) == ("cancelled", 0.4, "cancelled while running")


def test_concurrent_claimants_take_each_job_exactly_once(sessions: sessionmaker[Session]) -> None:
    # SKIP LOCKED on PostgreSQL, the conditional UPDATE on SQLite: four threads, 40 jobs, no job twice.
    job_ids = _queue(sessions, 40)
    claimed: list[int] = []
    lock = threading.Lock()

    def claimant(name: str) -> None:
        while True:
            with sessions() as session:
                lease = job_store.claim_next(session, name, lease_s=30.0)
            if lease is None:
                return
            with lock:
                claimed.append(lease.job_id)

    threads = [threading.Thread(target=claimant, args=(f"c{i}",)) for i in range(4)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join(timeout=60)
    assert sorted(claimed) == job_ids
    with sessions() as session:
        assert session.scalar(select(func.count()).select_from(JobAttempt)) == 40
        assert session.scalar(select(func.max(Job.attempts))) == 1
