"""Seeded link faults for tests and benchmarks: loss (independent or Gilbert-Elliott bursts), duplicates,
reordering and corrupted payload bytes. Pure: :meth:`FaultyLink.pass_frame` maps one frame sent to the
frames that arrive. The bus wrapper in :mod:`worksite_engine.bridge.bus.lossy_bus` applies it to real sends.
"""

from __future__ import annotations

import random
from dataclasses import dataclass

from worksite_engine.bridge.frames import CanFrame


@dataclass(frozen=True)
class FaultSettings:
    loss: float = 0.0  # independent loss probability per frame (in the good state)
    burst_loss: float = 0.0  # Gilbert-Elliott mean loss; 0 for none
    mean_burst_frames: float = 4.0  # mean length of a bad-state spell
    duplicate: float = 0.0
    reorder: float = 0.0  # probability a frame is held back and sent after the next one
    corrupt: float = 0.0  # probability one payload byte is flipped
    seed: int = 0

    @property
    def bad_to_good(self) -> float:
        return 1.0 / self.mean_burst_frames

    @property
    def good_to_bad(self) -> float:
        # Stationary bad-state share = p_gb / (p_gb + p_bg) = burst_loss, every frame lost in the bad state.
        if self.burst_loss <= 0.0:
            return 0.0
        return self.burst_loss * self.bad_to_good / (1.0 - self.burst_loss)


class FaultyLink:
    def __init__(self, settings: FaultSettings):
        self.settings = settings
        self._rng = random.Random(settings.seed)
        self._bad = False
        self._held: CanFrame | None = None
        self.frames_in = 0
        self.frames_lost = 0

    def _lost(self) -> bool:
        s, rng = self.settings, self._rng
        if s.burst_loss > 0.0:
            self._bad = rng.random() >= s.bad_to_good if self._bad else rng.random() < s.good_to_bad
            if self._bad:
                return True
        return rng.random() < s.loss

    def _corrupted(self, frame: CanFrame) -> CanFrame:
        data = bytearray(frame.data)
        position = self._rng.randrange(len(data))
        data[position] ^= 1 << self._rng.randrange(8) | self._rng.randrange(256)
        if data == bytearray(frame.data):
            data[position] ^= 0x01
        return CanFrame(frame.arbitration_id, bytes(data), frame.timestamp_s)

    def pass_frame(self, frame: CanFrame) -> list[CanFrame]:
        """The frames that arrive when ``frame`` is sent (possibly none, possibly an earlier held one)."""
        s, rng = self.settings, self._rng
        self.frames_in += 1
        if self._lost():
            self.frames_lost += 1
            return self._release([])
        if s.corrupt and frame.data and rng.random() < s.corrupt:
            frame = self._corrupted(frame)
        out = [frame, frame] if s.duplicate and rng.random() < s.duplicate else [frame]
        if s.reorder and self._held is None and rng.random() < s.reorder:
            self._held = out.pop(0)
            return out
        return self._release(out)

    def _release(self, out: list[CanFrame]) -> list[CanFrame]:
        if self._held is not None and out:
            out.append(self._held)
            self._held = None
        return out

    def flush(self) -> list[CanFrame]:
        held, self._held = self._held, None
        return [] if held is None else [held]
