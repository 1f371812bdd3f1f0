"""A python-can bus that fails the way SocketCAN does, for the link's bus-off, error-passive and ENOBUFS paths.

There is no vcan here (``ip link add type vcan`` says "Unknown device type"), so this wraps a real
``virtual`` bus and raises what python-can's socketcan interface raises: ``CanOperationError("Failed to
transmit: No buffer space available", 105)`` from a full transmit queue (its ``_send_once``), and error
frames as the kernel delivers them (``is_error_frame``, the error class in the identifier, the controller
status in data[1]; linux/can/error.h). Frames still cross the virtual bus for real.
"""

from __future__ import annotations

import errno
import os
from collections import deque
from typing import Any

import can

from worksite_engine.bridge.bus_health import (
    CAN_ERR_BUSOFF,
    CAN_ERR_CRTL,
    CAN_ERR_CRTL_ACTIVE,
    CAN_ERR_CRTL_TX_PASSIVE,
    CAN_ERR_RESTARTED,
)


class FaultInjectingBus(can.BusABC):
    def __init__(self, channel: str, **kwargs: Any) -> None:
        self._inner = can.Bus(interface="virtual", channel=channel)
        self._injected: deque[can.Message] = deque()
        self.refuse_sends = 0  # the next this many sends raise ENOBUFS
        self.off = False  # bus-off: every send raises ENOBUFS (nothing leaves the controller)
        self.sent = 0
        super().__init__(channel=channel, **kwargs)

    def _error_frame(self, error_class: int, status: int = 0) -> None:
        data = bytes((0, status, 0, 0, 0, 0, 0, 0))
        self._injected.append(can.Message(arbitration_id=error_class, is_error_frame=True, data=data, dlc=8))

    def bus_off(self) -> None:
        self.off = True
        self._error_frame(CAN_ERR_BUSOFF)

    def restart(self) -> None:
        self.off = False
        self._error_frame(CAN_ERR_RESTARTED)

    def error_passive(self) -> None:
        self._error_frame(CAN_ERR_CRTL, CAN_ERR_CRTL_TX_PASSIVE)

    def error_active(self) -> None:
        self._error_frame(CAN_ERR_CRTL, CAN_ERR_CRTL_ACTIVE)

    def send(self, msg: can.Message, timeout: float | None = None) -> None:
        if self.off or self.refuse_sends > 0:
            self.refuse_sends = max(self.refuse_sends - 1, 0)
            raise can.CanOperationError(f"Failed to transmit: {os.strerror(errno.ENOBUFS)}", errno.ENOBUFS)
        self._inner.send(msg, timeout)
        self.sent += 1

    def _recv_internal(self, timeout: float | None) -> tuple[can.Message | None, bool]:
        if self._injected:
            return self._injected.popleft(), False
        return self._inner.recv(timeout), False

    def shutdown(self) -> None:
        self._inner.shutdown()
        super().shutdown()
