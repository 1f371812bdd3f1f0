"""Live setpoint streaming: the plan's setpoints sent one by one at the vehicle's rate, and the vehicle's watchdog.

Each setpoint is four frames: pose, attitude and drive, which carry the same J1939-71 rolling counter
(the sample index modulo 16) and a checksum, then ``SetpointAuth`` with the freshness and the MAC
(:mod:`~worksite_engine.bridge.secure`). The vehicle checks the MAC and freshness first
(:mod:`~worksite_engine.bridge.vehicle_protocol`); a frame repeated by the bus is then stale and
dropped. What is left is an authentic sender, so its counter must move on: one that sticks or goes
backwards is a sender fault, and the machine stops and stays stopped until an authenticated
StartStream (decision #863). When no new setpoint has come for ``timeout_s`` the watchdog stops the
machine: ground speed zero, the bucket held where it is, the engine to low idle.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Literal

from worksite_engine.bridge import codec
from worksite_engine.bridge.codec import Decoded
from worksite_engine.bridge.frames import CanFrame
from worksite_engine.bridge.secure import setpoint_auth_frame
from worksite_engine.bridge.setpoints import Setpoint, setpoint_frames, setpoint_from_signals

# Three setpoint periods at the default 10 Hz: one lost setpoint is ridden through, a stopped stream is not
# (J1939-71 has TSC1 receivers time out after a few missed periods too; decision #315).
DEFAULT_STREAM_TIMEOUT_S = 0.3
_PARTS = {codec.SETPOINT_POSE: "Pose", codec.SETPOINT_ATTITUDE: "Att", codec.SETPOINT_DRIVE: "Drv"}
_ORDER = (codec.SETPOINT_POSE, codec.SETPOINT_ATTITUDE, codec.SETPOINT_DRIVE)
# A counter step of 1-8 is forward (up to 7 setpoints lost, already past the 0.3 s timeout at 10 Hz);
# 0 is stuck and 9-15 is backwards, as an AUTOSAR E2E alive counter's delta is judged.
MAX_FORWARD_STEP = 8
CounterFault = Literal["stuck", "backwards"]


@dataclass
class StreamStatus:
    setpoints: int = 0
    counter_gaps: int = 0  # setpoints the counter says were missed
    counter_faults: int = 0  # stuck or backwards counters of an authentic sender (each stops the machine)
    stopped: bool = False


def stream_frames(setpoint: Setpoint, key: bytes, freshness: int, source: int, destination: int) -> list[CanFrame]:
    """A setpoint's three frames and its ``SetpointAuth``, as the gateway streams them."""
    frames = setpoint_frames(setpoint, source, destination)
    return [*frames, setpoint_auth_frame(key, frames, freshness, source, destination)]


class StreamWatchdog:
    def __init__(self, timeout_s: float = DEFAULT_STREAM_TIMEOUT_S, idle_engine_speed_rad_s: float = 0.0):
        self.timeout_s = timeout_s
        self.idle_engine_speed_rad_s = idle_engine_speed_rad_s
        self.status = StreamStatus()
        self.latest: Setpoint | None = None
        self._last_counter: int | None = None
        self._last_s: float | None = None
        self._parts: dict[int, dict[int, tuple[bytes, dict[str, float]]]] = {}

    @property
    def active(self) -> bool:
        return self._last_s is not None and not self.status.stopped

    def arm(self, now_s: float) -> None:
        """A stream starts (authenticated StartStream): its first setpoint is due within the timeout."""
        self._last_s, self._last_counter, self.status.stopped = now_s, None, False
        self._parts.clear()

    def add_part(self, decoded: Decoded, data: bytes) -> None:
        """Keep one of a setpoint's three (checksum-verified) frames until its SetpointAuth comes."""
        function = decoded.function
        if function not in _PARTS:
            return
        counter = int(decoded.signals[f"{_PARTS[function]}Counter"])
        if len(self._parts) > 16 and counter not in self._parts:
            self._parts.clear()  # only 16 counter values exist; a flood of parts cannot grow this
        self._parts.setdefault(counter, {})[int(function)] = (data, decoded.signals)

    def group_data(self, counter: int) -> bytes | None:
        """The three frames' bytes of ``counter``, in order, or None until all three are in."""
        group = self._parts.get(counter, {})
        if len(group) < len(_PARTS):
            return None
        return b"".join(group[f][0] for f in _ORDER)

    def take(self, counter: int, now_s: float) -> Setpoint | CounterFault:
        """The authenticated, fresh setpoint of ``counter``, or the counter fault that stops the stream."""
        group = self._parts.pop(counter)
        if self._last_counter is not None:
            step = (counter - self._last_counter) % 16
            if step == 0 or step > MAX_FORWARD_STEP:
                self.status.counter_faults += 1
                self.status.stopped = True
                return "stuck" if step == 0 else "backwards"
            self.status.counter_gaps += step - 1
        self._last_counter = counter
        self._last_s = now_s
        self.status.setpoints += 1
        self.latest = setpoint_from_signals(*(group[f][1] for f in _ORDER))
        return self.latest

    def check(self, now_s: float) -> bool:
        """True once the stream has been silent for the timeout (the machine is then stopped)."""
        if self._last_s is not None and not self.status.stopped and now_s - self._last_s > self.timeout_s:
            self.status.stopped = True
        return self.status.stopped

    def safe_setpoint(self) -> Setpoint | None:
        """Where the machine holds after a stop: the last pose and bucket, standing, engine at low idle."""
        if self.latest is None:
            return None
        return replace(self.latest, speed_m_s=0.0, engine_speed_rad_s=self.idle_engine_speed_rad_s)
