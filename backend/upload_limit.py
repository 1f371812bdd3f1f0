"""Refuse request bodies over the configured size with 413, before they are parsed or stored.

Checked twice: against ``Content-Length`` at once, and by counting while the body streams in,
for clients that send it chunked. Counting raises a 413 ``ServiceError`` from ``receive``:
FastAPI passes an HTTPException raised while it reads a body on to the error handlers, where any
other exception would become its generic 400 "error parsing the body" (decision #501).
"""

from __future__ import annotations

import json

from starlette.types import ASGIApp, Message, Receive, Scope, Send

from backend.errors import ServiceError


class UploadLimitMiddleware:
    def __init__(self, app: ASGIApp, max_bytes: int) -> None:
        self.app = app
        self.max_bytes = max_bytes

    def _error(self) -> ServiceError:
        limit_mb = self.max_bytes / (1024 * 1024)
        return ServiceError(
            413,
            f"the upload is larger than the service's limit of {limit_mb:g} MB; nothing was stored. "
            "Decimate or clip the file, or ask the operator to raise WORKSITE_MAX_UPLOAD_MB.",
            field="file",
        )

    async def _refuse(self, send: Send) -> None:
        error = self._error()
        body = json.dumps({"detail": error.detail, "field": error.field, "line": None}).encode()
        await send(
            {
                "type": "http.response.start",
                "status": 413,
                "headers": [(b"content-type", b"application/json"), (b"content-length", str(len(body)).encode())],
            }
        )
        await send({"type": "http.response.body", "body": body})

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        headers = dict(scope["headers"])
        declared = headers.get(b"content-length")
        if declared is not None and declared.isdigit() and int(declared) > self.max_bytes:
            await self._refuse(send)
            return
        received = 0
        started = False

        async def counting_receive() -> Message:
            nonlocal received
            message = await receive()
            if message["type"] == "http.request":
                received += len(message.get("body", b""))
                if received > self.max_bytes:
                    raise self._error()
            return message

        async def tracking_send(message: Message) -> None:
            nonlocal started
            if message["type"] == "http.response.start":
                started = True
            await send(message)

        try:
            await self.app(scope, counting_receive, tracking_send)
        except ServiceError as error:  # raised by counting_receive outside a route (no error handler saw it)
            if error.status_code != 413 or started:
                raise
            await self._refuse(send)
