"""The app factory: ``create_app(settings)`` builds the service; nothing happens at import time.

At start the database is migrated, jobs a previous run left ``running`` whose lease has expired
are recovered (queued again or failed with the reason), the first admin key is created if there is none (and printed
once), and the local worker pool starts taking jobs.
"""

from __future__ import annotations

import logging
import sys
from collections.abc import AsyncIterator, Callable
from contextlib import asynccontextmanager

import anyio.to_thread
from fastapi import APIRouter, FastAPI
from fastapi.routing import APIRoute
from fastapi_offline import FastAPIOffline
from sqlalchemy.orm import Session, sessionmaker

from api_schemas.http_errors import ErrorPublic
from backend.admission import AdmissionCounters, AdmissionLimits, AdmissionMiddleware, request_capacity
from backend.allowed_methods import MethodsMiddleware
from backend.auth import ensure_admin_key
from backend.dashboard import mount_dashboard
from backend.database import make_engine, migrate, session_factory
from backend.errors import BUSY_ERROR, install_error_handlers
from backend.event_streams import StreamHub
from backend.jobs import job_store
from backend.jobs.job_budget import PlanBudget
from backend.jobs.local_pool import DatabaseQueue, LocalProcessPool
from backend.jobs.runner import JobRunner
from backend.routes import (
    caller,
    deliveries,
    jobs,
    machines,
    plans,
    results,
    scenarios,
    site_design,
    site_faces,
    site_files,
    site_rasters,
    sites,
    vehicles,
)
from backend.settings import Settings
from backend.upload_limit import UploadLimitMiddleware
from backend.vehicle_keys import service_key_source

log = logging.getLogger("worksite.service")
API_PREFIX = "/api/v1"


def _operation_id(route: APIRoute) -> str:
    return route.name


def create_app(
    settings: Settings | None = None,
    runner_factory: Callable[[Settings, object], JobRunner] | None = None,
    announce: Callable[[str], None] | None = None,
) -> FastAPI:
    """Build the service. ``announce`` receives the first admin key (default: print it once)."""
    settings = settings or Settings()
    settings.data_dir.mkdir(parents=True, exist_ok=True)
    settings.upload_dir.mkdir(parents=True, exist_ok=True)
    capacity = request_capacity(settings.max_in_flight_requests)
    engine = make_engine(settings.sqlalchemy_url, pool_size=capacity)
    sessions = session_factory(engine)
    stream_hub = StreamHub(sessions)
    stream_hub.register("job", jobs.job_snapshots)
    stream_hub.register("vehicle", vehicles.telemetry_snapshots)

    @asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        # As many request threads as pooled connections: an admitted request waits for neither.
        anyio.to_thread.current_default_thread_limiter().total_tokens = capacity
        migrate(engine, service_key_source(settings))
        with sessions() as session:
            if settings.run_jobs:  # the process that runs jobs recovers the ones its last run left behind
                recover_jobs(session, settings)
            secret = ensure_admin_key(session)
        if secret is not None:
            (announce or _print_first_key)(secret)
        runner: JobRunner
        if runner_factory is not None:
            runner = runner_factory(settings, sessions)
        elif settings.run_jobs:
            runner = make_runner(settings, sessions)
        else:
            runner = DatabaseQueue(sessions)
        app.state.runner = runner
        runner.start()
        try:
            yield
        finally:
            await stream_hub.stop()
            runner.stop()
            engine.dispose()

    app = FastAPIOffline(
        title="Worksite Planner",
        version="0.1.0",
        description="Plans autonomous wheel-loader cycles and shifts: sites, terrain, design and material uploads, "
        "cut/fill, scenarios, optimization jobs and their trajectories, and shift plans for a fleet. "
        "Authenticate with `Authorization: Bearer <API key>`.",
        lifespan=lifespan,
        generate_unique_id_function=_operation_id,
        responses={
            500: {"model": ErrorPublic, "description": "internal error; nothing was changed"},
            503: BUSY_ERROR,
        },
    )
    app.state.settings = settings
    app.state.engine = engine
    app.state.sessions = sessions
    app.state.stream_hub = stream_hub
    app.state.admission = AdmissionCounters()
    install_error_handlers(app)
    app.add_middleware(UploadLimitMiddleware, max_bytes=settings.max_upload_bytes)
    app.add_middleware(MethodsMiddleware)
    # Outermost: a refusal costs no thread, no connection and no body read.
    app.add_middleware(AdmissionMiddleware, limits=admission_limits(settings), counters=app.state.admission)

    api = APIRouter(prefix=API_PREFIX)
    for module in (
        caller,
        machines,
        sites,
        site_files,
        site_rasters,
        site_design,
        site_faces,
        scenarios,
        jobs,
        results,
        plans,
        vehicles,
        deliveries,
    ):
        api.include_router(module.router)
    api.include_router(plans.site_router)
    app.include_router(api)

    @app.get("/api/v1/health", tags=["health"], operation_id="health")
    async def health() -> dict[str, str]:
        """Liveness: answers without a key, through any burst (never limited, needs no thread)."""
        return {"status": "ok"}

    mount_dashboard(app, settings.dashboard_dir)  # last: it answers every GET the API does not
    return app


def admission_limits(settings: Settings) -> AdmissionLimits:
    return AdmissionLimits(
        max_in_flight=settings.max_in_flight_requests,
        max_queued=settings.max_queued_requests,
        queue_wait_s=settings.queue_wait_s,
        max_streams=settings.max_streams,
        max_streams_per_key=settings.max_streams_per_key,
        write_rate_per_s=settings.write_rate_per_key_per_s,
        write_burst=settings.write_burst_per_key,
    )


def recover_jobs(session: Session, settings: Settings) -> None:
    """Jobs a stopped run left ``running`` whose lease has run out; a job whose holder still renews
    (a Dask task, another ``worksite worker``) is left to it. The runner keeps doing this while it runs."""
    for job_id, status in job_store.requeue_expired(session, settings.job_max_attempts):
        log.warning("job %s: its lease expired while the service was stopped; now %s", job_id, status)


def make_runner(settings: Settings, sessions: sessionmaker[Session]) -> JobRunner:
    """The engine ``WORKSITE_JOB_ENGINE`` names: the local process pool, or a Dask cluster."""
    if settings.job_engine == "dask":
        from backend.jobs.dask_engine import DaskRunner  # imports distributed only when chosen

        return DaskRunner(settings, sessions)
    return LocalProcessPool(
        settings.sqlalchemy_url,
        sessions,
        settings.workers,
        settings.job_poll_interval_s,
        upload_dir=settings.upload_dir,
        lease_s=settings.job_lease_s,
        max_attempts=settings.job_max_attempts,
        plan_budget=PlanBudget.from_settings(settings),
    )


def _print_first_key(secret: str) -> None:
    print(
        f"Worksite Planner: created the first admin API key. It is shown only this once; keep it:\n  {secret}",
        file=sys.stderr,
        flush=True,
    )
