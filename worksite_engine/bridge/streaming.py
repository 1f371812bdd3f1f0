"""Live setpoint streaming: the plan's setpoints sent one by one at the vehicle's rate, and the vehicle's watchdog.

Each setpoint's three frames carry the same J1939-71 rolling counter (the sample index modulo 16) and a
checksum. The vehicle takes a setpoint only when all three frames of one counter value have arrived and
the counter has moved on; a repeated counter is a duplicate or a stuck sender and is dropped. When no
new setpoint has come for ``timeout_s`` the watchdog stops the machine: ground speed zero, the bucket
held where it is, the engine to low idle.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

from worksite_engine.bridge import codec
from worksite_engine.bridge.codec import Decoded
from worksite_engine.bridge.setpoints import Setpoint, setpoint_from_signals

# Three setpoint periods at the default 10 Hz: one lost setpoint is ridden through, a stopped stream is not
# (J1939-71 has TSC1 receivers time out after a few missed periods too; decision #315).
DEFAULT_STREAM_TIMEOUT_S = 0.3
_PARTS = {codec.SETPOINT_POSE: "Pose", codec.SETPOINT_ATTITUDE: "Att", codec.SETPOINT_DRIVE: "Drv"}


@dataclass
class StreamStatus:
    setpoints: int = 0
    dropped_repeats: int = 0
    counter_gaps: int = 0  # setpoints the counter says were missed
    stopped: bool = False


class StreamWatchdog:
    def __init__(self, timeout_s: float = DEFAULT_STREAM_TIMEOUT_S, idle_engine_speed_rad_s: float = 0.0):
        self.timeout_s = timeout_s
        self.idle_engine_speed_rad_s = idle_engine_speed_rad_s
        self.status = StreamStatus()
        self.latest: Setpoint | None = None
        self._last_counter: int | None = None
        self._last_s: float | None = None
        self._parts: dict[int, dict[int, dict[str, float]]] = {}

    @property
    def active(self) -> bool:
        return self._last_s is not None and not self.status.stopped

    def on_setpoint_frame(self, decoded: Decoded, now_s: float) -> Setpoint | None:
        """Feed one decoded (checksum-verified) setpoint frame; the setpoint once its three frames are in."""
        function = decoded.function
        if function not in _PARTS:
            return None
        counter = int(decoded.signals[f"{_PARTS[function]}Counter"])
        if counter == self._last_counter:
            self.status.dropped_repeats += 1
            return None
        group = self._parts.setdefault(counter, {})
        group[int(function)] = decoded.signals
        if len(group) < len(_PARTS):
            return None
        self._parts.clear()
        if self._last_counter is not None:
            self.status.counter_gaps += (counter - self._last_counter - 1) % 16
        self._last_counter = counter
        self._last_s = now_s
        self.status.setpoints += 1
        self.status.stopped = False
        self.latest = setpoint_from_signals(
            group[codec.SETPOINT_POSE], group[codec.SETPOINT_ATTITUDE], group[codec.SETPOINT_DRIVE]
        )
        return self.latest

    def check(self, now_s: float) -> bool:
        """True once the stream has been silent for the timeout (the machine is then stopped)."""
        if self._last_s is not None and not self.status.stopped and now_s - self._last_s > self.timeout_s:
            self.status.stopped = True
            self._last_counter = None
        return self.status.stopped

    def safe_setpoint(self) -> Setpoint | None:
        """Where the machine holds after a timeout: the last pose and bucket, standing, engine at low idle."""
        if self.latest is None:
            return None
        return replace(self.latest, speed_m_s=0.0, engine_speed_rad_s=self.idle_engine_speed_rad_s)
