"""The body of one job, run in its own worker process: scenario in, result row out.

Progress goes to the job row as the engine reports it (throttled), and each write reads back
whether a cancellation was asked for; the engine then stops IPOPT at its next iteration. Every
write is fenced by the attempt's lease (:mod:`backend.jobs.job_store`), which a
:class:`~backend.jobs.lease_keeper.LeaseKeeper` renews while the job runs.
"""

from __future__ import annotations

import gzip
import json
import logging
import os
import socket
import time
from collections.abc import Callable
from concurrent.futures import Executor
from contextlib import ExitStack
from dataclasses import dataclass
from multiprocessing.connection import Connection
from pathlib import Path

from sqlalchemy import select
from sqlalchemy.orm import Session, sessionmaker

from api_schemas.solution import TransportSolution
from backend.database import worker_engine
from backend.jobs import job_store
from backend.jobs.job_budget import JobBudget, PlanBudget
from backend.jobs.job_store import Lease, LeaseLostError
from backend.jobs.lease_keeper import LeaseKeeper, lose_lease
from backend.jobs.pool_executor import CandidateGroupError, PoolGroupExecutor
from backend.orm import Job, JobAttempt, Plan, Result, Scenario, Site, SiteFile
from worksite_engine import api
from worksite_engine.errors import SolverTimeoutError, WorksiteInputError
from worksite_engine.scheduling.shift_plan import PlanCancelledError
from worksite_engine.trajectory_files import rounded_columns

log = logging.getLogger("worksite.worker")
# Progress rows are written at most this often (IPOPT iterates every few milliseconds).
PROGRESS_WRITE_INTERVAL_S = 0.1


def result_row(job_id: int, solution: TransportSolution) -> Result:
    summary = solution.model_dump(mode="json", exclude={"trajectory"})
    trajectory_json = gzipped = None
    points = 0
    if solution.trajectory is not None:
        points = len(solution.trajectory["t_s"])
        document = {"job_id": job_id, "point_count": points, "columns": rounded_columns(solution.trajectory)}
        trajectory_json = json.dumps(document, separators=(",", ":"), allow_nan=False).encode("utf-8")
        gzipped = gzip.compress(trajectory_json, compresslevel=6)
    return Result(
        job_id=job_id,
        status=solution.status,
        summary=summary,
        trajectory_json=trajectory_json,
        trajectory_json_gzip=gzipped,
        point_count=points,
    )


class ProgressWriter:
    """The engine's progress listener for one job: writes to its row (throttled) and hears cancellation.

    A write refused because the lease is gone stops the process: another attempt owns the job. With
    a ``budget``, every report also asks it, and a job over its budget is told to stop
    (``over_budget`` then says why).
    """

    def __init__(self, session: Session, lease: Lease, budget: JobBudget | None = None) -> None:
        self._session, self._lease, self._budget = session, lease, budget
        self._last_write = 0.0
        self._last: tuple[float, str] = (0.0, "")
        self.cancelled = False
        self.over_budget: str | None = None

    def __call__(self, fraction: float, message: str) -> bool:
        self._last = (fraction, message)
        if self._budget is not None and self.over_budget is None:
            self.over_budget = self._budget.exceeded()
        if self.over_budget is not None:
            return True
        now = time.monotonic()
        if not self.cancelled and (now - self._last_write >= PROGRESS_WRITE_INTERVAL_S or fraction >= 1.0):
            self._last_write = now
            try:
                self.cancelled = job_store.record_progress(self._session, self._lease, fraction, message)
            except LeaseLostError as exc:
                lose_lease(self._session, self._lease, str(exc))
        return self.cancelled

    def stop_requested(self) -> bool:
        """Whether the job should stop, asked between reports: the last report, repeated (throttled alike)."""
        return self(*self._last)


@dataclass
class Attempt:
    """One attempt at a job in this process: its session, its lease and the keeper renewing it."""

    session: Session
    lease: Lease
    keeper: LeaseKeeper
    upload_dir: Path | None = None
    # Where a plan's candidate solves run (a Dask client's executor); None: in this process.
    executor: Executor | None = None
    # A plan job's budgets (the settings'); None: the defaults of Settings().
    plan_budget: PlanBudget | None = None
    # A local warm worker's pipe to its pool, over which a plan lends its candidate groups to the pool's
    # idle workers (backend.jobs.group_lending); None: not in a local pool.
    group_channel: Connection | None = None

    def finish(
        self, status: str, message: str, result: Result | None = None, on_win: Callable[[], None] | None = None
    ) -> bool:
        self.keeper.close()  # stop renewing first, so the final write is not mistaken for a lost lease
        return job_store.finish(self.session, self.lease, status, message, result, on_win)


def execute(attempt: Attempt) -> None:
    session, job_id = attempt.session, attempt.lease.job_id
    job = session.get(Job, job_id)
    if job is not None and job.plan_id is not None:
        execute_plan(attempt, job)
        return
    scenario_row = session.get(Scenario, job.scenario_id) if job is not None else None
    if job is None or scenario_row is None:
        attempt.finish("failed", "the scenario was deleted before it ran")
        return
    progress = ProgressWriter(session, attempt.lease)
    try:
        scenario = api.validate_scenario(scenario_row.document)
        solution = api.optimize(scenario, progress=progress)
    except WorksiteInputError as exc:
        attempt.finish("failed", f"the scenario cannot be planned: {exc}")
        return
    if progress.cancelled:
        attempt.finish("cancelled", "cancelled while running")
        return
    result = result_row(job_id, solution)
    if solution.status == "optimal":
        message = f"optimal: {solution.cycle_time_s:.2f} s, {solution.fuel_g:.1f} g of fuel"
        attempt.finish("succeeded", message, result)
    else:
        attempt.finish("failed", f"no plan: {solution.message}", result)


def run_job(
    database_url: str,
    lease: Lease,
    lease_s: float,
    upload_dir: Path | None = None,
    executor: Executor | None = None,
    plan_budget: PlanBudget | None = None,
    group_channel: Connection | None = None,
) -> str:
    """Run one attempt at a job in this process; returns how the attempt ended (for the runner's log).

    The attempt first records this process as its solver; a lease already gone, or an attempt
    another process started (a task delivered twice), is not run at all.
    """
    engine = worker_engine(database_url)
    sessions = sessionmaker(engine, expire_on_commit=False)
    try:
        with sessions() as session:
            if not job_store.start_attempt(session, lease, lease_s, socket.gethostname(), os.getpid()):
                return "not run: the lease is no longer held, or another process started this attempt"
        with sessions() as session, LeaseKeeper(sessions, lease, lease_s) as keeper:
            attempt = Attempt(session, lease, keeper, upload_dir, executor, plan_budget, group_channel)
            try:
                execute(attempt)
            except Exception as exc:  # the job fails with the reason; the process carries on
                log.exception("job %s failed", lease.job_id)
                session.rollback()
                attempt.finish("failed", f"internal error while running the job: {exc}")
        with sessions() as session:
            outcome = session.scalar(
                select(JobAttempt.outcome).where(JobAttempt.job_id == lease.job_id, JobAttempt.attempt == lease.token)
            )
            if outcome is None:  # every final write was refused (the lease went): say so
                job_store.end_attempt(session, lease, "ended without a final write")
        return str(outcome or "ended without a final write")
    finally:
        engine.dispose()


def is_plan_job(database_url: str, job_id: int) -> bool:
    engine = worker_engine(database_url)
    try:
        with Session(engine) as session:
            return session.scalar(select(Job.plan_id).where(Job.id == job_id)) is not None
    finally:
        engine.dispose()


def execute_plan(attempt: Attempt, job: Job) -> None:
    """A plan job: the site's files as they were when it was asked, every candidate solved or found stored."""
    from api_schemas.plan_request import PlanRequest
    from backend.cycle_cost_store import DatabaseCycleCostStore
    from backend.settings import Settings
    from backend.site_surfaces import load_inputs

    session = attempt.session
    plan = session.get(Plan, job.plan_id)
    site = session.get(Site, job.site_id)
    if plan is None or site is None:
        attempt.finish("failed", "the plan was deleted before it ran")
        return
    upload_dir = attempt.upload_dir or Settings().upload_dir
    terrain_row, design_row = session.get(SiteFile, plan.terrain_file_id), session.get(SiteFile, plan.design_file_id)
    material_row = session.get(SiteFile, plan.material_file_id) if plan.material_file_id is not None else None
    if terrain_row is None or design_row is None:
        attempt.finish("failed", "the plan's terrain or design file was deleted before it ran")
        return
    inputs = load_inputs(upload_dir, site, terrain_row, design_row, material_row)
    store = DatabaseCycleCostStore(sessionmaker(bind=session.get_bind(), expire_on_commit=False))
    job_budget = JobBudget(attempt.plan_budget or PlanBudget.from_settings(Settings()))
    progress = ProgressWriter(session, attempt.lease, job_budget)
    try:
        with job_budget, ExitStack() as stack:
            executor = attempt.executor
            if executor is None and attempt.group_channel is not None:
                # Left unfinished (a stop, an error), its lent groups are abandoned before the job's row is final.
                executor = stack.enter_context(
                    PoolGroupExecutor(attempt.group_channel, attempt.lease.job_id, progress.stop_requested)
                )
            document = api.plan(
                PlanRequest.model_validate(plan.request),
                inputs.terrain,
                inputs.design,
                inputs.materials,
                store,
                executor=executor,
                progress=progress,
                solve_safety_s=job_budget.budget.solve_safety_s,
            )
    except CandidateGroupError as exc:  # this run's failure (a process died under it), not the request's
        attempt.finish("failed", f"the plan's candidate solves failed: {exc}")
        return
    except PlanCancelledError:
        if progress.over_budget is not None:  # this run's failure, not the request's (nothing of it is kept)
            attempt.finish("failed", progress.over_budget)
        else:
            attempt.finish("cancelled", "cancelled while running")
        return
    except SolverTimeoutError as exc:  # this run's failure, not the request's (nothing of it is stored)
        attempt.finish("failed", f"the optimizer failed: {exc}")
        return
    except WorksiteInputError as exc:
        attempt.finish("failed", f"the plan cannot be made: {exc}")
        return

    def keep_document() -> None:  # only the attempt that still holds the job writes its plan
        plan.document = document.model_dump(mode="json")

    final = "failed" if document.status == "failed" else "succeeded"  # infeasible is a result, not a failure
    attempt.finish(final, f"{document.status}: {document.message}", on_win=keep_document)
