"""``/api/v1/jobs``: submit an optimization, follow it (poll or Server-Sent Events), cancel it."""

from __future__ import annotations

import asyncio
import json
from collections.abc import AsyncIterator

from fastapi import APIRouter, Request, Response, status
from fastapi.responses import StreamingResponse
from sqlalchemy import select
from starlette.concurrency import run_in_threadpool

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
from backend.errors import COMMON_ERRORS, WRITE_ERRORS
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
# How often the event stream looks at the job row.
EVENT_POLL_S = 0.25
# An event stream ends after this long even if the job has not finished; the page reconnects.
EVENT_STREAM_MAX_S = 600.0


def _event_schema(event: str, data_schema: dict[str, object]) -> dict[str, object]:
    """One Server-Sent Event: its name, and its data as a JSON string of ``data_schema``."""
    return {
        "type": "object",
        "required": ["event", "data"],
        "properties": {
            "event": {"const": event},
            "data": {"type": "string", "contentMediaType": "application/json", "contentSchema": data_schema},
        },
    }


JOB_EVENT_SCHEMA = {
    "oneOf": [
        _event_schema("job", {"$ref": "#/components/schemas/JobPublic"}),
        _event_schema("end", {"type": "object", "required": ["job_id"], "properties": {"job_id": {"type": "integer"}}}),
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
        **COMMON_ERRORS,
        200: {
            "description": "Server-Sent Events: a `job` event (a JobPublic) whenever the job changes, then `end`",
            # The schema of one event, as OpenAPI 3.2's itemSchema (and Schemathesis, for 3.1) reads it.
            "content": {"text/event-stream": {"schema": JOB_EVENT_SCHEMA}},
        },
    },
)
def stream_job_events(job_id: RowId, request: Request, session: SessionDep, caller: CallerDep) -> StreamingResponse:
    visible_job(session, caller, job_id)  # 404 before the stream starts
    session.close()  # the stream polls with short sessions of its own; do not hold a connection for it
    sessions = request.app.state.sessions

    def snapshot() -> JobPublic | None:
        with sessions() as fresh:
            job = fresh.get(Job, job_id)
            return job_public(job) if job is not None else None

    async def events() -> AsyncIterator[str]:
        last = None
        waited = 0.0
        while waited < EVENT_STREAM_MAX_S:
            current = await run_in_threadpool(snapshot)
            if current is None:
                break
            text = current.model_dump_json()
            if text != last:
                last = text
                yield f"event: job\ndata: {text}\n\n"
            if current.status in FINISHED_STATUSES or await request.is_disconnected():
                break
            await asyncio.sleep(EVENT_POLL_S)
            waited += EVENT_POLL_S
        yield f"event: end\ndata: {json.dumps({'job_id': job_id})}\n\n"

    return StreamingResponse(events(), media_type="text/event-stream", headers={"Cache-Control": "no-cache"})
