"""The one frame type the pure bridge speaks: a 29-bit identifier and up to 8 data bytes."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class CanFrame:
    arbitration_id: int  # 29-bit J1939 identifier
    data: bytes
    timestamp_s: float = 0.0  # receive time on the bus's clock; 0 for frames not yet sent
