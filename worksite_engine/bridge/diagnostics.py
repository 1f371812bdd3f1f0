"""J1939-73 DM1 (PGN 65226, active diagnostic trouble codes): what a vehicle has stopped for or refused.

Pure. A DTC is an SPN, an FMI and an occurrence count (OC, how often it has become active). The
vehicle's DTCs:

- **stream timeout**: SPN 639 (J1939 network #1) with FMI 9, "abnormal update rate": the setpoint
  stream stopped coming and the machine stopped. The amber warning lamp is on while it is active.
- **refused plan**: a proprietary SPN (J1939-71 keeps 520192-524287 for them), 520192 + the refusal's
  ResultCode (520193 BadCrc ... 520197 BadManifest), FMI 19, "received network data in error". Active
  until a plan is accepted.

DM1 goes out once a second and at once when the set of active DTCs changes (J1939-73 5.7.1). One DTC
fits one frame; two or more go by TP.BAM (J1939-21 broadcast announce: TP.CM then TP.DT packets 50 ms
apart). With none active, bytes 3-6 are 0 and the lamps are off.
"""

from __future__ import annotations

from dataclasses import dataclass

from worksite_engine.bridge.frames import CanFrame
from worksite_engine.bridge.j1939 import GLOBAL_ADDRESS, frame_id, pgn_of

PGN_DM1 = 0xFECA  # 65226
PGN_TP_CM, PGN_TP_DT = 0xEC00, 0xEB00  # J1939-21 transport: connection management, data transfer
TP_BAM = 32  # TP.CM control byte: broadcast announce
DM1_PRIORITY = 6
TP_PRIORITY = 7
DM1_PERIOD_S = 1.0  # J1939-73
BAM_PACKET_GAP_S = 0.05  # J1939-21: 50-200 ms between a BAM's packets

SPN_NETWORK_1 = 639
FMI_ABNORMAL_UPDATE_RATE = 9
FMI_NETWORK_DATA_IN_ERROR = 19
SPN_PLAN_REFUSED_BASE = 520192  # first proprietary SPN (J1939-71)
LAMP_OFF, LAMP_ON = 0b00, 0b01


@dataclass(frozen=True)
class Dtc:
    spn: int
    fmi: int
    occurrences: int = 1  # OC: 1-126 (127: not available)

    def to_bytes(self) -> bytes:
        """SPN bits 1-16, then SPN bits 17-19 over the FMI, then conversion method 0 and the OC (J1939-73)."""
        return bytes(
            (
                self.spn & 0xFF,
                (self.spn >> 8) & 0xFF,
                ((self.spn >> 11) & 0xE0) | (self.fmi & 0x1F),
                self.occurrences & 0x7F,
            )
        )

    @staticmethod
    def from_bytes(data: bytes) -> Dtc:
        spn = data[0] | data[1] << 8 | (data[2] & 0xE0) << 11
        return Dtc(spn, data[2] & 0x1F, data[3] & 0x7F)


STREAM_TIMEOUT = (SPN_NETWORK_1, FMI_ABNORMAL_UPDATE_RATE)


def plan_refused(result_code: int) -> tuple[int, int]:
    return SPN_PLAN_REFUSED_BASE + result_code, FMI_NETWORK_DATA_IN_ERROR


def dm1_body(dtcs: list[Dtc], amber_warning: bool) -> bytes:
    """DM1's data: lamp status (MIL, red stop, amber warning, protect; 2 bits each), flash bits not used, DTCs."""
    lamps = (LAMP_ON if amber_warning else LAMP_OFF) << 2
    body = bytes((lamps, 0xFF))
    if not dtcs:
        return body + bytes(4) + b"\xff\xff"
    body += b"".join(dtc.to_bytes() for dtc in dtcs)
    return body + b"\xff" * (8 - len(body)) if len(body) < 8 else body


def parse_dm1(data: bytes) -> tuple[list[Dtc], bool]:
    """(active DTCs, amber warning lamp on) of a DM1 body, single frame or reassembled."""
    dtcs = [Dtc.from_bytes(data[k : k + 4]) for k in range(2, len(data) - 3, 4)]
    return [d for d in dtcs if d.spn != 0 or d.fmi != 0], (data[0] >> 2) & 0b11 == LAMP_ON


class Dm1Sender:
    """A node's active DTCs, and the DM1 (single frame or BAM) that tells them."""

    def __init__(self, source: int):
        self.source = source
        self.active: dict[tuple[int, int], Dtc] = {}
        self._counts: dict[tuple[int, int], int] = {}
        self._next_s = 0.0
        self._pending: list[tuple[float, CanFrame]] = []  # BAM packets and when they may go

    def set_active(self, key: tuple[int, int], now_s: float) -> None:
        if key in self.active:
            return
        self._counts[key] = min(self._counts.get(key, 0) + 1, 126)
        self.active[key] = Dtc(key[0], key[1], self._counts[key])
        self._next_s = now_s  # a change goes out at once

    def clear(self, key: tuple[int, int], now_s: float) -> None:
        if self.active.pop(key, None) is not None:
            self._next_s = now_s

    def clear_where(self, spn_from: int, spn_to: int, now_s: float) -> None:
        for key in [k for k in self.active if spn_from <= k[0] < spn_to]:
            self.clear(key, now_s)

    def frames_now(self, now_s: float) -> list[CanFrame]:
        """The DM1 as it would go out now (also the answer to a Request for PGN 65226)."""
        body = dm1_body(list(self.active.values()), amber_warning=STREAM_TIMEOUT in self.active)
        if len(body) <= 8:
            return [CanFrame(frame_id(DM1_PRIORITY, PGN_DM1, self.source, GLOBAL_ADDRESS), body)]
        packets = (len(body) + 6) // 7
        announce = bytes((TP_BAM, len(body) & 0xFF, len(body) >> 8, packets, 0xFF)) + PGN_DM1.to_bytes(3, "little")
        frames = [CanFrame(frame_id(TP_PRIORITY, PGN_TP_CM, self.source, GLOBAL_ADDRESS), announce)]
        for k in range(packets):
            chunk = body[7 * k : 7 * k + 7]
            data = bytes((k + 1,)) + chunk + b"\xff" * (7 - len(chunk))
            frames.append(CanFrame(frame_id(TP_PRIORITY, PGN_TP_DT, self.source, GLOBAL_ADDRESS), data))
        return frames

    def on_tick(self, now_s: float) -> list[CanFrame]:
        out = [frame for at_s, frame in self._pending if at_s <= now_s]
        self._pending = [(at_s, frame) for at_s, frame in self._pending if at_s > now_s]
        if now_s >= self._next_s and not self._pending:
            self._next_s = now_s + DM1_PERIOD_S
            frames = self.frames_now(now_s)
            out.append(frames[0])
            self._pending = [(now_s + BAM_PACKET_GAP_S * (k + 1), f) for k, f in enumerate(frames[1:])]
        return out


class Dm1Listener:
    """The latest DM1 of each source address, from single frames and BAM transfers (the gateway's side)."""

    def __init__(self) -> None:
        self.latest: dict[int, tuple[list[Dtc], bool]] = {}
        self._bam: dict[int, tuple[int, int, dict[int, bytes]]] = {}  # source -> (size, packets, received)

    def on_frame(self, frame: CanFrame) -> int | None:
        """The source address whose DM1 this frame completed, or None."""
        pgn, source = pgn_of(frame.arbitration_id), frame.arbitration_id & 0xFF
        data = frame.data
        if pgn == PGN_DM1 and len(data) >= 6:
            self.latest[source] = parse_dm1(data)
            return source
        if pgn == PGN_TP_CM and len(data) == 8 and data[0] == TP_BAM:
            if int.from_bytes(data[5:8], "little") == PGN_DM1:
                self._bam[source] = (data[1] | data[2] << 8, data[3], {})
            return None
        if pgn == PGN_TP_DT and len(data) == 8 and source in self._bam:
            size, packets, received = self._bam[source]
            received[data[0]] = data[1:]
            if len(received) == packets and set(received) == set(range(1, packets + 1)):
                del self._bam[source]
                self.latest[source] = parse_dm1(b"".join(received[k] for k in range(1, packets + 1))[:size])
                return source
        return None
