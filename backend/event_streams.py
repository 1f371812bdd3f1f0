"""Server-Sent Event streams: one polling loop for every open stream, and the schema of an event.

Each stream used to poll its own row four times a second, each poll a thread and a connection:
a hundred streams were four hundred queries a second and a third of the request threads. Now a
stream subscribes to ``(kind, row id)`` on the app's :class:`StreamHub`; one task reads every
subscribed row in one session per tick (one query per kind) and wakes all streams, which read
their row's snapshot from memory. The loop runs only while some stream is open (decision #682).
"""

from __future__ import annotations

import asyncio
import logging
from collections.abc import AsyncGenerator, Callable, Collection, Mapping
from typing import Any

from sqlalchemy.orm import Session, sessionmaker
from starlette.concurrency import run_in_threadpool

log = logging.getLogger("worksite.streams")
# How often the loop reads the subscribed rows: the gateway writes telemetry at most every 0.5 s and a
# job's progress every few iterations, so twice as often as the fastest writer.
STREAM_POLL_S = 0.25
# A stream ends after this long even if its resource has not finished; the page reconnects.
STREAM_MAX_S = 600.0

# Reads the rows of one kind: (session, ids) -> {id: snapshot}; an id missing from the answer no longer exists.
RowLoader = Callable[[Session, Collection[int]], Mapping[int, Any]]


def event_schema(event: str, data_schema: dict[str, object]) -> dict[str, object]:
    """One Server-Sent Event in the OpenAPI document: its name, and its data as a JSON string of ``data_schema``."""
    return {
        "type": "object",
        "required": ["event", "data"],
        "properties": {
            "event": {"const": event},
            "data": {"type": "string", "contentMediaType": "application/json", "contentSchema": data_schema},
        },
    }


def sse(event: str, data: str) -> str:
    return f"event: {event}\ndata: {data}\n\n"


class StreamHub:
    """The one polling loop of the service's streams."""

    def __init__(self, sessions: sessionmaker[Session], poll_s: float = STREAM_POLL_S) -> None:
        self._sessions = sessions
        self._poll_s = poll_s
        self._loaders: dict[str, RowLoader] = {}
        self._watchers: dict[tuple[str, int], int] = {}
        self._snapshots: dict[tuple[str, int], Any] = {}
        self._asked: frozenset[tuple[str, int]] = frozenset()  # the rows the last tick read
        self._tick: asyncio.Event | None = None
        self._task: asyncio.Task[None] | None = None

    def register(self, kind: str, loader: RowLoader) -> None:
        self._loaders[kind] = loader

    async def watch(self, kind: str, row_id: int) -> AsyncGenerator[tuple[bool, Any], None]:
        """After each tick of the loop: (whether the row exists, its latest snapshot). Ends when the caller stops."""
        key = (kind, row_id)
        self._watchers[key] = self._watchers.get(key, 0) + 1
        self._ensure_running()
        try:
            while True:
                tick = self._tick
                assert tick is not None
                await tick.wait()
                if key in self._asked:  # else it subscribed while the rows were read: the next tick has it
                    yield key in self._snapshots, self._snapshots.get(key)
        finally:
            left = self._watchers[key] - 1
            if left:
                self._watchers[key] = left
            else:
                del self._watchers[key]

    def _ensure_running(self) -> None:
        if self._tick is None:
            self._tick = asyncio.Event()
        if self._task is None or self._task.done():
            self._task = asyncio.get_running_loop().create_task(self._run(), name="worksite-stream-hub")

    async def stop(self) -> None:
        if self._task is not None:
            self._task.cancel()
            try:
                await self._task
            except asyncio.CancelledError:
                pass
            self._task = None

    async def _run(self) -> None:
        while self._watchers:
            asked = frozenset(self._watchers)
            wanted: dict[str, list[int]] = {}
            for kind, row_id in asked:
                wanted.setdefault(kind, []).append(row_id)
            try:
                loaded = await run_in_threadpool(self._load, wanted)
            except Exception:  # a database hiccup: keep the last snapshots, try again next tick
                log.exception("the stream loop could not read its rows")
                await asyncio.sleep(self._poll_s)
                continue
            self._snapshots = {
                (kind, row_id): snapshot for kind, rows in loaded.items() for row_id, snapshot in rows.items()
            }
            self._asked = asked
            tick, self._tick = self._tick, asyncio.Event()
            assert tick is not None
            tick.set()
            await asyncio.sleep(self._poll_s)

    def _load(self, wanted: Mapping[str, list[int]]) -> dict[str, Mapping[int, Any]]:
        with self._sessions() as session:
            return {kind: self._loaders[kind](session, ids) for kind, ids in wanted.items()}
