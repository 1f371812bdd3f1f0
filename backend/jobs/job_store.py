"""The job table's state changes, each one fenced so that two writers cannot both win.

``queued -> running -> succeeded / failed / cancelled``. A claim takes a *lease*: an owner, an
expiry, and a fencing token, which is the job's attempt number (it only ever increases). Every
later write of the job (renewal, progress, result, final status) is an UPDATE conditioned on the
job still being ``running`` under that token, so a worker whose lease was taken from it (it was
paused, cut off, or its server died and the job was queued again) has every write refused.
A running job whose lease has expired is queued again (or failed, past its attempt limit) by
:func:`requeue_expired`, never one whose holder is still renewing.

Times are the writers' wall clocks in UTC; on one machine that is one clock, across machines
they must be kept in step (NTP), well inside the lease length (decision #403).
"""

from __future__ import annotations

import os
import socket
from collections.abc import Callable
from dataclasses import dataclass
from datetime import UTC, datetime, timedelta

from sqlalchemy import ColumnElement, select, update
from sqlalchemy.orm import Session

from backend.orm import Job, JobAttempt, Result

RUNNING = "running"
QUEUED = "queued"


class LeaseLostError(RuntimeError):
    """The job's lease is no longer this worker's: a newer attempt holds it, or the job is over."""


@dataclass(frozen=True)
class Lease:
    """A claim of one job: the fencing token is the attempt number the claim made."""

    job_id: int
    token: int
    owner: str


def now() -> datetime:
    return datetime.now(UTC)


def process_owner(role: str) -> str:
    """An owner id naming this process on this machine (what a lease's holder is called)."""
    return f"{role}@{socket.gethostname()}:{os.getpid()}"


def _held(lease: Lease) -> ColumnElement[bool]:
    return (Job.id == lease.job_id) & (Job.status == RUNNING) & (Job.attempts == lease.token)


def _expired(at: datetime) -> ColumnElement[bool]:
    # A running row with no expiry was left by a version before leases (migration 0004): expired.
    return (Job.status == RUNNING) & (Job.lease_expires_at.is_(None) | (Job.lease_expires_at < at))


def claim_next(session: Session, owner: str, lease_s: float) -> Lease | None:
    """Take the oldest queued job under a new lease (None when nothing is queued).

    On PostgreSQL the row is chosen with ``SELECT … FOR UPDATE SKIP LOCKED``, so concurrent
    claimants pass over each other's rows instead of queueing on them. SQLite has one writer at
    a time, so a single conditional ``UPDATE … WHERE id = (oldest queued) AND status = 'queued'``
    is atomic there.
    """
    at = now()
    values = {
        "status": RUNNING,
        "attempts": Job.attempts + 1,
        "started_at": at,
        "progress": 0.0,
        "message": "starting",
        "lease_owner": owner,
        "lease_expires_at": at + timedelta(seconds=lease_s),
    }
    oldest = select(Job.id).where(Job.status == QUEUED).order_by(Job.id).limit(1)
    if session.get_bind().dialect.name == "postgresql":
        job_id = session.scalar(oldest.with_for_update(skip_locked=True))
        if job_id is None:
            session.rollback()
            return None
        condition = Job.id == job_id
    else:
        condition = (Job.id == oldest.scalar_subquery()) & (Job.status == QUEUED)
    claimed = session.execute(
        update(Job).where(condition).values(**values).returning(Job.id, Job.attempts),
        execution_options={"synchronize_session": False},
    ).first()
    if claimed is None:
        session.rollback()
        return None
    lease = Lease(int(claimed[0]), int(claimed[1]), owner)
    session.add(JobAttempt(job_id=lease.job_id, attempt=lease.token, claimed_by=owner, claimed_at=at))
    session.commit()
    return lease


def renew(session: Session, lease: Lease, lease_s: float) -> bool:
    """Extend the lease; False if it is no longer held (the holder must stop)."""
    changed = session.execute(
        update(Job).where(_held(lease)).values(lease_expires_at=now() + timedelta(seconds=lease_s)),
        execution_options={"synchronize_session": False},
    )
    session.commit()
    return bool(changed.rowcount == 1)  # type: ignore[attr-defined]


def start_attempt(session: Session, lease: Lease, lease_s: float, host: str, pid: int) -> bool:
    """Record which process solves this attempt and renew the lease; False (and nothing written) if
    the lease is gone or another process already started this attempt (a re-delivered task)."""
    renewed = session.execute(
        update(Job)
        .where(_held(lease))
        .values(lease_expires_at=now() + timedelta(seconds=lease_s), lease_owner=f"worker@{host}:{pid}"),
        execution_options={"synchronize_session": False},
    )
    started = session.execute(
        update(JobAttempt)
        .where(JobAttempt.job_id == lease.job_id, JobAttempt.attempt == lease.token, JobAttempt.solver_pid.is_(None))
        .values(solver_host=host, solver_pid=pid, started_at=now()),
        execution_options={"synchronize_session": False},
    )
    if renewed.rowcount != 1 or started.rowcount != 1:  # type: ignore[attr-defined]
        session.rollback()
        return False
    session.commit()
    return True


def end_attempt(session: Session, lease: Lease, outcome: str) -> None:
    """Say how this attempt ended (once; later calls keep the first outcome)."""
    session.execute(
        update(JobAttempt)
        .where(JobAttempt.job_id == lease.job_id, JobAttempt.attempt == lease.token, JobAttempt.ended_at.is_(None))
        .values(ended_at=now(), outcome=outcome[:2000]),
        execution_options={"synchronize_session": False},
    )
    session.commit()


def record_progress(session: Session, lease: Lease, fraction: float, message: str) -> bool:
    """Write progress; return True if a cancellation was asked for (the worker should stop).

    A job asked to stop keeps the progress it had reached: the engine's closing report (1.0) is
    not written over it, as 1.0 means a verified solution. Raises :class:`LeaseLostError` when the
    lease is no longer held.
    """
    session.execute(
        update(Job)
        .where(_held(lease), Job.cancel_requested == 0)
        .values(progress=max(0.0, min(fraction, 1.0)), message=message[:2000]),
        execution_options={"synchronize_session": False},
    )
    session.commit()
    state = session.execute(select(Job.cancel_requested).where(_held(lease))).first()
    session.commit()
    if state is None:
        raise LeaseLostError(f"job {lease.job_id}: attempt {lease.token} no longer holds the job")
    return bool(state[0])


def finish(
    session: Session,
    lease: Lease,
    status: str,
    message: str,
    result: Result | None = None,
    on_win: Callable[[], None] | None = None,
) -> bool:
    """Leave ``running`` for a final status, with the result (and ``on_win``'s writes) in the same
    transaction; False, and nothing written, if the lease is no longer held."""
    values: dict[str, object] = {
        "status": status,
        "message": message[:2000],
        "finished_at": now(),
        "lease_owner": None,
        "lease_expires_at": None,
    }
    if status == "succeeded":
        values["progress"] = 1.0
    changed = session.execute(
        update(Job).where(_held(lease)).values(**values), execution_options={"synchronize_session": False}
    )
    won = bool(changed.rowcount == 1)  # type: ignore[attr-defined]
    if won:
        if result is not None:
            result.attempt = lease.token
            session.add(result)
        if on_win is not None:
            on_win()
        session.execute(
            update(JobAttempt)
            .where(JobAttempt.job_id == lease.job_id, JobAttempt.attempt == lease.token, JobAttempt.ended_at.is_(None))
            .values(ended_at=now(), outcome=status),
            execution_options={"synchronize_session": False},
        )
        session.commit()
    else:
        session.rollback()
    return won


def release(session: Session, lease: Lease, reason: str) -> bool:
    """Give the lease up at once (its process was stopped): the job is re-queued without waiting for
    the lease to run out. False if the lease was not held."""
    changed = session.execute(
        update(Job).where(_held(lease)).values(lease_expires_at=now()),
        execution_options={"synchronize_session": False},
    )
    session.commit()
    end_attempt(session, lease, reason)
    return bool(changed.rowcount == 1)  # type: ignore[attr-defined]


def cancel_queued(session: Session, job_id: int) -> bool:
    changed = session.execute(
        update(Job)
        .where(Job.id == job_id, Job.status == QUEUED)
        .values(status="cancelled", message="cancelled before it started", finished_at=now())
    )
    session.commit()
    return bool(changed.rowcount == 1)  # type: ignore[attr-defined]


def request_cancel(session: Session, job_id: int) -> None:
    session.execute(update(Job).where(Job.id == job_id, Job.status == RUNNING).values(cancel_requested=1))
    session.commit()


def cancel_requested(session: Session, job_ids: list[int]) -> list[int]:
    return [int(i) for i in session.scalars(select(Job.id).where(Job.id.in_(job_ids), Job.cancel_requested == 1))]


def requeue_expired(session: Session, max_attempts: int) -> list[tuple[int, str]]:
    """Running jobs whose lease has expired (their process is gone): queue them again, or fail them
    with the reason past ``max_attempts``; a job asked to stop becomes ``cancelled``. Jobs whose
    holder still renews are left alone."""
    at = now()
    changes: list[tuple[int, str]] = []
    expired = session.execute(select(Job.id, Job.attempts, Job.cancel_requested).where(_expired(at))).all()
    for job_id, attempts, cancel in expired:
        values: dict[str, object] = {"lease_owner": None, "lease_expires_at": None}
        if cancel:
            values.update(status="cancelled", finished_at=at, message="cancelled (its worker stopped before it could)")
        elif attempts < max_attempts:
            values.update(
                status=QUEUED,
                progress=0.0,
                message=f"the process running this job stopped; queued again "
                f"(attempt {attempts + 1} of {max_attempts})",
            )
        else:
            values.update(
                status="failed",
                finished_at=at,
                message=f"the process running this job stopped, {attempts} times; it was not retried again. "
                "Submit it again if it is still wanted.",
            )
        changed = session.execute(
            update(Job).where(Job.id == job_id, Job.attempts == attempts, _expired(at)).values(**values),
            execution_options={"synchronize_session": False},
        )
        if changed.rowcount == 1:  # type: ignore[attr-defined]
            session.execute(
                update(JobAttempt)
                .where(JobAttempt.job_id == job_id, JobAttempt.attempt == attempts, JobAttempt.ended_at.is_(None))
                .values(ended_at=at, outcome="lease expired"),
                execution_options={"synchronize_session": False},
            )
            changes.append((int(job_id), str(values["status"])))
    session.commit()
    return changes
