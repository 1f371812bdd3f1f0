"""``/api/v1/jobs``: submit an optimization, follow it (poll or Server-Sent Events), cancel it."""

from __future__ import annotations

import json
import time
from collections.abc import AsyncIterator, Collection
from contextlib import aclosing

from fastapi import APIRouter, Request, Response, status
from fastapi.responses import StreamingResponse
from sqlalchemy import select
from sqlalchemy.orm import Session

from api_schemas.job_resource import FINISHED_STATUSES, JobCreate, JobPublic, JobsPublic
from backend.access import visible_job, visible_scenario, visible_site
from backend.dependencies import (
    CallerDep,
    RowId,
    RowIdQuery,
    RunnerDep,
    SessionDep,
    SettingsDep,
    require_write,
)
from backend.errors import COMMON_ERRORS, STREAM_ERRORS, WRITE_ERRORS
from backend.event_streams import STREAM_MAX_S, StreamHub, event_schema, sse
from backend.idempotency import (
    ACCEPTED_HEADERS,
    OPENAPI_EXTRA,
    REPLAYED_HEADER,
    SUBMISSION_ERRORS,
    IdempotencyKeyDep,
    submission,
)
from backend.orm import Job
from backend.paging import LIST_RESPONSES, PageDep, paged

router = APIRouter(prefix="/jobs", tags=["jobs"])
JOB_EVENT_SCHEMA = {
    "oneOf": [
        event_schema("job", {"$ref": "#/components/schemas/JobPublic"}),
        event_schema("end", {"type": "object", "required": ["job_id"], "properties": {"job_id": {"type": "integer"}}}),
    ]
}


def _result_url(job: Job, url: str) -> str | None:
    if job.plan_id is not None:
        return f"/api/v1/plans/{job.plan_id}" if job.status == "succeeded" else None
    return f"{url}/result" if job.status in ("succeeded", "failed") else None


def job_public(job: Job) -> JobPublic:
    url = f"/api/v1/jobs/{job.id}"
    return JobPublic(
        id=job.id,
        site_id=job.site_id,
        scenario_id=job.scenario_id,
        plan_id=job.plan_id,
        status=job.status,  # type: ignore[arg-type]
        progress=job.progress,
        message=job.message,
        attempts=job.attempts,
        created_at=job.created_at,
        started_at=job.started_at,
        finished_at=job.finished_at,
        url=url,
        result_url=_result_url(job, url),
    )


@router.post(
    "",
    response_model=JobPublic,
    status_code=status.HTTP_202_ACCEPTED,
    operation_id="create_job",
    responses={**SUBMISSION_ERRORS, 202: {"description": "the job, queued", "headers": ACCEPTED_HEADERS}},
    openapi_extra=OPENAPI_EXTRA,
)
def create_job(
    body: JobCreate,
    response: Response,
    session: SessionDep,
    caller: CallerDep,
    settings: SettingsDep,
    runner: RunnerDep,
    key: IdempotencyKeyDep,
) -> JobPublic:
    scenario = visible_scenario(session, caller, body.scenario_id)
    require_write(caller)

    def make() -> Job:
        job = Job(site_id=scenario.site_id, scenario_id=scenario.id)
        session.add(job)
        return job

    once = submission(caller, key, "POST /api/v1/jobs", body, settings.idempotency_retention_s)
    job, replayed = once.submit(session, make)
    if replayed:
        response.headers[REPLAYED_HEADER] = "true"
    else:
        runner.notify()
    response.headers["Location"] = f"/api/v1/jobs/{job.id}"
    return job_public(job)


@router.get("", response_model=JobsPublic, operation_id="list_jobs", responses=LIST_RESPONSES)
def list_jobs(session: SessionDep, caller: CallerDep, page: PageDep, site_id: RowIdQuery = None) -> JobsPublic:
    query = select(Job)
    if site_id is not None:
        query = query.where(Job.site_id == visible_site(session, caller, site_id).id)
    elif caller.site_ids is not None:
        query = query.where(Job.site_id.in_(caller.site_ids))
    jobs = paged(session, query, Job.id, page)
    return JobsPublic(**jobs.fields([job_public(job) for job in jobs.rows]))


@router.get("/{job_id}", response_model=JobPublic, operation_id="get_job", responses=COMMON_ERRORS)
def get_job(job_id: RowId, session: SessionDep, caller: CallerDep) -> JobPublic:
    return job_public(visible_job(session, caller, job_id))


@router.post("/{job_id}/cancel", response_model=JobPublic, operation_id="cancel_job", responses=WRITE_ERRORS)
def cancel_job(job_id: RowId, session: SessionDep, caller: CallerDep, runner: RunnerDep) -> JobPublic:
    job = visible_job(session, caller, job_id)
    require_write(caller)
    if job.status not in FINISHED_STATUSES:
        session.rollback()  # hand the connection back: the runner uses one of its own
        runner.cancel(job.id)
        session.refresh(job)
    return job_public(job)


@router.get(
    "/{job_id}/events",
    operation_id="stream_job_events",
    response_class=StreamingResponse,
    responses={
        **STREAM_ERRORS,
        200: {
            "description": "Server-Sent Events: a `job` event (a JobPublic) whenever the job changes, then `end`",
            # The schema of one event, as OpenAPI 3.2's itemSchema (and Schemathesis, for 3.1) reads it.
            "content": {"text/event-stream": {"schema": JOB_EVENT_SCHEMA}},
        },
    },
)
def stream_job_events(job_id: RowId, request: Request, session: SessionDep, caller: CallerDep) -> StreamingResponse:
    visible_job(session, caller, job_id)  # 404 before the stream starts
    session.close()  # the stream loop reads the job with a session of its own; do not hold a connection for it
    hub: StreamHub = request.app.state.stream_hub

    async def events() -> AsyncIterator[str]:
        last = None
        ends_at_s = time.monotonic() + STREAM_MAX_S
        async with aclosing(hub.watch("job", job_id)) as snapshots:
            async for exists, current in snapshots:
                if not exists:
                    break
                text = current.model_dump_json()
                if text != last:
                    last = text
                    yield sse("job", text)
                if current.status in FINISHED_STATUSES or time.monotonic() > ends_at_s:
                    break
                if await request.is_disconnected():
                    break
        yield sse("end", json.dumps({"job_id": job_id}))

    return StreamingResponse(events(), media_type="text/event-stream", headers={"Cache-Control": "no-cache"})


def job_snapshots(session: Session, job_ids: Collection[int]) -> dict[int, JobPublic]:
    """The stream loop's reader of jobs (:class:`backend.event_streams.StreamHub`)."""
    return {job.id: job_public(job) for job in session.scalars(select(Job).where(Job.id.in_(job_ids)))}
