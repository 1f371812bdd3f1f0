"""Sending one plan over a link: the gateway's loop around a :class:`PlanSender`."""

from __future__ import annotations

import time
from collections.abc import Callable

from worksite_engine.bridge.bus.link import CanLink
from worksite_engine.bridge.frames import CanFrame
from worksite_engine.bridge.transfer_sender import PlanSender

ProgressCallback = Callable[[PlanSender], None]
FrameCallback = Callable[[CanFrame], None]
PROGRESS_EVERY_S = 0.25  # how often the caller hears chunks acked (the service writes it to the database)


def deliver(
    link: CanLink,
    sender: PlanSender,
    on_progress: ProgressCallback | None = None,
    on_frame: FrameCallback | None = None,
    poll_s: float = 0.001,
) -> PlanSender:
    """Run the transfer to its end (delivered or failed); the sender's own timeouts bound how long that takes.

    ``on_frame`` hears every frame received meanwhile (the gateway keeps reading telemetry).
    """

    def send(frames: list[CanFrame]) -> None:
        if frames:
            link.send_all(frames)
            sender.on_sent(time.monotonic())  # the link paces: its frames have left by now

    send(sender.start(time.monotonic()))
    next_report_s = 0.0
    while not sender.done:
        frame = link.recv(poll_s)
        now_s = time.monotonic()
        if frame is not None:
            send(sender.on_frame(frame, now_s))
            if on_frame is not None:
                on_frame(frame)
        send(sender.on_tick(now_s))
        if on_progress is not None and now_s >= next_report_s:
            next_report_s = now_s + PROGRESS_EVERY_S
            on_progress(sender)
    if on_progress is not None:
        on_progress(sender)
    return sender
