"""The vehicle's whole protocol, pure: frames in, frames out, the clock passed in (issue 26).

:class:`VehicleProtocol` is what ``worksite vehicle`` runs behind its bus (``bus/vehicle_process.py``
does the I/O, the simulation thread and the state file). It takes:

- plans (:class:`~worksite_engine.bridge.transfer_receiver.PlanReceiver`), only from its gateway's
  address, with the manifest's own MAC checked before it may start or replace a transfer;
- commands (RunPlan, Stop, StartStream), each a ``Command`` and a ``CommandAuth`` with a fresh
  freshness value under the vehicle's key; QueryPlan, which moves nothing, needs no MAC;
- live setpoints, each with its ``SetpointAuth``, acted on only while streaming after an authenticated
  StartStream.

Every refusal of a frame from the gateway, or of a manifest or command from anyone, answers with a
``Result`` whose code says why; frames for other nodes are not ours and are left alone. The run state
(:mod:`~worksite_engine.bridge.run_state`) latches every stop. Nothing here raises on a frame: a
frame that does not decode is a ``BadFrame`` refusal.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from api_schemas.can_bridge import VehicleStateFile
from worksite_engine.bridge import codec
from worksite_engine.bridge.codec import Decoded
from worksite_engine.bridge.errors import FrameError
from worksite_engine.bridge.frames import CanFrame
from worksite_engine.bridge.manifest import Manifest
from worksite_engine.bridge.run_state import MOVING_STATES, RunState
from worksite_engine.bridge.secure import (
    FRESHNESS_MAX,
    command_mac,
    macs_equal,
    reconstruct_freshness,
    setpoint_mac,
    sync_frame,
)
from worksite_engine.bridge.setpoints import Setpoint, decode_payload
from worksite_engine.bridge.streaming import DEFAULT_STREAM_TIMEOUT_S, StreamWatchdog
from worksite_engine.bridge.transfer_codes import TRANSFERRED_CODES, ResultCode
from worksite_engine.bridge.transfer_receiver import PlanReceiver, ReceiverMemory
from worksite_engine.bridge.transport_frames import ETP_CM, ETP_DT, TP_CM, TP_DT

RUN_PLAN, STOP, START_STREAM, QUERY_PLAN = 1, 2, 3, 4  # the DBC's CmdCode values
# Freshness values are reserved on disk in blocks: one write per 1,024 accepted (100 s of a 10 Hz stream),
# and after a restart everything up to the reserved value counts as used (decision #861).
FRESHNESS_BLOCK = 1024
# The control loop's own watchdog: a loop that stalls this long (the process frozen, the host overloaded)
# while the machine moves stops it. Five setpoint periods at 10 Hz (decision #862).
LOOP_WATCHDOG_S = 0.5
# The PDU-format bytes of the body's transport (J1939-21 TP, ISO 11783-3 ETP), which the receiver takes.
TRANSPORT_PFS = frozenset(pgn >> 8 for pgn in (TP_CM, TP_DT, ETP_CM, ETP_DT))


@dataclass(frozen=True)
class HeldPlan:
    manifest: Manifest
    body: bytes
    rate_hz: int
    setpoints: list[Setpoint]


@dataclass
class ProtocolCounts:
    """What the vehicle did with what it heard, for logs, tests and the fuzz bench."""

    refusals: dict[int, int] = field(default_factory=dict)  # result code -> count
    ignored_foreign: int = 0  # frames for us from an unexpected source, not acted on
    setpoints_acted: int = 0
    commands_acted: int = 0

    def refused(self, code: ResultCode) -> None:
        self.refusals[int(code)] = self.refusals.get(int(code), 0) + 1


class VehicleProtocol:
    def __init__(
        self,
        address: int,
        gateway: int,
        key: bytes,
        saved: VehicleStateFile | None = None,
        stream_timeout_s: float = DEFAULT_STREAM_TIMEOUT_S,
        idle_engine_speed_rad_s: float = 0.0,
    ):
        self.address = address
        # Plans keep the address they were made for (their payload's checksums cover it), also after an
        # address claim moved this vehicle (issue 26's J1939 manners).
        self.payload_address = address
        self.gateway = gateway
        self.key = key
        saved = saved or VehicleStateFile()
        self.memory = ReceiverMemory(
            saved.last_sequence, list(saved.accepted_plan_ids), saved.current_plan_id, saved.current_mac
        )
        self.receiver = PlanReceiver(
            address,
            key,
            self.memory,
            self._accepted,
            gateway=gateway,
            check_payload=self._read_payload,
            plan_status=self._plan_status,
        )
        self.watchdog = StreamWatchdog(stream_timeout_s, idle_engine_speed_rad_s)
        self.run = RunState(saved.run_state, saved.stop_latched, saved.stop_reason, plan_status=saved.plan_status)
        self.freshness_reserved = saved.freshness_reserved
        self.last_freshness = saved.freshness_reserved  # after a restart, every reserved value counts as used
        self.plan: HeldPlan | None = None
        self.to_prepare: list[HeldPlan] = []  # plans the caller should simulate, then report
        self.counts = ProtocolCounts()
        self.dirty = False  # the state file must be written before the frames returned go out
        self._command: tuple[bytes, dict[str, float]] | None = None
        self._foreign_plan_ids: dict[int, int] = {}  # the last Command's plan id from each other source
        self._last_tick_s: float | None = None
        if saved.plan_manifest is not None and saved.plan_body_hex:
            try:
                manifest = Manifest(**saved.plan_manifest)
                body = bytes.fromhex(saved.plan_body_hex)
                rate_hz, setpoints = decode_payload(body, gateway, address)
            except (FrameError, TypeError, ValueError):  # a plan this vehicle can no longer read: not run
                self.run.plan_status = "not_run" if self.run.plan_status == "accepted" else self.run.plan_status
            else:
                self.plan = HeldPlan(manifest, body, rate_hz, setpoints)
                self.run.plan_id = manifest.plan_id
        if self.run.after_restart() and self.plan is not None:
            self.to_prepare.append(self.plan)
        self.dirty = True

    # --- the state file -------------------------------------------------------------------------------------

    def saved(self) -> VehicleStateFile:
        plan = self.plan
        manifest = None
        if plan is not None:
            m = plan.manifest
            manifest = {
                "plan_id": m.plan_id,
                "sequence": m.sequence,
                "chunk_count": m.chunk_count,
                "chunk_size_b": m.chunk_size_b,
                "payload_crc32": m.payload_crc32,
                "mac": m.mac,
                "origin_x_m": m.origin_x_m,
                "origin_y_m": m.origin_y_m,
                "header_mac": m.header_mac,
            }
        return VehicleStateFile(
            last_sequence=self.memory.last_sequence,
            accepted_plan_ids=self.memory.accepted_plan_ids,
            current_plan_id=self.memory.current_plan_id,
            current_mac=self.memory.current_mac,
            freshness_reserved=self.freshness_reserved,
            run_state=self.run.state,
            stop_latched=self.run.latched,
            stop_reason=self.run.stop_reason[:500],
            plan_status=self.run.plan_status,
            plan_manifest=manifest,
            plan_body_hex=plan.body.hex() if plan is not None else "",
        )

    # --- plans ----------------------------------------------------------------------------------------------

    def _read_payload(self, body: bytes) -> tuple[int, list[Setpoint]]:
        return decode_payload(body, self.gateway, self.payload_address)

    def _accepted(self, manifest: Manifest, body: bytes) -> None:
        rate_hz, setpoints = self._read_payload(body)  # checked by the receiver just before
        self.plan = HeldPlan(manifest, body, rate_hz, setpoints)
        self.run.plan_accepted(manifest.plan_id)
        self.to_prepare.append(self.plan)
        self.dirty = True

    def _plan_status(self, plan_id: int) -> ResultCode:
        return self.run.status_of(plan_id)

    def _plan_result(self, code: ResultCode) -> list[CanFrame]:
        """An unsolicited Result about the held plan (it started, or will not run), so the gateway hears it."""
        if self.plan is None:
            return []
        return [self._result(code, self.plan.manifest.session_tag, self.plan.manifest.plan_id, self.gateway)]

    def plan_prepared(self, plan_id: int, duration_s: float, now_s: float) -> list[CanFrame]:
        """The caller's simulation of ``plan_id`` is ready; the machine drives it only if nothing stopped it."""
        started = self.run.plan_prepared(plan_id, duration_s, now_s)
        self.dirty = True
        return self._plan_result(ResultCode.STARTED) if started else []

    def plan_failed(self, plan_id: int, reason: str) -> list[CanFrame]:
        self.dirty = True
        return self._plan_result(ResultCode.NOT_RUN) if self.run.plan_failed(plan_id, reason) else []

    # --- frames ---------------------------------------------------------------------------------------------

    def _result(self, code: ResultCode, tag: int, plan_id: int, peer: int) -> CanFrame:
        signals = {"Function": codec.RESULT, "ResSessionTag": tag & 0xFF, "ResCode": int(code), "ResPlanId": plan_id}
        return codec.encode(codec.PLAN_TRANSFER, signals, self.address, peer)

    def _refuse(self, code: ResultCode, peer: int, tag: int = 0, plan_id: int = 0) -> list[CanFrame]:
        self.counts.refused(code)
        return [self._result(code, tag, plan_id, peer)]

    def on_frame(self, frame: CanFrame, now_s: float) -> list[CanFrame]:
        identifier = frame.arbitration_id
        if (identifier >> 8) & 0xFF != self.address or identifier >> 29:
            return []  # not addressed to this vehicle: another node's business
        source, format_pf = identifier & 0xFF, (identifier >> 16) & 0xFF
        if format_pf in TRANSPORT_PFS:  # the body's TP/ETP session: the transfer's business
            if source != self.gateway:
                self.counts.ignored_foreign += 1
            return self.receiver.on_frame(frame, now_s)
        if format_pf != 0xEF or (identifier >> 24) & 0x1:
            return []  # not one of our PGNs
        out = self.receiver.on_frame(frame, now_s)  # manifests
        for answer in out:
            if answer.data[0] == codec.RESULT and answer.data[2] not in TRANSFERRED_CODES:
                self.counts.refused(ResultCode(answer.data[2]))
        try:
            decoded = codec.decode(frame)
        except FrameError:
            return out + (self._refuse(ResultCode.BAD_FRAME, source) if source == self.gateway else [])
        function = decoded.function
        if function in codec.MANIFESTS:
            return out
        if source != self.gateway:
            self.counts.ignored_foreign += 1
            if function == codec.COMMAND:  # at most one per source address (256): never acted on
                self._foreign_plan_ids[source] = int(decoded.signals["CmdPlanId"])
            if function == codec.COMMAND_AUTH:  # one answer per command, so a misconfigured gateway hears why
                tag, plan_id = int(decoded.signals["CaFreshness"]), self._foreign_plan_ids.pop(source, 0)
                return out + self._refuse(ResultCode.WRONG_SOURCE, source, tag, plan_id)
            return out
        return out + self._from_gateway(decoded, frame.data, now_s)

    def _from_gateway(self, decoded: Decoded, data: bytes, now_s: float) -> list[CanFrame]:
        function = decoded.function
        signals = decoded.signals
        if function == codec.COMMAND:
            if int(signals["CmdCode"]) == QUERY_PLAN:  # moves nothing: answered without a MAC
                plan_id = int(signals["CmdPlanId"])
                tag = self.plan.manifest.session_tag if self.plan is not None else 0
                code = self.run.status_of(plan_id)
                if code == ResultCode.BAD_COMMAND and plan_id in self.memory.accepted_plan_ids:
                    code = ResultCode.NOT_RUN  # an earlier plan, superseded
                return [self._result(code, tag, plan_id, self.gateway)]
            self._command = (bytes(data[:7]), signals)
            return []
        if function == codec.COMMAND_AUTH:
            return self._on_command(signals, now_s)
        if function in (codec.SETPOINT_POSE, codec.SETPOINT_ATTITUDE, codec.SETPOINT_DRIVE):
            self.watchdog.add_part(decoded, bytes(data))
            return []
        if function == codec.SETPOINT_AUTH:
            return self._on_setpoint(signals, now_s)
        return self._refuse(ResultCode.BAD_FRAME, self.gateway)  # a vehicle's frame (ack, result, ...) sent to us

    def _accept_freshness(self, freshness: int) -> None:
        self.last_freshness = freshness
        if freshness >= self.freshness_reserved:
            self.freshness_reserved = min(freshness + FRESHNESS_BLOCK, FRESHNESS_MAX)
            self.dirty = True

    def _on_command(self, signals: dict[str, float], now_s: float) -> list[CanFrame]:
        low_bits = int(signals["CaFreshness"])
        command, self._command = self._command, None
        if command is None:
            return self._refuse(ResultCode.BAD_COMMAND, self.gateway, low_bits)
        data7, fields = command
        code, plan_id = int(fields["CmdCode"]), int(fields["CmdPlanId"])
        freshness = reconstruct_freshness(self.last_freshness, low_bits)
        expected = command_mac(self.key, data7, freshness, self.gateway, self.address)
        if freshness > FRESHNESS_MAX or not macs_equal(int(signals["CaMac"]), expected):
            # Forged, another key's, or stale (a replay; a restarted gateway): say where the counter stands.
            sync = sync_frame(self.key, self.last_freshness, self.address, self.gateway)
            return self._refuse(ResultCode.BAD_AUTH, self.gateway, freshness, plan_id) + [sync]
        self._accept_freshness(freshness)
        if code == RUN_PLAN:
            answer = self.run.run_plan(plan_id, now_s)
            if answer == ResultCode.ACCEPTED and self.plan is not None and not self.run.prepared:
                if self.plan not in self.to_prepare:
                    self.to_prepare.append(self.plan)
        elif code == STOP:
            self.run.stop("stopped by a Stop command")
            answer = ResultCode.ACCEPTED
        elif code == START_STREAM:
            self.run.start_stream(now_s)
            self.watchdog.arm(now_s)
            answer = ResultCode.ACCEPTED
        else:
            answer = ResultCode.BAD_COMMAND
        self.dirty = True
        if answer == ResultCode.BAD_COMMAND:
            return self._refuse(answer, self.gateway, freshness, plan_id)
        self.counts.commands_acted += 1
        return [self._result(answer, freshness, plan_id, self.gateway)]

    def _on_setpoint(self, signals: dict[str, float], now_s: float) -> list[CanFrame]:
        counter = int(signals["SaCounter"])
        data = self.watchdog.group_data(counter)
        if data is None:
            return self._refuse(ResultCode.BAD_FRAME, self.gateway, counter)  # its frames did not all arrive
        freshness = reconstruct_freshness(self.last_freshness, int(signals["SaFreshness"]))
        expected = setpoint_mac(self.key, data, counter, freshness, self.gateway, self.address)
        if freshness > FRESHNESS_MAX or not macs_equal(int(signals["SaMac"]), expected):
            return self._refuse(ResultCode.BAD_AUTH, self.gateway, counter)
        self._accept_freshness(freshness)
        if self.run.state != "streaming":
            return self._refuse(ResultCode.HELD, self.gateway, counter)  # authentic, but no stream was started
        taken = self.watchdog.take(counter, now_s)
        if isinstance(taken, str):
            self.run.stop(f"the stream's rolling counter is {taken}")
            self.dirty = True
            return self._refuse(ResultCode.HELD, self.gateway, counter)
        self.counts.setpoints_acted += 1
        return []

    def on_tick(self, now_s: float) -> list[CanFrame]:
        out = self.receiver.on_tick(now_s)
        # Since the last tick, or since the machine set off (a plan or stream starts between ticks).
        since_s = max(self._last_tick_s, self.run.moving_since_s) if self._last_tick_s is not None else now_s
        stalled_s = now_s - since_s
        self._last_tick_s = now_s
        state = self.run.state
        if state in MOVING_STATES and stalled_s > LOOP_WATCHDOG_S:
            self.run.stop(f"the vehicle's control loop stalled for {stalled_s:.2f} s")
        elif state == "streaming" and self.watchdog.check(now_s):
            self.run.stop("no setpoint within the stream timeout", "stopped_stream_timeout")
        self.run.tick(now_s)
        if self.run.state != state:
            self.dirty = True
        return out
