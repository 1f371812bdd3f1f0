"""A worker process that stays warm between jobs: imported once, its built NLPs kept.

A process per job paid for importing the engine and rebuilding its NLP every time (5.7 s for the
reference cycle, against about 1.5 s of solving). A warm worker is spawned once, imports the
engine, builds the problems of the shipped scenarios (``WARM_UP_SCENARIOS``), and then takes one
job id at a time over a pipe, answering with the id when the job's row is final. Each problem it
builds stays memoized in the process, so a second job of the same machine, pile and material
re-solves a built problem.

The pool (:mod:`backend.jobs.local_pool`) treats a worker that dies as it treated a job process
that died: the job fails with the exit code, and a fresh worker takes the slot. A worker dies
with the process that started it (:mod:`backend.jobs.parent_watch`), busy or idle, so a killed
server leaves no orphan solving; its job's lease then runs out and the next server queues it again.
"""

from __future__ import annotations

import logging
import multiprocessing
import os
import signal
from multiprocessing.connection import Connection
from multiprocessing.process import BaseProcess
from pathlib import Path

from backend.jobs.group_lending import solve_lent_group
from backend.jobs.group_messages import GroupTask, SolveGroup
from backend.jobs.job_budget import PlanBudget
from backend.jobs.job_store import Lease
from backend.jobs.parent_watch import die_with_parent
from backend.jobs.worker import run_job

log = logging.getLogger("worksite.worker")
SCENARIO_DIR = Path(__file__).resolve().parents[2] / "scenarios"
# The shipped scenarios whose problems a worker builds before its first job (the demo's and the report's).
WARM_UP_SCENARIOS = ("cycle_reference.json", "transport_reference.json")


def warm_up() -> None:
    """Import the engine and build the shipped scenarios' problems; a failure here only costs speed."""
    from api_schemas.scenario import load_scenario_file
    from worksite_engine.api import build_problem

    for name in WARM_UP_SCENARIOS:
        try:
            build_problem(load_scenario_file(SCENARIO_DIR / name))
        except Exception:  # the jobs themselves will report any real problem
            log.exception("warming up on %s failed", name)


def serve_jobs(
    database_url: str,
    connection: Connection,
    warm: bool,
    parent_pid: int,
    lease_s: float,
    upload_dir: Path | None = None,
    plan_budget: PlanBudget | None = None,
) -> None:
    """Entry point of a warm worker process: run the leases the pool sends, until told to stop or orphaned."""
    # Ctrl-C in a terminal reaches the whole process group: the server stops its workers itself (a busy
    # one is terminated and its job recovered at the next start), so a worker ignores it instead of
    # printing a KeyboardInterrupt traceback from wherever it was.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    die_with_parent(parent_pid)
    if warm:
        warm_up()
    connection.send(None)  # ready
    while True:
        try:
            message = connection.recv()
        except EOFError:  # the pool is gone
            return
        if message is None:
            return
        if isinstance(message, SolveGroup):  # lent to another job's plan: one of its candidate groups
            connection.send(solve_lent_group(connection, message.task, os.getpid()))
            continue
        if not isinstance(message, Lease):  # a late word about a group this process is done with
            continue
        lease = message
        outcome = run_job(database_url, lease, lease_s, upload_dir, plan_budget=plan_budget, group_channel=connection)
        log.info("job %s attempt %s: %s", lease.job_id, lease.token, outcome)
        connection.send(lease.job_id)


class WarmWorker:
    """The pool's handle on one warm worker process."""

    def __init__(
        self,
        context: multiprocessing.context.SpawnContext,
        database_url: str,
        number: int,
        warm: bool,
        lease_s: float,
        upload_dir: Path | None = None,
        plan_budget: PlanBudget | None = None,
    ):
        self._connection, child = context.Pipe()
        self.process: BaseProcess = context.Process(
            target=serve_jobs,
            args=(database_url, child, warm, os.getpid(), lease_s, upload_dir, plan_budget),
            name=f"worksite-worker-{number}",
            daemon=True,
        )
        self.process.start()
        child.close()
        self.ready = False
        self.job_id: int | None = None
        self.lease: Lease | None = None
        self.task: GroupTask | None = None  # the candidate group it is lent out to solve
        self.messages: list[object] = []  # what it said about candidate groups, for the pool to route

    def poll(self) -> int | None:
        """Read what the worker said: the id of the job it finished, if any (its first message is 'ready');
        messages about candidate groups are kept in :attr:`messages`."""
        finished = None
        try:
            while self._connection.poll():
                message = self._connection.recv()
                if message is None:
                    self.ready = True
                elif isinstance(message, int):
                    if message == self.job_id:
                        finished, self.job_id, self.lease = message, None, None
                else:
                    self.messages.append(message)
        except (EOFError, OSError):  # it died: the pool sees that in is_alive()
            pass
        return finished

    def run(self, lease: Lease) -> None:
        self.job_id, self.lease = lease.job_id, lease
        self._connection.send(lease)

    def lend(self, task: GroupTask) -> None:
        self.task = task
        self.send(SolveGroup(task))

    def send(self, message: object) -> None:
        """Tell the worker something about candidate groups; one that died is noticed by is_alive()."""
        try:
            self._connection.send(message)
        except OSError:
            pass

    def is_alive(self) -> bool:
        return self.process.is_alive()

    def stop(self, wait_s: float = 5.0) -> None:
        """Stop the worker: an idle one is asked to leave, a busy one is terminated (its job stays ``running``
        in the database, for the next start's recovery)."""
        if self.is_alive() and self.job_id is None and self.task is None:
            try:
                self._connection.send(None)
            except OSError:
                pass
            self.process.join(timeout=wait_s)
        self.terminate()

    def terminate(self) -> None:
        if self.is_alive():
            self.process.terminate()
            self.process.join(timeout=5.0)
        self._connection.close()
