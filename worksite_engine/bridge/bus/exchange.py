"""Running one pure exchange (a command, a plan's start) over a link until it is done."""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Protocol

from worksite_engine.bridge.bus.link import CanLink
from worksite_engine.bridge.frames import CanFrame


class Exchange(Protocol):
    @property
    def done(self) -> bool: ...

    def start(self, now_s: float) -> list[CanFrame]: ...

    def on_frame(self, frame: CanFrame, now_s: float) -> list[CanFrame]: ...

    def on_tick(self, now_s: float) -> list[CanFrame]: ...


def run_exchange(
    link: CanLink, exchange: Exchange, on_frame: Callable[[CanFrame], None] | None = None, poll_s: float = 0.002
) -> None:
    """Until ``exchange`` is done (its own timeouts bound that); ``on_frame`` hears every frame meanwhile."""
    link.send_all(exchange.start(time.monotonic()))
    while not exchange.done:
        frame = link.recv(poll_s)
        now_s = time.monotonic()
        if frame is not None:
            link.send_all(exchange.on_frame(frame, now_s))
            if on_frame is not None:
                on_frame(frame)
        link.send_all(exchange.on_tick(now_s))
