"""A worker process that stays warm between jobs: imported once, its built NLPs kept.

A process per job paid for importing the engine and rebuilding its NLP every time (5.7 s for the
reference cycle, against about 1.5 s of solving). A warm worker is spawned once, imports the
engine, builds the problems of the shipped scenarios (``WARM_UP_SCENARIOS``), and then takes one
job id at a time over a pipe, answering with the id when the job's row is final. Each problem it
builds stays memoized in the process, so a second job of the same machine, pile and material
re-solves a built problem.

The pool (:mod:`backend.jobs.local_pool`) treats a worker that dies as it treated a job process
that died: the job fails with the exit code, and a fresh worker takes the slot. A worker whose
pipe to the pool closes (the server is gone) stops at its next read.
"""

from __future__ import annotations

import logging
import multiprocessing
from multiprocessing.connection import Connection
from multiprocessing.process import BaseProcess
from pathlib import Path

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


def serve_jobs(database_url: str, connection: Connection, warm: bool, upload_dir: Path | None = None) -> None:
    """Entry point of a warm worker process: run the jobs the pool sends, until told to stop or orphaned."""
    if warm:
        warm_up()
    connection.send(None)  # ready
    while True:
        try:
            job_id = connection.recv()
        except EOFError:  # the pool is gone
            return
        if job_id is None:
            return
        run_job(database_url, job_id, upload_dir)
        connection.send(job_id)


class WarmWorker:
    """The pool's handle on one warm worker process."""

    def __init__(
        self,
        context: multiprocessing.context.SpawnContext,
        database_url: str,
        number: int,
        warm: bool,
        upload_dir: Path | None = None,
    ):
        self._connection, child = context.Pipe()
        self.process: BaseProcess = context.Process(
            target=serve_jobs,
            args=(database_url, child, warm, upload_dir),
            name=f"worksite-worker-{number}",
            daemon=True,
        )
        self.process.start()
        child.close()
        self.ready = False
        self.job_id: int | None = None

    def poll(self) -> int | None:
        """Read what the worker said: the id of the job it finished, if any (its first message is 'ready')."""
        finished = None
        try:
            while self._connection.poll():
                message = self._connection.recv()
                if message is None:
                    self.ready = True
                elif message == self.job_id:
                    finished, self.job_id = message, None
        except (EOFError, OSError):  # it died: the pool sees that in is_alive()
            pass
        return finished

    def run(self, job_id: int) -> None:
        self.job_id = job_id
        self._connection.send(job_id)

    def is_alive(self) -> bool:
        return self.process.is_alive()

    def stop(self, wait_s: float = 5.0) -> None:
        """Stop the worker: an idle one is asked to leave, a busy one is terminated (its job stays ``running``
        in the database, for the next start's recovery)."""
        if self.is_alive() and self.job_id is None:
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
