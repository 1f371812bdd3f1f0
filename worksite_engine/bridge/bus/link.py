"""A bridge node's link to its bus: CanFrame in and out of python-can, paced to the bitrate, with optional
seeded faults on what it sends and a candump ``.log`` of everything it sends and receives."""

from __future__ import annotations

import time
from pathlib import Path

import can

from worksite_engine.bridge.bus.settings import BusSettings, open_bus
from worksite_engine.bridge.bus_health import BusHealth
from worksite_engine.bridge.faults import FaultSettings, FaultyLink
from worksite_engine.bridge.frames import CanFrame

# Tries per frame while the transmit queue is full: the waits (bus_health.py) add up to ~140 ms, then the
# frame is dropped and counted, so a stuck controller never blocks the node's loop for long.
MAX_SEND_TRIES = 6


def frame_bits_worst_case(data_bytes: int) -> int:
    """Bits on the wire of an extended data frame with worst-case bit stuffing (ISO 11898-1).

    67 bits of frame overhead plus the data; the 54 + 8n bits from SOF to the CRC can carry one stuff bit in 4
    at worst: an 8-byte frame is 131 bits unstuffed and 160 at worst, as the issue states.
    """
    return 67 + 8 * data_bytes + (54 + 8 * data_bytes - 1) // 4


class CanLink:
    def __init__(
        self,
        settings: BusSettings,
        faults: FaultSettings | None = None,
        log_path: Path | None = None,
        bus: can.BusABC | None = None,
    ):
        self.settings = settings
        self.bus = bus if bus is not None else open_bus(settings)
        self.faults = FaultyLink(faults) if faults is not None else None
        self._log = can.CanutilsLogWriter(log_path, channel=settings.channel) if log_path is not None else None
        self._free_at_s = 0.0
        self.frames_sent = 0
        self.frames_received = 0
        self.bits_sent = 0
        self.health = BusHealth()  # the controller's state, which the gateway reports

    def _pace(self, bits: int) -> None:
        if not self.settings.pace:
            return
        now = time.perf_counter()
        start = max(now, self._free_at_s)
        self._free_at_s = start + bits / self.settings.bitrate_bit_s
        if start > now:
            time.sleep(start - now)

    def send(self, frame: CanFrame) -> None:
        arriving = self.faults.pass_frame(frame) if self.faults is not None else [frame]
        bits = frame_bits_worst_case(len(frame.data))
        self._pace(bits)  # a lost frame still took its slot on the wire
        self.bits_sent += bits
        for out in arriving:
            message = can.Message(
                arbitration_id=out.arbitration_id,
                data=out.data,
                is_extended_id=True,
                is_rx=False,  # the log marks it T
                timestamp=time.time(),
            )
            if self._transmit(message):
                self.frames_sent += 1
                if self._log is not None:
                    self._log.on_message_received(message)

    def _transmit(self, message: can.Message) -> bool:
        """Hand one frame to the controller, waiting out a full queue; False if it was dropped (bus-off, or the
        queue stayed full for MAX_SEND_TRIES). The transfer's own retransmission recovers a dropped frame."""
        for _ in range(MAX_SEND_TRIES):
            now_s = time.monotonic()
            if not self.health.may_send(now_s):
                if self.health.state == "bus_off":
                    break
                time.sleep(self.health.wait_s(now_s))
            try:
                self.bus.send(message)
            except can.CanError as exc:  # CanOperationError (ENOBUFS, ENETDOWN, "Transmit buffer full"), timeout
                self.health.on_send_refused(exc.error_code, str(exc), time.monotonic())
                continue
            self.health.on_sent()
            return True
        self.health.on_dropped()
        return False

    def send_all(self, frames: list[CanFrame]) -> None:
        for frame in frames:
            self.send(frame)

    def recv(self, timeout_s: float) -> CanFrame | None:
        try:
            message = self.bus.recv(timeout_s)
        except can.CanError as exc:  # the interface went away under us: report it, do not die
            self.health.on_receive_failed(str(exc), time.monotonic())
            time.sleep(timeout_s)
            return None
        if message is not None and message.is_error_frame:
            self.health.on_error_frame(message.arbitration_id, bytes(message.data), time.monotonic())
            return None
        if message is None or not message.is_extended_id or message.is_remote_frame:
            return None
        self.frames_received += 1
        if self._log is not None:
            self._log.on_message_received(message)
        return CanFrame(message.arbitration_id, bytes(message.data), message.timestamp)

    def close(self) -> None:
        if self.faults is not None:
            for held in self.faults.flush():
                self._transmit(
                    can.Message(arbitration_id=held.arbitration_id, data=held.data, is_extended_id=True, is_rx=False)
                )
        if self._log is not None:
            self._log.stop()
        self.bus.shutdown()

    def __enter__(self) -> CanLink:
        return self

    def __exit__(self, *_exc: object) -> None:
        self.close()
