"""The dispatcher thread both job engines run: wake on a new job or a poll, step, re-queue expired leases.

A step (the engine's own) notices finished and dead work and claims queued jobs. Every
``REQUEUE_INTERVAL_S`` the loop also queues again the running jobs whose lease ran out (a server
killed before this one, a lost ``worksite worker`` or Dask worker), or fails them past the limit.
"""

from __future__ import annotations

import logging
import threading
import time

from sqlalchemy.orm import Session, sessionmaker

from backend.jobs import job_store

log = logging.getLogger("worksite.jobs")
# How often the dispatcher looks for running jobs whose lease ran out (a lease is tens of seconds).
REQUEUE_INTERVAL_S = 1.0


def cancel_in_database(sessions: sessionmaker[Session], job_id: int) -> None:
    """Cancel a queued job at once, or flag a running one for its runner to stop."""
    with sessions() as session:
        if not job_store.cancel_queued(session, job_id):
            job_store.request_cancel(session, job_id)


class DispatchLoop:
    def __init__(self, sessions: sessionmaker[Session], poll_interval_s: float, max_attempts: int, name: str) -> None:
        self._sessions = sessions
        self._poll_s, self._max_attempts, self._name = poll_interval_s, max_attempts, name
        self._wake = threading.Event()
        self._stopping = threading.Event()
        self._thread: threading.Thread | None = None
        self._next_requeue = 0.0

    def _step(self) -> None:
        raise NotImplementedError

    def _start_loop(self) -> None:
        self._thread = threading.Thread(target=self._dispatch, name=self._name, daemon=True)
        self._thread.start()

    def _stop_loop(self) -> None:
        self._stopping.set()
        self._wake.set()
        if self._thread is not None:
            self._thread.join(timeout=10.0)

    def notify(self) -> None:
        self._wake.set()

    def cancel(self, job_id: int) -> None:
        cancel_in_database(self._sessions, job_id)
        self._wake.set()

    def _requeue_soon(self) -> None:
        self._next_requeue = 0.0
        self._wake.set()

    def _dispatch(self) -> None:
        while not self._stopping.is_set():
            try:
                self._step()
                self._requeue_expired()
            except Exception:  # a database (or scheduler) hiccup must not kill the dispatcher
                log.exception("%s: a step failed; retrying", self._name)
            self._wake.wait(self._poll_s)
            self._wake.clear()

    def _requeue_expired(self) -> None:
        if time.monotonic() < self._next_requeue:
            return
        self._next_requeue = time.monotonic() + REQUEUE_INTERVAL_S
        with self._sessions() as session:
            for job_id, status in job_store.requeue_expired(session, self._max_attempts):
                log.warning("job %s: its lease expired; now %s", job_id, status)
