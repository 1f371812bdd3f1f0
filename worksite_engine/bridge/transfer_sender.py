"""The gateway's side of a plan transfer: manifest, then chunks under the vehicle's window.

Pure and clocked by the caller: :meth:`PlanSender.start`, :meth:`on_frame` and :meth:`on_tick`
take the time in seconds and return the frames to send. Flow control follows J1939-21's
connection mode in spirit (the receiver grants a window, as CTS does) with a 16-bit chunk index:

- Ack(next, window): cumulative, every chunk below ``next`` has arrived; send up to ``next + window``.
  The vehicle acks each half window, so credit arrives before the sender runs out of it.
- Nack(first, count): those chunks are missing (a gap, or the vehicle heard nothing for a while); resend them
  now. Retransmission is selective: only what a nack names goes again.
- A timeout without progress resends the manifest, which is also the resume handshake: the vehicle
  answers with an Ack at its own progress, so a transfer continues from the last acked chunk after a
  link loss or a gateway restart. Timeouts back off exponentially; after ``max_attempts`` of them in a
  row the transfer fails with a reason.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

from worksite_engine.bridge import codec
from worksite_engine.bridge.errors import FrameError
from worksite_engine.bridge.frames import CanFrame
from worksite_engine.bridge.manifest import Manifest, manifest_frames
from worksite_engine.bridge.transfer_codes import TRANSFERRED_CODES, ResultCode, reason_for

SenderState = Literal["sending", "delivered", "failed"]


@dataclass(frozen=True)
class SenderConfig:
    # First timeout: a window of 16 chunks at 250 kbit/s takes ~10 ms on the wire; 0.25 s leaves room for a
    # wireless gateway's latency (the report measured < 100 ms, section 2.1.4.4) both ways.
    ack_timeout_s: float = 0.25
    backoff: float = 2.0  # each timeout in a row doubles the wait (decision #309)
    max_timeout_s: float = 4.0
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
        self.acked_chunks = 0  # cumulative: chunks below this index have arrived
        self.attempts = 0  # transfer attempts: the first, then one per timeout
        self.chunks_sent = 0
        self.chunks_retransmitted = 0
        self.frames_sent = 0
        self._next_to_send = 0
        self._window_end = 0
        self._sent: set[int] = set()
        self._timeout_s = self.config.ack_timeout_s
        self._deadline_s = 0.0
        self._timeouts_in_row = 0
        self._handshake = False  # a manifest went out and no ack came back yet
        self.crc_failures = 0
        self.result_code: int | None = None  # the vehicle's last Result for this plan
        self._auth_refusals = 0

    @property
    def done(self) -> bool:
        return self.state != "sending"

    def start(self, now_s: float) -> list[CanFrame]:
        """Begin (or, after a restart, resume) the transfer: send the manifest."""
        self.attempts += 1
        return self._manifest(now_s)

    def _manifest(self, now_s: float) -> list[CanFrame]:
        self._deadline_s = now_s + self._timeout_s
        self._handshake = True
        frames = manifest_frames(self.manifest, self.source, self.destination)
        self.frames_sent += len(frames)
        return frames

    def _chunk(self, index: int) -> CanFrame:
        size = self.manifest.chunk_size_b
        data = int.from_bytes(self.body[index * size : (index + 1) * size], "little")
        if index in self._sent:
            self.chunks_retransmitted += 1
        self._sent.add(index)
        self.chunks_sent += 1
        self.frames_sent += 1
        return codec.encode(
            codec.PLAN_CHUNK,
            {"ChunkIndex": index, "ChunkData": data},
            self.source,
            self.destination,
            data_id=self.manifest.session_tag,
        )

    def _fill_window(self) -> list[CanFrame]:
        frames = []
        end = min(self._window_end, self.manifest.chunk_count)
        while self._next_to_send < end:
            frames.append(self._chunk(self._next_to_send))
            self._next_to_send += 1
        return frames

    def _progress(self, now_s: float) -> None:
        self._timeouts_in_row = 0
        self._timeout_s = self.config.ack_timeout_s
        self._deadline_s = now_s + self._timeout_s

    def on_frame(self, frame: CanFrame, now_s: float) -> list[CanFrame]:
        if self.done or frame.arbitration_id & 0xFF != self.destination:
            return []
        try:
            decoded = codec.decode(frame)
        except FrameError:
            return []  # altered or foreign: as if lost
        if decoded.name != codec.PLAN_TRANSFER or decoded.destination != self.source:
            return []
        signals = decoded.signals
        function = decoded.function
        tag = self.manifest.session_tag
        if function == codec.ACK and int(signals["AckSessionTag"]) == tag:
            return self._on_ack(int(signals["AckNextChunk"]), int(signals["AckWindow"]), now_s)
        if function == codec.NACK and int(signals["NackSessionTag"]) == tag:
            first = int(signals["NackFirstMissing"])
            end = min(first + int(signals["NackMissingCount"]), self.manifest.chunk_count)
            self._deadline_s = now_s + self._timeout_s
            resent = [self._chunk(k) for k in range(max(first, self.acked_chunks), end)]
            self._window_end = max(self._window_end, end)  # asked for: within the vehicle's credit
            if first > self._next_to_send:
                return resent  # a resumed transfer's nack before its ack: send what was asked, no more
            self._next_to_send = max(self._next_to_send, end)
            return resent + self._fill_window()
        if (
            function == codec.RESULT
            and int(signals["ResSessionTag"]) == tag
            and int(signals["ResPlanId"]) == self.manifest.plan_id
        ):
            code = int(signals["ResCode"])
            self.result_code = code
            if code in (ResultCode.BAD_AUTH, ResultCode.WRONG_SOURCE):
                # Answers anyone can draw from the vehicle with a forged manifest (or a vehicle on a cross-talking
                # bus): final only when our own manifest draws nothing else, several times in a row.
                self._auth_refusals += 1
                if self._auth_refusals < self.config.max_auth_refusals:
                    return []
            if code in TRANSFERRED_CODES:
                self.state = "delivered"
                self.acked_chunks = self.manifest.chunk_count
            elif code == ResultCode.BAD_CRC and self.crc_failures + 1 < self.config.max_crc_failures:
                # Damage the chunks' CRC-8 missed: send the whole plan again.
                self.crc_failures += 1
                self.attempts += 1
                self.acked_chunks = self._next_to_send = self._window_end = 0
                return self._manifest(now_s)
            else:
                self.state = "failed"
                self.reason = reason_for(code)
        return []

    def _on_ack(self, next_chunk: int, window: int, now_s: float) -> list[CanFrame]:
        if next_chunk > self.manifest.chunk_count:
            return []
        if next_chunk < self.acked_chunks:
            if not self._handshake:
                return []  # a late ack
            # The answer to our manifest is below what was acked: the vehicle restarted and lost the chunks.
            self.acked_chunks = self._next_to_send = self._window_end = next_chunk
        self._handshake = False
        self._auth_refusals = 0
        if next_chunk > self.acked_chunks or next_chunk + window > self._window_end:
            self._progress(now_s)
        # Lost chunks are named by the vehicle's nacks; an ack only moves the base and the credit.
        self.acked_chunks = next_chunk
        self._next_to_send = max(self._next_to_send, next_chunk)
        self._window_end = max(self._window_end, next_chunk + window)
        return self._fill_window()

    def on_tick(self, now_s: float) -> list[CanFrame]:
        if self.done or now_s < self._deadline_s:
            return []
        self._timeouts_in_row += 1
        if self._timeouts_in_row >= self.config.max_attempts:
            self.state = "failed"
            self.reason = (
                f"no answer from the vehicle at address 0x{self.destination:02X} after {self._timeouts_in_row} tries; "
                f"{self.acked_chunks} of {self.manifest.chunk_count} chunks acked"
            )
            return []
        self.attempts += 1
        self._timeout_s = min(self._timeout_s * self.config.backoff, self.config.max_timeout_s)
        return self._manifest(now_s)  # the vehicle's answer (ack, nacks) says what to send again
