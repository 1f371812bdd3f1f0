"""A CAN controller's health as the link sees it: error frames and refused sends in, a state and waits out.

Pure (the caller passes the clock). SocketCAN reports its controller through error frames (Linux
``include/uapi/linux/can/error.h``, delivered by python-can as ``is_error_frame`` messages whose
identifier holds the error class) and through the errors a send raises: ``ENOBUFS`` when the transmit
queue is full (a controller that cannot get its frames out: no ACK, error-passive, bus-off without
restart), ``ENETDOWN`` when the interface is down. The states, worst last:

- ``active``: error-active, frames go out.
- ``warning``: an error counter passed 96 (ISO 11898-1's warning limit); frames still go out.
- ``error_passive``: a counter passed 127; the controller still sends, but each error costs it more.
- ``tx_queue_full``: sends were refused (ENOBUFS); the link waits (doubling) and tries again.
- ``bus_off``: the controller left the bus (transmit error counter past 255) or the interface is down.
  The link sends nothing until its probe time, then tries one frame; a frame that goes out, or the
  kernel's ``CAN_ERR_RESTARTED``, brings it back to ``active``.
"""

from __future__ import annotations

import errno
from dataclasses import dataclass

# Error classes (the error frame's identifier) and controller status bits (its data[1]), linux/can/error.h.
CAN_ERR_CRTL = 0x004
CAN_ERR_BUSOFF = 0x040
CAN_ERR_RESTARTED = 0x100
CAN_ERR_CRTL_RX_WARNING = 0x04
CAN_ERR_CRTL_TX_WARNING = 0x08
CAN_ERR_CRTL_RX_PASSIVE = 0x10
CAN_ERR_CRTL_TX_PASSIVE = 0x20
CAN_ERR_CRTL_ACTIVE = 0x40

STATES = ("active", "warning", "error_passive", "tx_queue_full", "bus_off")
# First wait after a full queue: 4 frame slots at 250 kbit/s (160 bits each, worst-case stuffing), long enough
# for the controller to drain a few; doubled per refusal up to 64 ms, a few TP/ETP packets' worth.
FIRST_QUEUE_WAIT_S = 0.0025
MAX_QUEUE_WAIT_S = 0.064
# Bus-off: a controller with automatic recovery needs 128 x 11 recessive bits (5.6 ms at 250 kbit/s); the
# kernel's restart-ms is usually 100 ms or more. Probe after 100 ms, doubling to 2 s, so a dead bus costs a
# frame every 2 s and a recovered one is back within a few hundred ms.
FIRST_BUS_OFF_PROBE_S = 0.1
MAX_BUS_OFF_PROBE_S = 2.0


@dataclass
class BusHealthCounts:
    error_frames: int = 0
    sends_refused: int = 0
    frames_dropped: int = 0  # not sent: the bus was off, or the queue stayed full past the retry budget
    bus_offs: int = 0


class BusHealth:
    def __init__(self) -> None:
        self.controller = "active"  # from error frames: active, warning, error_passive
        self.state = "active"
        self.counts = BusHealthCounts()
        self._wait_s = 0.0
        self._blocked_until_s = 0.0
        self.last_problem = ""

    def _set(self, state: str) -> None:
        self.state = state

    def on_error_frame(self, error_class: int, data: bytes, now_s: float) -> None:
        """An error frame from the controller (python-can's ``is_error_frame`` message: identifier and data)."""
        self.counts.error_frames += 1
        status = data[1] if len(data) > 1 else 0
        if error_class & CAN_ERR_BUSOFF:
            self._bus_off(now_s, "the controller went bus-off (transmit error counter past 255)")
            return
        if error_class & CAN_ERR_RESTARTED:
            self._recovered()
            return
        if error_class & CAN_ERR_CRTL:
            if status & CAN_ERR_CRTL_ACTIVE:
                self.controller = "active"
            elif status & (CAN_ERR_CRTL_RX_PASSIVE | CAN_ERR_CRTL_TX_PASSIVE):
                self.controller = "error_passive"
                self.last_problem = "the controller is error-passive (an error counter past 127)"
            elif status & (CAN_ERR_CRTL_RX_WARNING | CAN_ERR_CRTL_TX_WARNING):
                self.controller = "warning"
            if self.state in ("active", "warning", "error_passive"):
                self._set(self.controller)

    def may_send(self, now_s: float) -> bool:
        """Whether to hand the next frame to the controller now (False: wait, or drop it while bus-off)."""
        return now_s >= self._blocked_until_s

    def wait_s(self, now_s: float) -> float:
        return max(self._blocked_until_s - now_s, 0.0)

    def on_sent(self) -> None:
        if self.state in ("tx_queue_full", "bus_off"):
            self._recovered()

    def on_send_refused(self, error_number: int | None, message: str, now_s: float) -> None:
        """A send raised: ``error_number`` is the OSError's errno python-can passes on (None for its own timeout)."""
        self.counts.sends_refused += 1
        if error_number == errno.ENETDOWN:
            self._bus_off(now_s, f"the CAN interface is down ({message})")
            return
        if self.state == "bus_off":
            self._wait_s = min(self._wait_s * 2, MAX_BUS_OFF_PROBE_S)
        else:
            self._set("tx_queue_full")
            self._wait_s = FIRST_QUEUE_WAIT_S if self._wait_s == 0.0 else min(self._wait_s * 2, MAX_QUEUE_WAIT_S)
            self.last_problem = f"the transmit queue is full ({message})"
        self._blocked_until_s = now_s + self._wait_s

    def on_receive_failed(self, message: str, now_s: float) -> None:
        """Receiving raised (the interface went down or away)."""
        self._bus_off(now_s, f"the CAN interface cannot be read ({message})")

    def on_dropped(self) -> None:
        self.counts.frames_dropped += 1

    def _bus_off(self, now_s: float, problem: str) -> None:
        if self.state != "bus_off":
            self.counts.bus_offs += 1
            self._wait_s = FIRST_BUS_OFF_PROBE_S
        self._set("bus_off")
        self.last_problem = problem
        self._blocked_until_s = now_s + self._wait_s

    def _recovered(self) -> None:
        self.controller = "active"
        self._set("active")
        self._wait_s = 0.0
        self._blocked_until_s = 0.0

    def report(self) -> str:
        """One sentence for the gateway's log and status: the state and, when not active, why."""
        if self.state == "active":
            return "CAN bus active"
        dropped = self.counts.frames_dropped
        return f"CAN bus {self.state.replace('_', '-')}: {self.last_problem}; {dropped} frames dropped"
