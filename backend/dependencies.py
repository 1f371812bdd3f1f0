"""Typed dependencies the routes share: the database session, the caller, the settings, the runner."""

from __future__ import annotations

from collections.abc import Iterator
from typing import Annotated

from fastapi import Depends, Path, Request
from fastapi.security import HTTPAuthorizationCredentials, HTTPBearer
from sqlalchemy.orm import Session

from backend.auth import Caller, caller_for_key
from backend.errors import ServiceError
from backend.jobs.runner import JobRunner
from backend.optional_fields import optional_query
from backend.settings import Settings


def get_session(request: Request) -> Iterator[Session]:
    with request.app.state.sessions() as session:
        yield session


def get_settings(request: Request) -> Settings:
    settings: Settings = request.app.state.settings
    return settings


def get_runner(request: Request) -> JobRunner:
    runner: JobRunner = request.app.state.runner
    return runner


# scope="function": the session closes (its connection back to the pool) as soon as the route returns,
# before the answer is sent, while the request still holds its place at the door (backend/admission.py).
SessionDep = Annotated[Session, Depends(get_session, scope="function")]
SettingsDep = Annotated[Settings, Depends(get_settings)]
RunnerDep = Annotated[JobRunner, Depends(get_runner)]
_bearer = HTTPBearer(auto_error=False, description="an API key: Authorization: Bearer wsp_...")


def get_caller(
    session: SessionDep, credentials: Annotated[HTTPAuthorizationCredentials | None, Depends(_bearer)]
) -> Caller:
    if credentials is None or credentials.scheme.lower() != "bearer":
        raise ServiceError(401, "this request needs an API key: send the header Authorization: Bearer <key>")
    caller = caller_for_key(session, credentials.credentials)
    if caller is None:
        raise ServiceError(401, "the API key is not known; check it, or ask an admin for a new one")
    return caller


CallerDep = Annotated[Caller, Depends(get_caller)]


def require_write(caller: Caller) -> None:
    if not caller.can_write:
        raise ServiceError(403, "a fleet key is read-only; use a site manager's key to change anything")


# Row ids are INTEGER columns (32-bit in PostgreSQL, 64-bit in SQLite). An id outside 1..2**31-1 names no
# row; refusing it here (422) keeps it from the database driver, which raises on it (a 500).
MAX_ROW_ID = 2**31 - 1
RowId = Annotated[int, Path(ge=1, le=MAX_ROW_ID)]
RowIdQuery = Annotated[int | None, optional_query(ge=1, le=MAX_ROW_ID)]
