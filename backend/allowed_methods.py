"""The methods a path allows: the ``Allow`` header of 405 and OPTIONS answers, and HEAD served as GET.

Starlette answers 405 from the first route whose path matches, so a path served by two routes
(``GET /sites`` and ``POST /sites``) listed only the first one's method, and FastAPI's routes
take no HEAD. Here the methods come from the app's OpenAPI document, one entry per path with all
its operations, so ``Allow`` and the document cannot disagree, plus the routes the document leaves
out (``/docs``, ``/openapi.json``). RFC 9110 sec. 9.3.2, 9.3.7 and 15.5.6; decision #505.
"""

from __future__ import annotations

import re
from typing import Any

from fastapi import FastAPI
from starlette.requests import Request
from starlette.responses import JSONResponse
from starlette.routing import Route, compile_path
from starlette.types import ASGIApp, Message, Receive, Scope, Send

from api_schemas.http_errors import ErrorPublic

# The order methods are listed in, as RFC 9110 lists them.
METHOD_ORDER = ("GET", "HEAD", "POST", "PUT", "PATCH", "DELETE", "OPTIONS")

# The dashboard's catch-all route (backend/dashboard.py), and the paths it serves pages at: every
# path but the API's, whose misses stay JSON 404s (and so allow no GET in an Allow header).
DASHBOARD_ROUTE_NAME = "dashboard"
DASHBOARD_PATHS = re.compile(r"^/(?!api(?:/|$)).*$")


MethodTable = list[tuple[re.Pattern[str], frozenset[str]]]


def _method_table(app: FastAPI) -> MethodTable:
    table: MethodTable = []
    for path, operations in app.openapi()["paths"].items():
        table.append((compile_path(path)[0], frozenset(method.upper() for method in operations)))
    for route in app.router.routes:  # the routes outside the document
        if isinstance(route, Route) and route.methods and not route.include_in_schema:
            pattern = DASHBOARD_PATHS if route.name == DASHBOARD_ROUTE_NAME else route.path_regex
            table.append((pattern, frozenset(route.methods)))
    return table


def path_methods(app: Any, path: str) -> set[str]:
    """The methods served at ``path`` (empty: no route has it). The table is built once per app."""
    table: MethodTable | None = getattr(app.state, "method_table", None)
    if table is None:
        table = app.state.method_table = _method_table(app)
    methods: set[str] = set()
    for pattern, declared in table:
        if pattern.match(path):
            methods |= declared
    return methods


def allow_header(methods: set[str]) -> str:
    """``Allow`` for a path serving ``methods``: HEAD wherever GET is, and OPTIONS everywhere."""
    listed = set(methods) | {"OPTIONS"} | ({"HEAD"} if "GET" in methods else set())
    return ", ".join(sorted(listed, key=lambda m: METHOD_ORDER.index(m) if m in METHOD_ORDER else len(METHOD_ORDER)))


def method_not_allowed(request: Request) -> JSONResponse:
    """The 405 answer, with every method the path allows."""
    allowed = allow_header(path_methods(request.app, request.url.path))
    detail = f"{request.method} is not allowed on {request.url.path}; it allows {allowed}"
    return JSONResponse(ErrorPublic(detail=detail).model_dump(), status_code=405, headers={"Allow": allowed})


class MethodsMiddleware:
    """Answers OPTIONS with the path's ``Allow``, and HEAD as the GET without its body.

    Neither needs a key: ``Allow`` names the methods of a route, not whether a resource exists.
    """

    def __init__(self, app: ASGIApp) -> None:
        self.app = app

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        method = scope.get("method")
        if scope["type"] != "http" or method not in ("OPTIONS", "HEAD"):
            await self.app(scope, receive, send)
            return
        methods = path_methods(scope["app"], scope["path"])
        if method == "OPTIONS" and methods:
            await _no_content(send, allow_header(methods))
        elif method == "HEAD" and "GET" in methods:
            await self._head_as_get(scope, receive, send)
        else:
            await self.app(scope, receive, send)

    async def _head_as_get(self, scope: Scope, receive: Receive, send: Send) -> None:
        finished = False

        async def bodiless_send(message: Message) -> None:
            nonlocal finished
            if message["type"] == "http.response.start":
                await send(message)
            elif message["type"] == "http.response.body" and not finished:
                finished = True  # the first body message ends the answer; a stream's later chunks are dropped
                await send({"type": "http.response.body", "body": b"", "more_body": False})

        async def receive_until_answered() -> Message:
            if finished:  # tells a streaming route that its client is gone, so it stops
                return {"type": "http.disconnect"}
            return await receive()

        await self.app({**scope, "method": "GET"}, receive_until_answered, bodiless_send)


async def _no_content(send: Send, allowed: str) -> None:
    await send(
        {
            "type": "http.response.start",
            "status": 204,
            "headers": [(b"allow", allowed.encode()), (b"content-length", b"0")],
        }
    )
    await send({"type": "http.response.body", "body": b""})
