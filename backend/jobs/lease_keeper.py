"""Keeps one job's lease while its worker solves, and stops the process the moment it cannot.

A thread renews the lease every quarter of its length. The worker holds the job only as long as
it can prove it: if a renewal is refused (a newer attempt holds the job) or none succeeds before
three quarters of the lease have passed since the last good one (the database is unreachable, or
the process was paused), the process leaves at once (``os._exit``). The expiry the server waits
for is a full lease after that renewal was sent, so a stale worker is gone before another
attempt can be claimed; the quarter left over absorbs clock and scheduling slack (decision #402).
"""

from __future__ import annotations

import logging
import os
import threading
import time
from types import TracebackType
from typing import NoReturn

from sqlalchemy.orm import Session, sessionmaker

from backend.jobs import job_store
from backend.jobs.job_store import Lease

log = logging.getLogger("worksite.worker")
# The exit code of a worker that lost its lease (EX_TEMPFAIL: it may be run again, by someone else).
EXIT_LEASE_LOST = 75
RENEWALS_PER_LEASE = 4
# The share of a lease after the last good renewal at which a worker that could not renew gives up.
GIVE_UP_SHARE = 0.75


class LeaseKeeper:
    """``with LeaseKeeper(...) as keeper:`` renews ``lease`` until :meth:`close` (or the block ends)."""

    def __init__(self, sessions: sessionmaker[Session], lease: Lease, lease_s: float) -> None:
        self._sessions, self._lease, self._lease_s = sessions, lease, lease_s
        self._closed = threading.Event()
        self._lock = threading.Lock()
        self._valid_until = time.monotonic() + GIVE_UP_SHARE * lease_s
        self._thread = threading.Thread(target=self._run, name=f"lease-job-{lease.job_id}", daemon=True)

    def __enter__(self) -> LeaseKeeper:
        self._thread.start()
        return self

    def __exit__(self, *_exc: type[BaseException] | BaseException | TracebackType | None) -> None:
        self.close()

    def close(self) -> None:
        """Stop renewing (the job's final write comes next, while the lease still has most of its length)."""
        with self._lock:  # waits for a renewal in flight, so its answer is not taken for a lost lease
            self._closed.set()
        self._thread.join(timeout=self._lease_s)

    def _run(self) -> None:
        interval_s = self._lease_s / RENEWALS_PER_LEASE
        while not self._closed.wait(min(interval_s, max(0.0, self._valid_until - time.monotonic()))):
            sent = time.monotonic()
            with self._lock:
                if self._closed.is_set():
                    return
                try:
                    with self._sessions() as session:
                        held = job_store.renew(session, self._lease, self._lease_s)
                except Exception:  # the database is unreachable: try again until the lease runs out
                    log.exception("job %s: renewing its lease failed", self._lease.job_id)
                    held = None
                if held is False:
                    self._lose("a newer attempt holds the job, or it is over")
                if held:
                    self._valid_until = sent + GIVE_UP_SHARE * self._lease_s
                elif time.monotonic() >= self._valid_until:
                    self._lose("its lease could not be renewed in time")

    def _lose(self, reason: str) -> None:
        with self._sessions() as session:
            lose_lease(session, self._lease, reason)


def lose_lease(session: Session, lease: Lease, reason: str) -> NoReturn:
    """The lease is gone: note it on the attempt if the database answers, and leave the process now."""
    log.error("job %s attempt %s: %s; this worker stops", lease.job_id, lease.token, reason)
    try:
        session.rollback()
        job_store.end_attempt(session, lease, f"lease lost: {reason}")
    except Exception:  # the attempt's record is a courtesy; stopping is what matters
        pass
    os._exit(EXIT_LEASE_LOST)
