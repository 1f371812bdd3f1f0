"""Serving the site manager's dashboard (``frontend/dist``) at ``/``, beside the API under ``/api/v1``.

A path that names a built file is that file; any other path outside ``/api`` is a client route of
the single-page app and gets ``index.html``, so deep links such as ``/sites/3/results/7`` load.
A miss under ``/api`` stays a JSON 404. Vite names its bundles by content hash (``assets/*``),
so those are cached as immutable; ``index.html`` is revalidated on every load so a new build shows.
When the build is missing the page says how to make it instead of a bare 404.
"""

from __future__ import annotations

from pathlib import Path

from fastapi import FastAPI, Request
from fastapi.responses import FileResponse, HTMLResponse, JSONResponse, Response

from backend.allowed_methods import DASHBOARD_ROUTE_NAME, method_not_allowed, path_methods
from backend.errors import not_found

IMMUTABLE = "public, max-age=31536000, immutable"
REVALIDATE = "no-cache"
MISSING_BUILD_PAGE = """<!doctype html>
<html lang="en"><head><meta charset="utf-8"><title>Worksite Planner: dashboard not built</title></head>
<body><main><h1>The dashboard is not built</h1>
<p>This service found no dashboard build in <code>{folder}</code>. Build it with
<code>bash scripts/build_frontend.sh</code> (or <code>bash scripts/demo.sh</code>, which builds it when needed),
then reload this page. The API answers meanwhile under <a href="/docs">/api/v1 (docs)</a>.</p></main></body></html>
"""


def _inside(folder: Path, relative: str) -> Path | None:
    """The built file ``relative`` names, or None (also for ``..`` escapes and folders)."""
    candidate = (folder / relative).resolve()
    if relative and candidate.is_file() and candidate.is_relative_to(folder):
        return candidate
    return None


def mount_dashboard(app: FastAPI, folder: Path) -> None:
    """Serve the build in ``folder``; call after every API route is added, since this catches the rest."""
    folder = folder.resolve()

    @app.get("/{path:path}", include_in_schema=False, name=DASHBOARD_ROUTE_NAME)
    def dashboard(path: str, request: Request) -> Response:
        if path == "api" or path.startswith("api/"):
            if path_methods(request.app, request.url.path):  # an API path without a GET, such as an upload
                return method_not_allowed(request)
            error = not_found(f"/{path}")
            return JSONResponse({"detail": error.detail, "field": None, "line": None}, status_code=404)
        index = folder / "index.html"
        if not index.is_file():
            return HTMLResponse(MISSING_BUILD_PAGE.format(folder=folder), status_code=503)
        built = _inside(folder, path)
        if built is not None:
            cache = IMMUTABLE if path.startswith("assets/") else REVALIDATE
            return FileResponse(built, headers={"Cache-Control": cache})
        if path.startswith("assets/"):  # a stale hashed bundle: say so rather than serve HTML as JS
            return Response(status_code=404)
        return FileResponse(index, media_type="text/html", headers={"Cache-Control": REVALIDATE})
