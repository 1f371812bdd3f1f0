"""The body of one job, run in its own worker process: scenario in, result row out.

Progress goes to the job row as the engine reports it (throttled), and each write reads back
whether a cancellation was asked for; the engine then stops IPOPT at its next iteration.
"""

from __future__ import annotations

import gzip
import json
import logging
import time
from pathlib import Path

from sqlalchemy import create_engine
from sqlalchemy.orm import Session, sessionmaker
from sqlalchemy.pool import NullPool

from api_schemas.solution import TransportSolution
from backend.jobs import job_store
from backend.orm import Job, Plan, Result, Scenario, Site, SiteFile
from worksite_engine import api
from worksite_engine.errors import WorksiteInputError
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
    """The engine's progress listener for one job: writes to its row (throttled) and hears cancellation."""

    def __init__(self, session: Session, job_id: int) -> None:
        self._session, self._job_id = session, job_id
        self._last_write = 0.0
        self.cancelled = False

    def __call__(self, fraction: float, message: str) -> bool:
        now = time.monotonic()
        if now - self._last_write >= PROGRESS_WRITE_INTERVAL_S or fraction >= 1.0:
            self._last_write = now
            self.cancelled = job_store.record_progress(self._session, self._job_id, fraction, message)
        return self.cancelled


def execute(session: Session, job_id: int, upload_dir: Path | None = None) -> None:
    job = session.get(Job, job_id)
    if job is not None and job.plan_id is not None:
        execute_plan(session, job, upload_dir)
        return
    scenario_row = session.get(Scenario, job.scenario_id) if job is not None else None
    if job is None or scenario_row is None:
        return
    progress = ProgressWriter(session, job_id)
    try:
        scenario = api.validate_scenario(scenario_row.document)
        solution = api.optimize(scenario, progress=progress)
    except WorksiteInputError as exc:
        job_store.finish(session, job_id, "failed", f"the scenario cannot be planned: {exc}")
        return
    if progress.cancelled:
        job_store.finish(session, job_id, "cancelled", "cancelled while running")
        return
    result = result_row(job_id, solution)
    if solution.status == "optimal":
        message = f"optimal: {solution.cycle_time_s:.2f} s, {solution.fuel_g:.1f} g of fuel"
        job_store.finish(session, job_id, "succeeded", message, result)
    else:
        job_store.finish(session, job_id, "failed", f"no plan: {solution.message}", result)


def run_job(database_url: str, job_id: int, upload_dir: Path | None = None) -> None:
    """Entry point of a worker process."""
    engine = create_engine(database_url, poolclass=NullPool)
    try:
        with Session(engine, expire_on_commit=False) as session:
            try:
                execute(session, job_id, upload_dir)
            except Exception as exc:  # the job fails with the reason; the process exits cleanly
                log.exception("job %s failed", job_id)
                session.rollback()
                job_store.finish(session, job_id, "failed", f"internal error while running the job: {exc}")
    finally:
        engine.dispose()


def execute_plan(session: Session, job: Job, upload_dir: Path | None) -> None:
    """A plan job: the site's files as they were when it was asked, every candidate solved or found stored."""
    from api_schemas.plan_request import PlanRequest
    from backend.cycle_cost_store import DatabaseCycleCostStore
    from backend.settings import Settings
    from backend.site_surfaces import load_inputs

    plan = session.get(Plan, job.plan_id)
    site = session.get(Site, job.site_id)
    if plan is None or site is None:
        job_store.finish(session, job.id, "failed", "the plan was deleted before it ran")
        return
    upload_dir = upload_dir or Settings().upload_dir
    terrain_row, design_row = session.get(SiteFile, plan.terrain_file_id), session.get(SiteFile, plan.design_file_id)
    material_row = session.get(SiteFile, plan.material_file_id) if plan.material_file_id is not None else None
    if terrain_row is None or design_row is None:
        job_store.finish(session, job.id, "failed", "the plan's terrain or design file was deleted before it ran")
        return
    inputs = load_inputs(upload_dir, site, terrain_row, design_row, material_row)
    store = DatabaseCycleCostStore(sessionmaker(bind=session.get_bind(), expire_on_commit=False))
    try:
        document = api.plan(
            PlanRequest.model_validate(plan.request),
            inputs.terrain,
            inputs.design,
            inputs.materials,
            store,
            progress=ProgressWriter(session, job.id),
        )
    except PlanCancelledError:
        job_store.finish(session, job.id, "cancelled", "cancelled while running")
        return
    except WorksiteInputError as exc:
        job_store.finish(session, job.id, "failed", f"the plan cannot be made: {exc}")
        return
    plan.document = document.model_dump(mode="json")
    session.commit()
    final = "failed" if document.status == "failed" else "succeeded"  # infeasible is a result, not a failure
    job_store.finish(session, job.id, final, f"{document.status}: {document.message}")
