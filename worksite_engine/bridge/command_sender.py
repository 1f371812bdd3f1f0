"""The gateway's side of authenticated commands and of a plan's start: pure, clocked by the caller.

- :class:`FreshnessCounter`: the gateway's freshness for one vehicle. It keeps nothing on disk: a
  restarted gateway starts at 1, the vehicle refuses the stale value and answers with its last
  accepted one under its MAC (``FreshnessSync``), and the gateway continues above it (decision #861).
- :class:`CommandSender`: one RunPlan, Stop or StartStream, resent with fresh freshness until the
  vehicle answers.
- :class:`StartWatcher`: after a plan's transfer, asks the vehicle (QueryPlan) until it says the plan
  started, or will not run; the service shows ``delivered`` only for a plan that started.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

from worksite_engine.bridge import codec
from worksite_engine.bridge.errors import FrameError
from worksite_engine.bridge.frames import CanFrame
from worksite_engine.bridge.secure import FRESHNESS_MAX, command_frames, macs_equal, sync_mac
from worksite_engine.bridge.transfer_codes import ResultCode, reason_for

RUN_PLAN, STOP, START_STREAM, QUERY_PLAN = 1, 2, 3, 4  # the DBC's CmdCode values
ExchangeState = Literal["sending", "done", "failed"]


class FreshnessCounter:
    def __init__(self, key: bytes, source: int, destination: int, last: int = 0):
        self.key, self.source, self.destination = key, source, destination
        self.last = last

    def next(self) -> int:
        self.last = min(self.last + 1, FRESHNESS_MAX)
        return self.last

    def on_sync(self, decoded: codec.Decoded) -> bool:
        """A verified FreshnessSync puts the counter where the vehicle stands; True if it moved.

        Also backwards: a gateway more than the 16-bit window ahead (it sent long to a vehicle that was off)
        would otherwise never be heard again. A replayed old sync costs one more refusal and sync, no more.
        """
        value, mac = int(decoded.signals["FsFreshness"]), int(decoded.signals["FsMac"])
        if not macs_equal(mac, sync_mac(self.key, value, self.destination, self.source)) or value == self.last:
            return False
        self.last = value
        return True


def _result_from(frame: CanFrame, vehicle: int, gateway: int) -> codec.Decoded | None:
    """The frame decoded if it is a PlanTransfer frame from ``vehicle`` to ``gateway``; None otherwise."""
    if frame.arbitration_id & 0xFF != vehicle or (frame.arbitration_id >> 24) & 0x1:
        return None
    try:
        decoded = codec.decode(frame)
    except FrameError:
        return None
    return decoded if decoded.name == codec.PLAN_TRANSFER and decoded.destination == gateway else None


class CommandSender:
    def __init__(
        self,
        counter: FreshnessCounter,
        code: int,
        plan_id: int = 0,
        timeout_s: float = 0.25,  # as the plan transfer's first timeout (transfer_sender.py)
        # Tries before giving up: one may be spent on a freshness sync after a restart, the rest ride out loss.
        max_attempts: int = 6,
    ):
        self.counter, self.code, self.plan_id = counter, code, plan_id
        self.timeout_s, self.max_attempts = timeout_s, max_attempts
        self.state: ExchangeState = "sending"
        self.result: ResultCode | None = None
        self.reason = ""
        self.attempts = 0
        self._freshness = 0
        self._deadline_s = 0.0
        self._refused = False  # the vehicle refused a try's MAC or freshness (and no sync put it right)

    @property
    def done(self) -> bool:
        return self.state != "sending"

    def start(self, now_s: float) -> list[CanFrame]:
        if self.attempts >= self.max_attempts:
            self.state = "failed"
            self.reason = (
                reason_for(ResultCode.BAD_AUTH)
                if self._refused
                else f"no answer to command {self.code} after {self.attempts} tries"
            )
            return []
        self.attempts += 1
        self._freshness = self.counter.next()
        self._deadline_s = now_s + self.timeout_s
        c = self.counter
        return command_frames(c.key, self.code, self.plan_id, self._freshness, c.source, c.destination)

    def on_frame(self, frame: CanFrame, now_s: float) -> list[CanFrame]:
        decoded = _result_from(frame, self.counter.destination, self.counter.source)
        if self.done or decoded is None:
            return []
        if decoded.function == codec.FRESHNESS_SYNC:
            return self.start(now_s) if self.counter.on_sync(decoded) else []
        s = decoded.signals
        if decoded.function != codec.RESULT or int(s["ResPlanId"]) != self.plan_id:
            return []
        code = int(s["ResCode"])
        self._refused = self._refused or code == ResultCode.BAD_AUTH
        if code in (ResultCode.BAD_AUTH, ResultCode.BAD_FRAME):
            # BadAuth: its FreshnessSync follows. BadFrame is about some other frame. A forged refusal only costs
            # a retry at the timeout.
            return []
        if int(s["ResSessionTag"]) != self._freshness & 0xFF:
            return []
        self.result = ResultCode(code) if code in {c.value for c in ResultCode} else None
        if code in (ResultCode.ACCEPTED, ResultCode.STARTED):
            self.state = "done"
        else:
            self.state, self.reason = "failed", reason_for(code)
        return []

    def on_tick(self, now_s: float) -> list[CanFrame]:
        return self.start(now_s) if not self.done and now_s >= self._deadline_s else []


@dataclass(frozen=True)
class WatchConfig:
    poll_s: float = 0.5  # a query every half second: a few frames a second, nothing on the bus's scale
    # Preparing the 25 s reference cycle took ~9 s on a loaded machine (docs/can-bridge.md); 4x that margin.
    limit_s: float = 40.0


class StartWatcher:
    def __init__(self, plan_id: int, source: int, destination: int, config: WatchConfig | None = None):
        self.plan_id, self.source, self.destination = plan_id, source, destination
        self.config = config or WatchConfig()
        self.state: ExchangeState = "sending"
        self.reason = ""
        self._started_s: float | None = None
        self._next_s = 0.0

    @property
    def done(self) -> bool:
        return self.state != "sending"

    def _query(self, now_s: float) -> list[CanFrame]:
        self._next_s = now_s + self.config.poll_s
        signals = {"Function": codec.COMMAND, "CmdCode": QUERY_PLAN, "CmdPlanId": self.plan_id}
        return [codec.encode(codec.PLAN_TRANSFER, signals, self.source, self.destination)]

    def start(self, now_s: float) -> list[CanFrame]:
        self._started_s = now_s
        return self._query(now_s)

    def on_frame(self, frame: CanFrame, now_s: float) -> list[CanFrame]:
        decoded = _result_from(frame, self.destination, self.source)
        if self.done or decoded is None or decoded.function != codec.RESULT:
            return []
        if int(decoded.signals["ResPlanId"]) != self.plan_id:
            return []
        code = int(decoded.signals["ResCode"])
        if code == ResultCode.STARTED:
            self.state = "done"
        elif code != ResultCode.ACCEPTED:  # not run, held in a stop, superseded: the plan did not start
            self.state, self.reason = "failed", reason_for(code)
        return []

    def on_tick(self, now_s: float) -> list[CanFrame]:
        if self.done or now_s < self._next_s:
            return []
        if self._started_s is not None and now_s - self._started_s > self.config.limit_s:
            self.state = "failed"
            self.reason = (
                f"the vehicle at address 0x{self.destination:02X} took plan {self.plan_id} but had not started it "
                f"after {self.config.limit_s:.0f} s"
            )
            return []
        return self._query(now_s)
