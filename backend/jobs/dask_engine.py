"""Jobs on a Dask distributed cluster: the second engine behind :class:`~backend.jobs.runner.JobRunner`.

Chosen by ``WORKSITE_JOB_ENGINE=dask`` with ``WORKSITE_DASK_SCHEDULER=tcp://host:8786``. A
dispatcher thread claims queued jobs under the same leases as the local pool, only as many as the
cluster has idle worker threads (a lease is renewed only once its task runs), and submits each as
a future. The task (:func:`run_on_dask_worker`) records its worker's pid, renews the lease,
writes progress and its result to the database itself, all fenced by the token, and fans a plan's
candidate solves out over the cluster with ``client.map`` from inside the task.

A worker lost mid-job: the scheduler may hand the task to another worker, which finds the attempt
already started and does not run it; the runner then gives the lease up, and the job is queued
again within its attempt limit or failed with the reason. Cancellation is asked for in the database
and honoured by the task at its next IPOPT iteration. When the server stops, running tasks carry
on (they renew their own leases), and a restarted server leaves them to finish.
"""

from __future__ import annotations

import logging
import os
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import Executor
from concurrent.futures import Future as ConcurrentFuture
from pathlib import Path
from typing import Any

from distributed import Client, Future, WorkerPlugin, as_completed, worker_client
from sqlalchemy.orm import Session, sessionmaker

from backend.jobs import job_store
from backend.jobs.dispatch_loop import DispatchLoop
from backend.jobs.job_budget import PlanBudget
from backend.jobs.job_store import Lease
from backend.settings import Settings

log = logging.getLogger("worksite.jobs")
# Job tasks go ahead of the candidate solves plans fan out, so a claimed job starts within its lease.
JOB_TASK_PRIORITY = 10
# How long the service waits at start for the scheduler (a compose stack starts them together).
SCHEDULER_TIMEOUT_S = 30.0


class DaskSchedulerUnreachableError(RuntimeError):
    """The service cannot start its Dask engine: the scheduler named in the settings does not answer."""


class SingleThreadedBlas(WorkerPlugin):
    """Each Dask worker thread is one solve: BLAS/OpenMP threads inside it would only fight over the cores.

    Dask's nanny already starts workers with ``OMP_NUM_THREADS=1``; this also covers workers started
    without a nanny, and libraries loaded before the variable was read (threadpoolctl).
    """

    name = "worksite-single-threaded-blas"

    def setup(self, worker: Any) -> None:
        from threadpoolctl import threadpool_limits

        os.environ["OMP_NUM_THREADS"] = "1"
        self.limits = threadpool_limits(limits=1)


class DaskMapExecutor(Executor):
    """A :class:`concurrent.futures.Executor` over a Dask client whose ``map`` is ``client.map``,
    yielding each result as it finishes (not in submission order: the caller keys results by content)."""

    def __init__(self, client: Client) -> None:
        self._client = client

    def submit(self, fn: Callable[..., Any], /, *args: Any, **kwargs: Any) -> ConcurrentFuture[Any]:
        return self._client.get_executor(pure=False).submit(fn, *args, **kwargs)

    def map(
        self, fn: Callable[..., Any], *iterables: Iterable[Any], timeout: float | None = None, chunksize: int = 1
    ) -> Iterator[Any]:
        futures = self._client.map(fn, *(list(items) for items in iterables), pure=False)
        for future in as_completed(futures):
            yield future.result()


def run_on_dask_worker(
    database_url: str, lease: Lease, lease_s: float, upload_dir: str, plan_budget: PlanBudget | None = None
) -> str:
    """The task: one attempt at a job on a Dask worker, its plan's candidate solves fanned out on the cluster.

    Its plan's memory is not watched here (``plan_budget.memory_mb`` is None): the worker's threads share
    one process, and the Dask worker's own ``--memory-limit`` guards it.
    """
    from backend.jobs.worker import is_plan_job, run_job  # imported in the worker, not shipped with the task

    if not is_plan_job(database_url, lease.job_id):  # one solve: it keeps its worker thread
        return run_job(database_url, lease, lease_s, Path(upload_dir))
    # A plan secedes from the worker's threads while it waits, so its fanned-out solves may use this one.
    with worker_client(separate_thread=True) as client:
        return run_job(database_url, lease, lease_s, Path(upload_dir), DaskMapExecutor(client), plan_budget)


class DaskRunner(DispatchLoop):
    def __init__(self, settings: Settings, sessions: sessionmaker[Session]) -> None:
        super().__init__(sessions, settings.job_poll_interval_s, settings.job_max_attempts, "worksite-dask-dispatcher")
        self._settings = settings
        self._owner = job_store.process_owner("dask-runner")
        self._client: Client | None = None
        self._futures: dict[int, tuple[Lease, Future]] = {}

    # -- JobRunner ----------------------------------------------------------
    def start(self) -> None:
        try:
            self._client = Client(
                self._settings.dask_scheduler, set_as_default=False, timeout=f"{SCHEDULER_TIMEOUT_S}s"
            )
        except (OSError, TimeoutError) as exc:
            raise DaskSchedulerUnreachableError(
                f"the Dask scheduler at {self._settings.dask_scheduler} did not answer within "
                f"{SCHEDULER_TIMEOUT_S:.0f} s ({exc}); "
                "start it, or correct WORKSITE_DASK_SCHEDULER"
            ) from exc
        self._client.register_plugin(SingleThreadedBlas())
        self._start_loop()

    def stop(self) -> None:
        """Stop claiming; tasks already running finish on the cluster under their own leases."""
        self._stop_loop()
        if self._client is not None:
            self._client.close(timeout=10)

    # -- dispatcher ---------------------------------------------------------
    def _step(self) -> None:
        self._reap()
        self._launch()

    def _idle_threads(self) -> int:
        """Worker threads with nothing to run, less the tasks this runner submitted that have not started."""
        assert self._client is not None
        processing = self._client.processing()
        busy = {key for keys in processing.values() for key in keys}
        pending = sum(1 for _lease, future in self._futures.values() if future.key not in busy)
        return sum(self._client.nthreads().values()) - len(busy) - pending

    def _launch(self) -> None:
        assert self._client is not None
        for _ in range(max(0, self._idle_threads())):
            if self._stopping.is_set():
                return
            with self._sessions() as session:
                lease = job_store.claim_next(session, self._owner, self._settings.job_lease_s)
            if lease is None:
                return
            future = self._client.submit(
                run_on_dask_worker,
                self._settings.sqlalchemy_url,
                lease,
                self._settings.job_lease_s,
                str(self._settings.upload_dir),
                PlanBudget.from_settings(self._settings, watch_memory=False),
                key=f"worksite-job-{lease.job_id}-attempt-{lease.token}",
                pure=False,
                priority=JOB_TASK_PRIORITY,
            )
            self._futures[lease.job_id] = (lease, future)
            log.info("job %s attempt %s submitted to Dask as %s", lease.job_id, lease.token, future.key)

    def _reap(self) -> None:
        """A finished task whose job is still running under its lease did not run it (the worker was lost
        and the task delivered again, or it erred): give the lease up, so the job is retried or failed."""
        for job_id, (lease, future) in list(self._futures.items()):
            if not future.done():
                continue
            del self._futures[job_id]
            outcome = future.result() if future.status == "finished" else f"the Dask task failed: {future.exception()}"
            log.info("job %s attempt %s on Dask: %s", job_id, lease.token, outcome)
            with self._sessions() as session:
                if job_store.release(session, lease, f"the Dask task ended without finishing the job ({outcome})"):
                    self._requeue_soon()  # at once rather than at the next interval
