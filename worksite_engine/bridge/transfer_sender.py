"""The gateway's side of a plan transfer: the manifest, then the body over TP/ETP as the vehicle's CTSs ask.

Pure and clocked by the caller: :meth:`PlanSender.start`, :meth:`on_frame` and :meth:`on_tick`
take the time in seconds and return the frames to send.

- The manifest (six PlanTransfer frames) and the transport's RTS go together; the vehicle answers
  the RTS with a CTS once the manifest is whole (:mod:`~worksite_engine.bridge.transport_sender`).
- The vehicle paces the body: each CTS asks for a batch, and asks again for what is overdue.
- A silence beyond the measured round trip's RTO (RFC 6298) resends the manifest and the RTS, which
  is also the resume handshake: the vehicle answers with a CTS from its first missing packet, or with
  its Result if the plan is already in, so a transfer continues after a link loss or a gateway restart.
  Timeouts back off exponentially; after ``max_attempts`` of them in a row the transfer fails with a reason.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

from worksite_engine.bridge import codec
from worksite_engine.bridge.errors import FrameError
from worksite_engine.bridge.frames import CanFrame
from worksite_engine.bridge.manifest import Manifest, manifest_frames
from worksite_engine.bridge.transfer_codes import TRANSFERRED_CODES, ResultCode, reason_for
from worksite_engine.bridge.transport_frames import PACKET_DATA_B, Abort, parse
from worksite_engine.bridge.transport_sender import BodySender

SenderState = Literal["sending", "delivered", "failed"]


@dataclass(frozen=True)
class SenderConfig:
    max_attempts: int = 8  # timeouts in a row without progress before the delivery fails
    max_crc_failures: int = 3  # whole transfers the vehicle found damaged before the delivery fails
    # Refusals of the manifest's MAC (or source) with no ack between them before the delivery fails: a forger
    # cannot stop a delivery with them, since the vehicle acks our real manifest in between (issue 26).
    max_auth_refusals: int = 3


class PlanSender:
    def __init__(
        self, manifest: Manifest, body: bytes, source: int, destination: int, config: SenderConfig | None = None
    ):
        self.manifest = manifest
        self.body = body
        self.source = source
        self.destination = destination
        self.config = config or SenderConfig()
        self.state: SenderState = "sending"
        self.reason = ""
        self.attempts = 0  # transfer attempts: the first, then one per timeout
        self.frames_sent = 0
        self.crc_failures = 0
        self.transport = BodySender(body, source, destination)
        self._deadline_s = 0.0
        self._timeouts_in_row = 0
        self.result_code: int | None = None  # the vehicle's last Result for this plan
        self._auth_refusals = 0

    @property
    def done(self) -> bool:
        return self.state != "sending"

    @property
    def acked_chunks(self) -> int:
        """Progress in the manifest's chunks (the body's 5-byte units the service counts)."""
        if self.state == "delivered":
            return self.manifest.chunk_count
        acked_b = min(self.transport.acked_packets * PACKET_DATA_B, len(self.body))
        return acked_b // self.manifest.chunk_size_b

    @property
    def chunks_sent(self) -> int:
        """Data packets sent (7 bytes each)."""
        return self.transport.packets_sent

    @property
    def chunks_retransmitted(self) -> int:
        """Data packets sent more than once."""
        return self.transport.packets_retransmitted

    @property
    def packets_total(self) -> int:
        return self.transport.total_packets

    def start(self, now_s: float) -> list[CanFrame]:
        """Begin (or, after a restart, resume) the transfer: the manifest and the RTS."""
        self.attempts += 1
        return self._open(now_s, retry=False)

    def _open(self, now_s: float, retry: bool) -> list[CanFrame]:
        frames = manifest_frames(self.manifest, self.source, self.destination)
        frames.append(self.transport.rts(now_s, len(frames), retry))
        return self._sent(frames, now_s)

    def _sent(self, frames: list[CanFrame], now_s: float) -> list[CanFrame]:
        self.frames_sent += len(frames)
        departure_s = now_s + len(frames) * self.transport.frame_time_s
        # The vehicle answers within a round trip of the last frame, or, when a batch's tail was lost, once the
        # tail is overdue: the RTO plus the vehicle's own allowance for a late frame.
        self._deadline_s = max(self.transport.departure_s(now_s), departure_s) + self._wait_s()
        return frames

    def _wait_s(self) -> float:
        """The fallback's wait: the RTO and a late frame's allowance, never below the initial RTO. The vehicle's
        own timers (a CTS again, overdue packets) mend a lost frame sooner; this one only finds a lost EOMA or
        Result and a vehicle gone, and must not fire while a starved host merely delays the vehicle's CTS."""
        rtt = self.transport.rtt
        return max(rtt.rto_s, rtt.initial_rto_s) + rtt.allowance_s

    def on_sent(self, now_s: float) -> None:
        """The link has sent what this returned (its pacing blocks): the answer's wait counts from now if that is
        later than the frames' paced estimate, as on a busy host."""
        if self.done:
            return
        self._deadline_s = max(self._deadline_s, now_s + self._wait_s())
        self.transport.left(now_s)

    def on_frame(self, frame: CanFrame, now_s: float) -> list[CanFrame]:
        if self.done or frame.arbitration_id & 0xFF != self.destination:
            return []
        transport = parse(frame)
        if transport is not None:
            if transport.destination != self.source or transport.kind != self.transport.kind:
                return []
            if isinstance(transport.message, Abort) and self.transport.awaiting_cts:
                # The vehicle cannot take the RTS (a manifest frame was lost): open again now, not after a timeout.
                return self._again(now_s, backoff=False)
            answer = self.transport.on_message(transport.message, now_s)
            if answer is None:
                return []
            self._timeouts_in_row = 0
            self._auth_refusals = 0  # the vehicle took our manifest: refusals before were a forger's
            frames = self._sent(answer, now_s)
            if self.transport.end_of_message:
                # The vehicle sends its Result right behind the EOMA: one missing after a late frame's allowance
                # was lost, and the manifest again fetches it (the vehicle repeats a final answer).
                self._deadline_s = now_s + self.transport.rtt.allowance_s
            return frames
        try:
            decoded = codec.decode(frame)
        except FrameError:
            return []  # altered or foreign: as if lost
        if decoded.name != codec.PLAN_TRANSFER or decoded.destination != self.source:
            return []
        signals = decoded.signals
        if (
            decoded.function == codec.RESULT
            and int(signals["ResSessionTag"]) == self.manifest.session_tag
            and int(signals["ResPlanId"]) == self.manifest.plan_id
        ):
            return self._on_result(int(signals["ResCode"]), now_s)
        return []

    def _on_result(self, code: int, now_s: float) -> list[CanFrame]:
        self.result_code = code
        if code in (ResultCode.BAD_AUTH, ResultCode.WRONG_SOURCE):
            # Answers anyone can draw from the vehicle with a forged manifest (or a vehicle on a cross-talking
            # bus): final only when our own manifest draws nothing else, several times in a row.
            self._auth_refusals += 1
            if self._auth_refusals < self.config.max_auth_refusals:
                return []
        if code in TRANSFERRED_CODES:
            self.state = "delivered"
        elif code == ResultCode.BAD_CRC and self.crc_failures + 1 < self.config.max_crc_failures:
            # Damage that CAN's own CRC and the radio's missed: send the whole plan again.
            self.crc_failures += 1
            self.attempts += 1
            self.transport = BodySender(self.body, self.source, self.destination, rtt=self.transport.rtt)
            return self._open(now_s, retry=False)
        else:
            self.state = "failed"
            self.reason = reason_for(code)
        return []

    def on_tick(self, now_s: float) -> list[CanFrame]:
        if self.done or now_s < self._deadline_s:
            return []
        return self._again(now_s, backoff=True)

    def _again(self, now_s: float, backoff: bool) -> list[CanFrame]:
        """Open again (the vehicle's answer, a CTS or its Result, says what comes next), or fail after
        ``max_attempts`` in a row without an answer."""
        self._timeouts_in_row += 1
        if self._timeouts_in_row >= self.config.max_attempts:
            self.state = "failed"
            self.reason = (
                f"no answer from the vehicle at address 0x{self.destination:02X} after {self._timeouts_in_row} tries; "
                f"{self.acked_chunks} of {self.manifest.chunk_count} chunks acked"
            )
            return []
        self.attempts += 1
        if backoff:
            self.transport.rtt.backoff()
        return self._open(now_s, retry=True)
