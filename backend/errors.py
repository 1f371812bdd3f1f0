"""Every error leaves the service as JSON ``{"detail": sentence, "field": ..., "line": ...}``.

Engine input errors become 422 with the engine's own sentence, except an upload that would decode
to more cells, points or faces than the service takes: 413, naming the setting that bounds it
(decision #602). Request validation errors name the field; anything unexpected is a 500 with a
plain sentence, never a traceback.
"""

from __future__ import annotations

import logging
from collections.abc import Sequence
from typing import Any

from fastapi import FastAPI, HTTPException, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse
from starlette.exceptions import HTTPException as StarletteHTTPException

from api_schemas.http_errors import ErrorPublic
from api_schemas.scenario import ScenarioFileError
from backend.allowed_methods import method_not_allowed
from worksite_engine.api import DecodedSizeError
from worksite_engine.errors import WorksiteInputError

log = logging.getLogger("worksite.service")

# The setting that bounds each unit of a decoded upload (backend/settings.py).
DECODED_SIZE_SETTINGS = {
    "cells": "WORKSITE_MAX_UPLOAD_CELLS",
    "points": "WORKSITE_MAX_UPLOAD_POINTS",
    "faces": "WORKSITE_MAX_UPLOAD_FACES",
}


class ServiceError(HTTPException):
    """An HTTP error with a sentence, and optionally the field or line it is about."""

    def __init__(self, status_code: int, detail: str, field: str | None = None, line: int | None = None) -> None:
        super().__init__(status_code=status_code, detail=detail)
        self.field = field
        self.line = line


def not_found(what: str) -> ServiceError:
    return ServiceError(404, f"{what} does not exist, or this key may not see it")


def _body(detail: str, field: str | None = None, line: int | None = None) -> dict[str, Any]:
    return ErrorPublic(detail=detail, field=field, line=line).model_dump()


def _location(loc: Sequence[Any]) -> str:
    return ".".join(str(part) for part in loc)


# FastAPI's own sentence when a body is not UTF-8 or a multipart form is broken; replaced by ours.
FASTAPI_UNPARSEABLE_BODY = "There was an error parsing the body"
UNPARSEABLE_BODY = (
    "the request body cannot be read: send JSON (UTF-8) with Content-Type: application/json, "
    "or a well-formed multipart form for uploads; nothing was stored"
)


def _unreadable_body(problems: Sequence[Any]) -> str | None:
    """The sentence for a body that is not a JSON document at all (a 400, decision #500), else None.

    FastAPI reports such a body as a validation error: ``json_invalid`` for bad JSON, the raw bytes
    at ``body`` when the content type is not JSON, ``missing`` at ``body`` when there is none.
    """
    for problem in problems:
        loc = tuple(problem.get("loc", ()))
        if problem.get("type") == "json_invalid":
            reason = problem.get("ctx", {}).get("error", "it does not parse")
            return f"the request body is not valid JSON ({reason}); send a JSON object; nothing was stored"
        if loc == ("body",) and isinstance(problem.get("input"), bytes):
            return "the request body must be JSON sent with Content-Type: application/json; nothing was stored"
        if loc == ("body",) and problem.get("type") == "missing":
            return "the request has no body; send a JSON object with Content-Type: application/json"
    return None


def install_error_handlers(app: FastAPI) -> None:
    @app.exception_handler(ServiceError)
    async def _service_error(_request: Request, exc: ServiceError) -> JSONResponse:
        headers = {"WWW-Authenticate": "Bearer"} if exc.status_code == 401 else None
        return JSONResponse(_body(str(exc.detail), exc.field, exc.line), status_code=exc.status_code, headers=headers)

    # Starlette's HTTPException (FastAPI's is a subclass): routing raises it for 404 and 405.
    @app.exception_handler(StarletteHTTPException)
    async def _http_error(request: Request, exc: StarletteHTTPException) -> JSONResponse:
        if exc.status_code == 405:
            return method_not_allowed(request)
        detail = str(exc.detail)
        if exc.status_code == 400 and detail == FASTAPI_UNPARSEABLE_BODY:
            detail = UNPARSEABLE_BODY
        return JSONResponse(_body(detail), status_code=exc.status_code, headers=exc.headers)

    @app.exception_handler(RequestValidationError)
    async def _validation_error(_request: Request, exc: RequestValidationError) -> JSONResponse:
        problems = exc.errors()
        unreadable = _unreadable_body(problems)
        if unreadable is not None:
            return JSONResponse(_body(unreadable, "body"), status_code=400)
        first = problems[0] if problems else {"loc": (), "msg": "the request is not valid"}
        sentences = [f"{_location(p['loc'])}: {p['msg']}" for p in problems[:10]]
        return JSONResponse(
            _body("the request is not valid: " + "; ".join(sentences), _location(first["loc"])),
            status_code=422,
        )

    @app.exception_handler(ScenarioFileError)
    async def _scenario_error(_request: Request, exc: ScenarioFileError) -> JSONResponse:
        return JSONResponse(_body(str(exc)), status_code=422)

    @app.exception_handler(DecodedSizeError)
    async def _decoded_size_error(_request: Request, exc: DecodedSizeError) -> JSONResponse:
        detail = f"{exc} Nothing was stored; the operator can raise {DECODED_SIZE_SETTINGS[exc.unit]}."
        return JSONResponse(_body(detail, exc.field), status_code=413)

    @app.exception_handler(WorksiteInputError)
    async def _input_error(_request: Request, exc: WorksiteInputError) -> JSONResponse:
        return JSONResponse(_body(str(exc), exc.field, getattr(exc, "line", None)), status_code=422)

    @app.exception_handler(Exception)
    async def _unexpected(_request: Request, exc: Exception) -> JSONResponse:
        log.exception("unexpected error", exc_info=exc)
        return JSONResponse(
            _body("the service hit an internal error; nothing was changed. The error is in the service log."),
            status_code=500,
        )


# Error responses documented on every route of the OpenAPI document.
COMMON_ERRORS: dict[int | str, dict[str, Any]] = {
    401: {"model": ErrorPublic, "description": "missing or wrong API key"},
    404: {"model": ErrorPublic, "description": "no such resource, or this key may not see it"},
    422: {"model": ErrorPublic, "description": "the request or its file is not valid; the sentence says why"},
}
RETRY_AFTER_HEADER = {"description": "seconds to wait before retrying", "schema": {"type": "integer", "minimum": 1}}
# The door's refusals (backend/admission.py): 503 on every route (app-wide), 429 on writes and streams.
BUSY_ERROR: dict[str, Any] = {
    "model": ErrorPublic,
    "description": "the service is saturated; nothing was done. Retry after `Retry-After` seconds",
    "headers": {"Retry-After": RETRY_AFTER_HEADER},
}
RATE_LIMITED_ERROR: dict[str, Any] = {
    "model": ErrorPublic,
    "description": "this API key is over its limit of writes or of open streams; retry after `Retry-After` seconds",
    "headers": {"Retry-After": RETRY_AFTER_HEADER},
}
STREAM_ERRORS: dict[int | str, dict[str, Any]] = {**COMMON_ERRORS, 429: RATE_LIMITED_ERROR}
WRITE_ERRORS: dict[int | str, dict[str, Any]] = {
    **COMMON_ERRORS,
    429: RATE_LIMITED_ERROR,
    403: {"model": ErrorPublic, "description": "this key's role may not do this"},
    400: {"model": ErrorPublic, "description": "the request body cannot be parsed (not JSON, or broken multipart)"},
}
