"""Back-pressure at the door: a saturated service answers at once (503 or 429 with ``Retry-After``), never waits.

Three limits, all checked before a request reaches a route, so a refusal costs no thread and no
database connection (decision #681):

* **requests in flight**: at most ``max_in_flight`` requests are between admission and the start of
  their answer. The request threads and the connection pool are sized above this number
  (:func:`request_capacity`), so an admitted request never waits for either. A request that finds
  no place waits for one, first come first served, at most ``queue_wait_s`` and behind at most
  ``max_queued`` others; otherwise it gets 503 at once.
* **streams** (Server-Sent Events, a ``GET`` whose path ends in ``/events``): at most ``max_streams``
  open at once in the service and ``max_streams_per_key`` per API key. A stream holds its
  in-flight place only until its answer starts; after that it costs one task and a share of the
  one polling loop (:mod:`backend.event_streams`). Over the service's limit: 503; over the key's: 429.
* **writes** (POST, PUT, PATCH, DELETE) per API key: a token bucket of ``write_burst`` writes,
  refilled at ``write_rate_per_s``. Over it: 429.

``/api/v1/health`` is never limited, so liveness checks answer through any burst. Keys are told
apart by a hash of their ``Authorization`` header, without a database lookup; a request with no
key is not rate-limited (it gets its 401 at once, which costs nothing).
"""

from __future__ import annotations

import asyncio
import contextlib
import hashlib
import json
import math
import time
from collections import deque
from dataclasses import dataclass, field

from starlette.types import ASGIApp, Message, Receive, Scope, Send

HEALTH_PATH = "/api/v1/health"
WRITE_METHODS = frozenset({"POST", "PUT", "PATCH", "DELETE"})
# Threads and pooled connections beyond max_in_flight: the job dispatcher's thread and the stream loop's
# poll use a connection each outside the requests, and a few spare keep a slow teardown from ever waiting.
CAPACITY_MARGIN = 8
# Token buckets of keys idle this long are full again: forgetting them changes nothing.
BUCKET_IDLE_S = 600.0
MAX_REMEMBERED_KEYS = 10_000


def request_capacity(max_in_flight: int) -> int:
    """Request threads and pooled database connections the service needs for ``max_in_flight`` requests."""
    return max_in_flight + CAPACITY_MARGIN


@dataclass(frozen=True)
class AdmissionLimits:
    max_in_flight: int
    max_queued: int
    queue_wait_s: float
    max_streams: int
    max_streams_per_key: int
    write_rate_per_s: float
    write_burst: int


@dataclass
class _Bucket:
    tokens: float
    updated_s: float


@dataclass
class AdmissionCounters:
    """What the door has seen since start (read by tests and benchmarks through ``app.state.admission``)."""

    in_flight: int = 0
    streams: int = 0
    streams_by_key: dict[str, int] = field(default_factory=dict)
    refused_busy: int = 0
    refused_rate: int = 0
    refused_streams: int = 0


def is_stream(method: str, path: str) -> bool:
    return method == "GET" and path.startswith("/api/") and path.endswith("/events")


def key_identity(scope: Scope) -> str | None:
    for name, value in scope.get("headers", ()):
        if name == b"authorization":
            return hashlib.sha256(value).hexdigest()[:32]
    return None


class AdmissionMiddleware:
    def __init__(self, app: ASGIApp, limits: AdmissionLimits, counters: AdmissionCounters | None = None) -> None:
        self.app = app
        self.limits = limits
        self.counters = counters or AdmissionCounters()
        self._buckets: dict[str, _Bucket] = {}
        self._waiting: deque[asyncio.Future[None]] = deque()

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http" or scope["path"] == HEALTH_PATH:
            await self.app(scope, receive, send)
            return
        counters, limits = self.counters, self.limits
        method, path = scope["method"], scope["path"]
        key = key_identity(scope)
        if key is not None and method in WRITE_METHODS:
            wait_s = self._take_write_token(key)
            if wait_s > 0:
                counters.refused_rate += 1
                await _refuse(
                    send,
                    429,
                    wait_s,
                    f"this API key sent more than {limits.write_burst} changes in a burst "
                    f"(the limit is {limits.write_rate_per_s:g} a second); nothing was done. Retry after the wait.",
                )
                return
        stream = is_stream(method, path)
        if stream:
            refusal = self._stream_refusal(key)
            if refusal is not None:
                counters.refused_streams += 1
                await _refuse(send, refusal[0], 5, refusal[1])
                return
            counters.streams += 1
            if key is not None:
                counters.streams_by_key[key] = counters.streams_by_key.get(key, 0) + 1
        try:
            if not await self._take_place():
                counters.refused_busy += 1
                await _refuse(send, 503, 1, "the service is busy with other requests; nothing was done. Retry shortly.")
                return
            admitted = True

            async def send_and_release(message: Message) -> None:
                nonlocal admitted
                if admitted and message["type"] == "http.response.start":
                    admitted = False  # the answer has started: its place goes to the next request
                    self._give_place()
                await send(message)

            try:
                await self.app(scope, receive, send_and_release)
            finally:
                if admitted:
                    self._give_place()
        finally:
            if stream:
                counters.streams -= 1
                if key is not None:
                    left = counters.streams_by_key[key] - 1
                    if left:
                        counters.streams_by_key[key] = left
                    else:
                        del counters.streams_by_key[key]

    async def _take_place(self) -> bool:
        """A place in flight: at once if one is free and nobody waits, else after waiting in line (False: none)."""
        counters, limits = self.counters, self.limits
        if counters.in_flight < limits.max_in_flight and not self._waiting:
            counters.in_flight += 1
            return True
        if len(self._waiting) >= limits.max_queued:
            return False
        place: asyncio.Future[None] = asyncio.get_running_loop().create_future()
        self._waiting.append(place)
        try:
            await asyncio.wait_for(place, limits.queue_wait_s)
        except BaseException as exc:  # waited too long, or the client left while waiting
            if place.done() and not place.cancelled():
                self._give_place()  # it was handed a place in the same instant: pass it on
            else:
                with contextlib.suppress(ValueError):
                    self._waiting.remove(place)
            if isinstance(exc, TimeoutError):
                return False
            raise
        return True  # handed over by _give_place: in_flight already counts it

    def _give_place(self) -> None:
        """Hand a finished request's place to the first in line, or free it."""
        while self._waiting:
            place = self._waiting.popleft()
            if not place.done():
                place.set_result(None)
                return
        self.counters.in_flight -= 1

    def _stream_refusal(self, key: str | None) -> tuple[int, str] | None:
        limits, counters = self.limits, self.counters
        if counters.streams >= limits.max_streams:
            return 503, (
                f"the service already serves {limits.max_streams} live streams; poll the resource instead, "
                "or retry in a few seconds"
            )
        if key is not None and counters.streams_by_key.get(key, 0) >= limits.max_streams_per_key:
            return 429, (
                f"this API key already has {limits.max_streams_per_key} live streams open; "
                "close one (or poll) before opening another"
            )
        return None

    def _take_write_token(self, key: str) -> float:
        """Take one write from the key's bucket: 0 if there was one, else the seconds until there is."""
        now_s = time.monotonic()
        limits = self.limits
        bucket = self._buckets.get(key)
        if bucket is None:
            if len(self._buckets) >= MAX_REMEMBERED_KEYS:
                self._forget_idle(now_s)
            bucket = self._buckets[key] = _Bucket(float(limits.write_burst), now_s)
        refilled = bucket.tokens + (now_s - bucket.updated_s) * limits.write_rate_per_s
        bucket.tokens = min(float(limits.write_burst), refilled)
        bucket.updated_s = now_s
        if bucket.tokens >= 1.0:
            bucket.tokens -= 1.0
            return 0.0
        return (1.0 - bucket.tokens) / limits.write_rate_per_s

    def _forget_idle(self, now_s: float) -> None:
        for key in [k for k, b in self._buckets.items() if now_s - b.updated_s > BUCKET_IDLE_S]:
            del self._buckets[key]


async def _refuse(send: Send, status: int, retry_after_s: float, detail: str) -> None:
    body = json.dumps({"detail": detail, "field": None, "line": None}).encode()
    await send(
        {
            "type": "http.response.start",
            "status": status,
            "headers": [
                (b"content-type", b"application/json"),
                (b"content-length", str(len(body)).encode()),
                (b"retry-after", str(max(1, math.ceil(retry_after_s))).encode()),
            ],
        }
    )
    await send({"type": "http.response.body", "body": body})
