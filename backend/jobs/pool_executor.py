"""The executor a plan job gets in a local warm worker: its candidate groups on the pool's idle workers too.

``map(solve_group, groups)`` (the engine's call, :func:`~worksite_engine.scheduling.cycle_costs.solve_cycle_costs`)
solves the first group here, offers the rest to the pool (:mod:`backend.jobs.group_lending`) and
yields each group's results as it finishes, here or on a lent worker (not in group order: the
engine keys results by content). Between groups, and at each IPOPT iteration of a group solved
here, it asks the job whether to stop; a stop abandons the groups lent out and raises
:class:`~worksite_engine.scheduling.shift_plan.PlanCancelledError`, as an in-process plan does.

A pipe has one reader: while ``map`` runs, a thread here drains the pool's messages into a queue, so
the pool's dispatcher never waits on a pipe this process is too busy solving to read.
"""

from __future__ import annotations

import logging
import os
import queue
import threading
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import Executor, Future
from multiprocessing.connection import Connection
from typing import Any

from backend.jobs.group_messages import (
    GroupAssigned,
    GroupDone,
    GroupsClosed,
    GroupsClosedAck,
    GroupsOffered,
    GroupTask,
    TakeGroup,
)
from worksite_engine.scheduling.shift_plan import PlanCancelledError

log = logging.getLogger("worksite.worker")
# How often the job's process, waiting on lent groups, asks whether the job should stop (a database
# read at most every PROGRESS_WRITE_INTERVAL_S): a cancellation then abandons them within about this.
WAIT_S = 0.1
# How long closing waits for the pool's acknowledgement (its dispatcher answers within a poll
# interval); past it the job goes on, and a late answer is ignored by the worker's loop.
CLOSE_WAIT_S = 10.0


class CandidateGroupError(RuntimeError):
    """A candidate group could not be solved on the pool (its processes died, or the solve raised)."""


class PoolGone:
    """The pool's end of the pipe closed (the server is stopping); the queue's last word."""


class PoolGroupExecutor(Executor):
    def __init__(self, channel: Connection, job_id: int, should_stop: Callable[[], bool]) -> None:
        self._channel, self._job_id, self._should_stop = channel, job_id, should_stop
        self._open: list[Iterator[list[dict[str, Any]]]] = []

    def submit(self, fn: Callable[..., Any], /, *args: Any, **kwargs: Any) -> Future[Any]:
        """Run one call here, now (the parallelism is in :meth:`map`)."""
        future: Future[Any] = Future()
        try:
            future.set_result(fn(*args, **kwargs))
        except Exception as exc:
            future.set_exception(exc)
        return future

    def map(
        self, fn: Callable[..., Any], *iterables: Iterable[Any], timeout: float | None = None, chunksize: int = 1
    ) -> Iterator[Any]:
        (groups,) = iterables
        tasks = [GroupTask(self._job_id, number, fn, list(group)) for number, group in enumerate(groups)]
        solving = self._solve(tasks)
        self._open.append(solving)
        return solving

    def shutdown(self, wait: bool = True, *, cancel_futures: bool = False) -> None:
        """Abandon the groups of a ``map`` its caller left unfinished (it raised, or stopped reading)."""
        for solving in self._open:
            solving.close()  # type: ignore[attr-defined]
        self._open.clear()

    def _solve(self, tasks: list[GroupTask]) -> Iterator[list[dict[str, Any]]]:
        if len(tasks) <= 1:  # nothing to share: solved here, as without an executor
            for task in tasks:
                yield task.solver(task.group, self._should_stop)
            return
        inbox: queue.Queue[object] = queue.Queue()
        stop_reading = threading.Event()
        reader = threading.Thread(
            target=_read, args=(self._channel, inbox, stop_reading), name="plan-group-reader", daemon=True
        )
        reader.start()
        solved_by: dict[int, int] = {}
        outstanding = {task.number for task in tasks}
        try:
            self._channel.send(GroupsOffered(self._job_id, tuple(tasks[1:])))
            here: GroupTask | None = tasks[0]
            while outstanding:
                if here is not None:
                    results = here.solver(here.group, self._should_stop)
                    solved_by[here.number] = os.getpid()
                    outstanding.discard(here.number)
                    here = None
                    yield results
                    if outstanding:
                        self._channel.send(TakeGroup(self._job_id))
                    continue
                if self._should_stop():
                    raise PlanCancelledError("stopped while the pool's workers were solving candidate groups")
                try:
                    message = inbox.get(timeout=WAIT_S)
                except queue.Empty:
                    continue
                if isinstance(message, PoolGone):
                    raise CandidateGroupError("the job's pool closed while its candidate groups were solving")
                if isinstance(message, GroupAssigned):
                    here = message.task
                elif isinstance(message, GroupDone) and message.number in outstanding:
                    if message.error is not None:
                        raise CandidateGroupError(message.error)
                    if message.results is not None:
                        solved_by[message.number] = message.pid
                        outstanding.discard(message.number)
                        yield message.results
        finally:
            self._close(inbox, stop_reading, reader, solved_by)

    def _close(
        self,
        inbox: queue.Queue[object],
        stop_reading: threading.Event,
        reader: threading.Thread,
        solved_by: dict[int, int],
    ) -> None:
        try:
            self._channel.send(GroupsClosed(self._job_id, solved_by))
            while True:
                message = inbox.get(timeout=CLOSE_WAIT_S)
                if isinstance(message, (GroupsClosedAck, PoolGone)):
                    break
        except (queue.Empty, OSError):
            log.warning("job %s: the pool did not acknowledge the end of its candidate groups", self._job_id)
        stop_reading.set()
        reader.join(timeout=5.0)


def _read(channel: Connection, inbox: queue.Queue[object], stop: threading.Event) -> None:
    while not stop.is_set():
        try:
            if not channel.poll(WAIT_S):
                continue
            message = channel.recv()
        except (EOFError, OSError):
            inbox.put(PoolGone())
            return
        inbox.put(message)
        if isinstance(message, GroupsClosedAck):
            return
