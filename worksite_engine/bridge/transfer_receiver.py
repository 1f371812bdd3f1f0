"""The vehicle's side of a plan transfer: take the manifest, receive the body over TP/ETP, verify, refuse what is
not sound. The body's session is :class:`~worksite_engine.bridge.transport_receiver.BodyReceiver`'s.

Nothing corrupt is accepted: a plan runs only when its reassembled body matches the manifest's
CRC-32 and its MAC under this vehicle's key, its plan id has never been accepted before and its
sequence number is above the one the vehicle runs. :class:`ReceiverMemory` is what must survive a
restart of the vehicle for those last two checks to hold; the vehicle process stores it on disk.
"""

from __future__ import annotations

import zlib
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field

from worksite_engine.bridge import codec
from worksite_engine.bridge.errors import FrameError
from worksite_engine.bridge.frames import CanFrame
from worksite_engine.bridge.manifest import CHUNK_SIZE_B, Manifest, ManifestAssembler, verify
from worksite_engine.bridge.rto import RttEstimator
from worksite_engine.bridge.transfer_codes import ResultCode
from worksite_engine.bridge.transport_frames import ABORT_RESOURCES, PLAN_BODY_PGN, Abort, Parsed, Rts, encode, parse
from worksite_engine.bridge.transport_receiver import BodyReceiver

# Passes that take each packet again after a failed CRC-32 before the vehicle answers BadCrc: each settles every
# packet whose two copies agree, so at a few % of altered frames two passes settle nearly all (decision #872).
MAX_CONFIRM_ROUNDS = 3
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
    body: BodyReceiver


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
        gateway: int | None = None,
        check_payload: PayloadCheck | None = None,
        plan_status: PlanStatus | None = None,
    ):
        self.address = address
        self.key = key
        self.memory = memory
        self.on_accepted = on_accepted
        # Only this source may start, resume or replace a transfer; None (tests of the transport alone): any.
        self.gateway = gateway
        self.check_payload = check_payload
        self.plan_status = plan_status
        self.ignored_frames = 0  # frames for us from an unexpected source
        # (plan id, code), for logs and tests: the latest only, so a flood of forged manifests cannot grow it.
        self.rejections: deque[tuple[int, ResultCode]] = deque(maxlen=REMEMBERED_REJECTIONS)
        self.rejection_count = 0  # every refusal so far, also those the bounded list has let go
        self._assemblers: dict[int, ManifestAssembler] = {}
        self._session: _Session | None = None
        self._peer = gateway or 0
        self._results: dict[tuple[int, int], ResultCode] = {}  # (session tag, mac) -> final answer
        self.rtt = RttEstimator()  # the link's round trip, kept across transfers

    def _frame(self, signals: dict[str, float], peer: int) -> CanFrame:
        return codec.encode(codec.PLAN_TRANSFER, signals, self.address, peer)

    def _result(self, manifest: Manifest, code: ResultCode, peer: int, final: bool = True) -> CanFrame:
        # A damaged transfer may be sent again, and the held plan's answer follows its run; other refusals are final.
        if final and code not in (ResultCode.BAD_CRC, ResultCode.ACCEPTED):
            self._results[(manifest.session_tag, manifest.mac)] = code
        if code not in (ResultCode.ACCEPTED, ResultCode.STARTED):
            self.rejections.append((manifest.plan_id, code))
            self.rejection_count += 1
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
        if (frame.arbitration_id >> 8) & 0xFF != self.address:
            return []
        foreign = self.gateway is not None and frame.arbitration_id & 0xFF != self.gateway
        transport = parse(frame)
        if transport is not None:
            if foreign:  # another node's body frames never reach a session of ours
                self.ignored_frames += 1
                return []
            return self._on_transport(transport, now_s)
        if (frame.arbitration_id >> 16) & 0x1FF != 0xEF:
            return []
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

    def _on_transport(self, transport: Parsed, now_s: float) -> list[CanFrame]:
        session, rts = self._session, transport.message
        if isinstance(rts, Rts):
            if session is None or transport.source != self._peer:
                # A frame of its manifest was lost (or comes late): the abort has the gateway open again at once,
                # rather than after its timeout.
                return [encode(Abort(ABORT_RESOURCES, rts.pgn), transport.kind, self.address, transport.source)]
            return self._on_rts(session, transport, now_s)
        if session is None or transport.source != self._peer or transport.kind != session.body.kind:
            return []
        out = session.body.on_message(transport.message, now_s)
        return out + self._finish(session, now_s) if session.body.complete else out

    def _on_rts(self, session: _Session, transport: Parsed, now_s: float) -> list[CanFrame]:
        rts = transport.message
        assert isinstance(rts, Rts)
        if rts.pgn != PLAN_BODY_PGN or rts.size_b != session.body.size_b or transport.kind != session.body.kind:
            # Not the body this manifest states: refuse the connection (the originator may resume with the right one).
            return [encode(Abort(ABORT_RESOURCES, rts.pgn), transport.kind, self.address, transport.source)]
        return session.body.on_rts(now_s)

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
            # A new transfer replaces an unfinished one. The body is the padded payload: chunk count x chunk size.
            size_b = manifest.chunk_count * manifest.chunk_size_b
            session = self._session = _Session(manifest, BodyReceiver(size_b, self.address, peer, self.rtt))
        return []  # the RTS that follows opens the body's session

    def _finish(self, session: _Session, now_s: float) -> list[CanFrame]:
        """The whole body is in: EOMA closes the transport's session, then the verdict on the plan."""
        manifest, eoma = session.manifest, session.body.eoma()
        body = session.body.body()
        if zlib.crc32(body) != manifest.payload_crc32 and session.body.confirm_rounds < MAX_CONFIRM_ROUNDS:
            return session.body.confirm(now_s)
        self._session = None
        failed = verify(manifest, body, self.key)
        if failed is not None:
            code = ResultCode.BAD_CRC if failed == "crc" else ResultCode.BAD_MAC
            return [eoma, self._result(manifest, code, self._peer)]
        if self.check_payload is not None:
            try:
                self.check_payload(body)
            except FrameError:  # e.g. made for another gateway address: refused, and the vehicle keeps serving
                return [eoma, self._result(manifest, ResultCode.BAD_PAYLOAD, self._peer)]
        self.memory.remember(manifest)
        self.on_accepted(manifest, body)
        return [eoma, self._result(manifest, ResultCode.ACCEPTED, self._peer)]

    def on_tick(self, now_s: float) -> list[CanFrame]:
        """The body's timers: a CTS unanswered for an RTO is sent again, overdue packets are asked for."""
        return [] if self._session is None else self._session.body.on_tick(now_s)
