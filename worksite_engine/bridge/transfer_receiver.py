"""The vehicle's side of a plan transfer: grant windows, ack, nack gaps, verify, refuse what is not sound.

Nothing corrupt is accepted: a plan runs only when its reassembled body matches the manifest's
CRC-32 and its MAC under this vehicle's key, its plan id has never been accepted before and its
sequence number is above the one the vehicle runs. :class:`ReceiverMemory` is what must survive a
restart of the vehicle for those last two checks to hold; the vehicle process stores it on disk.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field

from worksite_engine.bridge import codec
from worksite_engine.bridge.errors import FrameError
from worksite_engine.bridge.frames import CanFrame
from worksite_engine.bridge.manifest import CHUNK_SIZE_B, Manifest, ManifestAssembler, verify
from worksite_engine.bridge.transfer_codes import ResultCode

# Chunks granted per Ack: 32 chunks at 250 kbit/s are ~20 ms of bus. A new Ack goes out each half window,
# so the sender never waits for credit and one lost Ack costs nothing (decision #308).
DEFAULT_WINDOW = 32
MAX_CHUNKS = 16_384  # 80 kB: a cycle plan at 10 Hz is ~6 kB; more is a manifest error, not a plan
REMEMBERED_PLAN_IDS = 4096
REMEMBERED_REJECTIONS = 1024


@dataclass
class ReceiverMemory:
    """What a vehicle remembers across restarts: replay and staleness protection."""

    last_sequence: int = -1
    accepted_plan_ids: list[int] = field(default_factory=list)
    current_plan_id: int | None = None
    current_mac: int | None = None

    def remember(self, manifest: Manifest) -> None:
        self.last_sequence = manifest.sequence
        self.accepted_plan_ids = [*self.accepted_plan_ids, manifest.plan_id][-REMEMBERED_PLAN_IDS:]
        self.current_plan_id = manifest.plan_id
        self.current_mac = manifest.mac


@dataclass
class _Session:
    manifest: Manifest
    chunks: dict[int, bytes] = field(default_factory=dict)
    next_chunk: int = 0  # cumulative
    granted_end: int = 0
    highest_seen: int = -1
    last_progress_s: float = 0.0
    quiet_acks: int = 0


AcceptedPlan = Callable[[Manifest, bytes], None]
# Raises FrameError if a verified body is no plan this vehicle can run (its setpoints fail their checksums).
PayloadCheck = Callable[[bytes], object]
# The answer for the plan the vehicle holds: Accepted (preparing), Started, NotRun or Held.
PlanStatus = Callable[[int], ResultCode]


class PlanReceiver:
    def __init__(
        self,
        address: int,
        key: bytes,
        memory: ReceiverMemory,
        on_accepted: AcceptedPlan,
        window: int = DEFAULT_WINDOW,
        # Quiet time before asking again: ~75 frame times at 250 kbit/s (decision #309).
        idle_ack_s: float = 0.05,
        max_idle_acks: int = 20,
        gateway: int | None = None,
        check_payload: PayloadCheck | None = None,
        plan_status: PlanStatus | None = None,
    ):
        self.address = address
        self.key = key
        self.memory = memory
        self.on_accepted = on_accepted
        self.window = window
        self.idle_ack_s = idle_ack_s
        self.max_idle_acks = max_idle_acks
        # Only this source may start, resume or replace a transfer; None (tests of the transport alone): any.
        self.gateway = gateway
        self.check_payload = check_payload
        self.plan_status = plan_status
        self.ignored_frames = 0  # frames for us from an unexpected source
        # (plan id, code), for logs and tests: the latest only, so a flood of forged manifests cannot grow it.
        self.rejections: deque[tuple[int, ResultCode]] = deque(maxlen=REMEMBERED_REJECTIONS)
        self._assemblers: dict[int, ManifestAssembler] = {}
        self._session: _Session | None = None
        self._peer = gateway or 0
        self._results: dict[tuple[int, int], ResultCode] = {}  # (session tag, mac) -> final answer

    def _frame(self, signals: dict[str, float], peer: int) -> CanFrame:
        return codec.encode(codec.PLAN_TRANSFER, signals, self.address, peer)

    def _ack(self, session: _Session, now_s: float) -> CanFrame:
        session.granted_end = min(session.next_chunk + self.window, session.manifest.chunk_count)
        session.last_progress_s = now_s
        return self._frame(
            {
                "Function": codec.ACK,
                "AckSessionTag": session.manifest.session_tag,
                "AckNextChunk": session.next_chunk,
                "AckWindow": self.window,
            },
            self._peer,
        )

    def _result(self, manifest: Manifest, code: ResultCode, peer: int, final: bool = True) -> CanFrame:
        # A damaged transfer may be sent again, and the held plan's answer follows its run; other refusals are final.
        if final and code not in (ResultCode.BAD_CRC, ResultCode.ACCEPTED):
            self._results[(manifest.session_tag, manifest.mac)] = code
        if code not in (ResultCode.ACCEPTED, ResultCode.STARTED):
            self.rejections.append((manifest.plan_id, code))
        return self._frame(
            {
                "Function": codec.RESULT,
                "ResSessionTag": manifest.session_tag,
                "ResCode": int(code),
                "ResPlanId": manifest.plan_id,
            },
            peer,
        )

    def on_frame(self, frame: CanFrame, now_s: float) -> list[CanFrame]:
        pgn_format = (frame.arbitration_id >> 16) & 0xFF
        if pgn_format != 0xEF or (frame.arbitration_id >> 8) & 0xFF != self.address:
            return []
        session = self._session
        foreign = self.gateway is not None and frame.arbitration_id & 0xFF != self.gateway
        if (frame.arbitration_id >> 24) & 0x1:  # data page 1: a chunk
            if foreign:
                self.ignored_frames += 1
                return []
            return [] if session is None else self._on_chunk(session, frame, now_s)
        try:
            decoded = codec.decode(frame)
        except FrameError:
            return []
        function = decoded.function
        if function not in codec.MANIFESTS:
            return []
        assembler = self._assemblers.setdefault(decoded.source, ManifestAssembler())
        manifest = assembler.add(int(function), decoded.signals)
        if manifest is None:
            return []
        if foreign:
            # Never a session of ours: answer so a misconfigured gateway hears why, and change nothing.
            self.ignored_frames += 1
            self._assemblers.pop(decoded.source, None)
            return [self._result(manifest, ResultCode.WRONG_SOURCE, decoded.source, final=False)]
        return self._on_manifest(manifest, decoded.source, now_s)

    def _on_manifest(self, manifest: Manifest, peer: int, now_s: float) -> list[CanFrame]:
        if not manifest.authentic(self.key):
            # Forged or made under another key: it may not start, resume or replace a transfer (secure.py).
            # One copying the running transfer's tag gets no answer, which the real sender would take as its own.
            if self._session is not None and self._session.manifest.session_tag == manifest.session_tag:
                return []
            return [self._result(manifest, ResultCode.BAD_AUTH, peer, final=False)]
        if manifest.plan_id == self.memory.current_plan_id and manifest.mac == self.memory.current_mac:
            # The plan we hold, again (a lost answer, a restarted gateway): how it stands.
            status = self.plan_status(manifest.plan_id) if self.plan_status is not None else ResultCode.ACCEPTED
            return [self._result(manifest, status, peer, final=False)]
        known = self._results.get((manifest.session_tag, manifest.mac))
        if known is not None:
            return [self._result(manifest, known, peer)]  # the answer was lost: say it again
        if manifest.plan_id in self.memory.accepted_plan_ids:
            return [self._result(manifest, ResultCode.REPLAYED_PLAN, peer)]
        if manifest.sequence <= self.memory.last_sequence:
            return [self._result(manifest, ResultCode.STALE_SEQUENCE, peer)]
        if manifest.chunk_size_b != CHUNK_SIZE_B or not 1 <= manifest.chunk_count <= MAX_CHUNKS:
            return [self._result(manifest, ResultCode.BAD_MANIFEST, peer)]
        self._peer = peer
        session = self._session
        if session is None or session.manifest != manifest:
            session = self._session = _Session(manifest)  # a new transfer replaces an unfinished one
        session.quiet_acks = 0
        return [self._ack(session, now_s)]  # resume: the Ack names our progress

    def _on_chunk(self, session: _Session, frame: CanFrame, now_s: float) -> list[CanFrame]:
        try:
            decoded = codec.decode(frame, data_id=session.manifest.session_tag)
        except FrameError:
            return []  # altered, or a chunk of another transfer
        index = int(decoded.signals["ChunkIndex"])
        if index >= session.manifest.chunk_count or index in session.chunks or index < session.next_chunk:
            return []
        session.chunks[index] = int(decoded.signals["ChunkData"]).to_bytes(CHUNK_SIZE_B, "little")
        out: list[CanFrame] = []
        if index > session.highest_seen + 1:
            out.append(self._nack(session, max(session.highest_seen + 1, session.next_chunk), index))
        session.highest_seen = max(session.highest_seen, index)
        while session.next_chunk in session.chunks:
            session.next_chunk += 1
            session.last_progress_s = now_s
            session.quiet_acks = 0
        if session.next_chunk == session.manifest.chunk_count:
            return out + [self._finish(session)]
        if session.next_chunk >= session.granted_end - self.window // 2:
            out.append(self._ack(session, now_s))  # new credit before the sender runs dry
        return out

    def _nack(self, session: _Session, first: int, end: int) -> CanFrame:
        return self._frame(
            {
                "Function": codec.NACK,
                "NackSessionTag": session.manifest.session_tag,
                "NackFirstMissing": first,
                "NackMissingCount": min(end - first, 255),
            },
            self._peer,
        )

    def _finish(self, session: _Session) -> CanFrame:
        manifest = session.manifest
        body = b"".join(session.chunks[k] for k in range(manifest.chunk_count))
        self._session = None
        failed = verify(manifest, body, self.key)
        if failed is not None:
            return self._result(manifest, ResultCode.BAD_CRC if failed == "crc" else ResultCode.BAD_MAC, self._peer)
        if self.check_payload is not None:
            try:
                self.check_payload(body)
            except FrameError:  # e.g. made for another gateway address: refused, and the vehicle keeps serving
                return self._result(manifest, ResultCode.BAD_PAYLOAD, self._peer)
        self.memory.remember(manifest)
        self.on_accepted(manifest, body)
        return self._result(manifest, ResultCode.ACCEPTED, self._peer)

    def on_tick(self, now_s: float) -> list[CanFrame]:
        """When chunks stop coming, ask again for each missing run of the granted window, and renew the credit.

        The wait doubles with each quiet repeat, so a vehicle whose gateway has gone does not keep the bus busy.
        """
        session = self._session
        if session is None or session.quiet_acks >= self.max_idle_acks:
            return []
        if now_s - session.last_progress_s < self.idle_ack_s * 2 ** min(session.quiet_acks, 4):
            return []
        session.quiet_acks += 1
        session.last_progress_s = now_s
        missing = [k for k in range(session.next_chunk, session.granted_end) if k not in session.chunks]
        runs: list[list[int]] = []
        for k in missing:
            if runs and runs[-1][1] == k:
                runs[-1][1] = k + 1
            else:
                runs.append([k, k + 1])
        # The nacks are the credit too: an Ack before them would have the sender send a run it then sends again.
        return [self._nack(session, first, end) for first, end in runs[:4]] or [self._ack(session, now_s)]
