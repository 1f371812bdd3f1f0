"""The standard transports' frames: J1939-21 connection mode (TP) and ISO 11783-3's extended transport (ETP).

A plan's body goes as one multi-packet message of PGN ``PLAN_BODY_PGN``: up to 1,785 bytes over TP
(TP.CM PGN 0xEC00, TP.DT 0xEB00), more over ETP (ETP.CM 0xC800, ETP.DT 0xC700), 7 data bytes per
data frame, so a J1939 stack or tshark's J1939 dissector reassembles it. Byte layouts (1-based bytes,
as the standards number them; multi-byte fields little-endian):

- TP.CM RTS (16): size (2-3), total packets (4), max packets per CTS (5), PGN (6-8)
- TP.CM CTS (17): packets to send (2), next packet number (3), 0xFF (4-5), PGN (6-8)
- TP.CM EoMA (19): size (2-3), total packets (4), 0xFF (5), PGN (6-8)
- ETP.CM RTS (20): size (2-5), PGN (6-8)
- ETP.CM CTS (21): packets to send (2), next packet number (3-5), PGN (6-8)
- ETP.CM DPO (22): packets the offset applies to (2), packet offset (3-5), PGN (6-8)
- ETP.CM EOMA (23): size (2-5), PGN (6-8)
- Conn_Abort (255, both): reason (2), 0xFF (3-5), PGN (6-8)
- TP.DT / ETP.DT: sequence number (1), data (2-8), the last packet's unused bytes 0xFF

A TP.DT's sequence number is its packet number (1-255); an ETP.DT's is counted from the last DPO's
offset: packet number = offset + sequence.

Pure: frames in, messages out, and the reverse.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

from worksite_engine.bridge.frames import CanFrame
from worksite_engine.bridge.j1939 import addresses_of, frame_id, pgn_of

Kind = Literal["tp", "etp"]
KINDS: tuple[Kind, ...] = ("tp", "etp")
# The body's own PGN, named in every CM frame: the proprietary A2 PGN the bridge's 5-byte chunks used before.
PLAN_BODY_PGN = 0x1EF00
TP_CM, TP_DT = 0xEC00, 0xEB00  # J1939-21
ETP_CM, ETP_DT = 0xC800, 0xC700  # ISO 11783-3
PRIORITY = 7  # J1939-21's default priority for the transport's frames
PACKET_DATA_B = 7
TP_MAX_B = 255 * PACKET_DATA_B  # 1,785 bytes: TP's largest message, and below ETP's smallest
MAX_PACKETS_PER_CTS = 255  # both transports' one-byte "packets to send"
NOT_AVAILABLE = 0xFF
# An 8-byte extended frame is 131 bits unstuffed and 160 with worst-case bit stuffing (bus/link.py's
# frame_bits_worst_case): the slot the links pace each frame to, and the least spacing of two packets.
FRAME_BITS_WORST_CASE = 160
ABORT = 255
_RTS = {"tp": 16, "etp": 20}
_CTS = {"tp": 17, "etp": 21}
_EOMA = {"tp": 19, "etp": 23}
DPO = 22
_CM_PGN = {"tp": TP_CM, "etp": ETP_CM}
_DT_PGN = {"tp": TP_DT, "etp": ETP_DT}
# Conn_Abort reasons used here (J1939-21 table 7, ISO 11783-3 table 4).
ABORT_BUSY = 1  # already in a session with this node
ABORT_RESOURCES = 2  # the message cannot be taken (no manifest for it, or not the size it states)


@dataclass(frozen=True)
class Rts:
    size_b: int
    pgn: int = PLAN_BODY_PGN
    max_per_cts: int = MAX_PACKETS_PER_CTS  # TP only


@dataclass(frozen=True)
class Cts:
    count: int
    next_packet: int  # 1-based
    pgn: int = PLAN_BODY_PGN


@dataclass(frozen=True)
class Dpo:
    count: int
    offset: int  # packets before this batch: its first packet is offset + 1
    pgn: int = PLAN_BODY_PGN


@dataclass(frozen=True)
class Eoma:
    size_b: int
    pgn: int = PLAN_BODY_PGN


@dataclass(frozen=True)
class Abort:
    reason: int
    pgn: int = PLAN_BODY_PGN


@dataclass(frozen=True)
class DataPacket:
    sequence: int
    data: bytes


Message = Rts | Cts | Dpo | Eoma | Abort | DataPacket


@dataclass(frozen=True)
class Parsed:
    kind: Kind
    message: Message
    source: int
    destination: int


def kind_for(size_b: int) -> Kind:
    """TP for what fits it (1,785 bytes), ETP beyond: ISO 11783-3 starts where J1939-21 ends."""
    return "tp" if size_b <= TP_MAX_B else "etp"


def frame_time_s(bitrate_bit_s: int) -> float:
    return FRAME_BITS_WORST_CASE / bitrate_bit_s


def packet_count(size_b: int) -> int:
    return -(-size_b // PACKET_DATA_B)


def packet_data(body: bytes, packet: int) -> bytes:
    """Packet ``packet``'s 7 bytes (1-based), the last one filled with 0xFF."""
    chunk = body[(packet - 1) * PACKET_DATA_B : packet * PACKET_DATA_B]
    return chunk + bytes([NOT_AVAILABLE]) * (PACKET_DATA_B - len(chunk))


def _pgn_bytes(pgn: int) -> bytes:
    return pgn.to_bytes(3, "little")


def _cm_data(message: Message, kind: Kind) -> bytes:
    ff = NOT_AVAILABLE
    if isinstance(message, Rts):
        if kind == "tp":
            head = bytes([_RTS[kind]]) + message.size_b.to_bytes(2, "little")
            return head + bytes([packet_count(message.size_b), message.max_per_cts]) + _pgn_bytes(message.pgn)
        return bytes([_RTS[kind]]) + message.size_b.to_bytes(4, "little") + _pgn_bytes(message.pgn)
    if isinstance(message, Cts):
        if kind == "tp":
            return bytes([_CTS[kind], message.count, message.next_packet, ff, ff]) + _pgn_bytes(message.pgn)
        return bytes([_CTS[kind], message.count]) + message.next_packet.to_bytes(3, "little") + _pgn_bytes(message.pgn)
    if isinstance(message, Dpo):
        assert kind == "etp", "TP has no DPO"
        return bytes([DPO, message.count]) + message.offset.to_bytes(3, "little") + _pgn_bytes(message.pgn)
    if isinstance(message, Eoma):
        if kind == "tp":
            head = bytes([_EOMA[kind]]) + message.size_b.to_bytes(2, "little")
            return head + bytes([packet_count(message.size_b), ff]) + _pgn_bytes(message.pgn)
        return bytes([_EOMA[kind]]) + message.size_b.to_bytes(4, "little") + _pgn_bytes(message.pgn)
    if isinstance(message, Abort):
        return bytes([ABORT, message.reason, ff, ff, ff]) + _pgn_bytes(message.pgn)
    raise TypeError(f"{message!r} is a data packet, not a connection-management message")


def encode(message: Message, kind: Kind, source: int, destination: int) -> CanFrame:
    if isinstance(message, DataPacket):
        data = bytes([message.sequence]) + message.data
        return CanFrame(frame_id(PRIORITY, _DT_PGN[kind], source, destination), data)
    return CanFrame(frame_id(PRIORITY, _CM_PGN[kind], source, destination), _cm_data(message, kind))


def _parse_cm(kind: Kind, data: bytes) -> Message | None:
    control, pgn = data[0], int.from_bytes(data[5:8], "little")
    if control == _RTS[kind]:
        size = int.from_bytes(data[1:3] if kind == "tp" else data[1:5], "little")
        return Rts(size, pgn, data[4] if kind == "tp" else MAX_PACKETS_PER_CTS)
    if control == _CTS[kind]:
        return Cts(data[1], data[2] if kind == "tp" else int.from_bytes(data[2:5], "little"), pgn)
    if control == DPO and kind == "etp":
        return Dpo(data[1], int.from_bytes(data[2:5], "little"), pgn)
    if control == _EOMA[kind]:
        return Eoma(int.from_bytes(data[1:3] if kind == "tp" else data[1:5], "little"), pgn)
    if control == ABORT:
        return Abort(data[1], pgn)
    return None  # BAM and anything else: not a connection this bridge holds


def parse(frame: CanFrame) -> Parsed | None:
    """The transport message a frame carries, or None if it is not a TP/ETP frame of 8 bytes."""
    if len(frame.data) != 8:
        return None
    pgn = pgn_of(frame.arbitration_id)
    source, destination = addresses_of(frame.arbitration_id)
    for kind in KINDS:
        if pgn == _CM_PGN[kind]:
            message = _parse_cm(kind, frame.data)
            return None if message is None else Parsed(kind, message, source, destination)
        if pgn == _DT_PGN[kind]:
            return Parsed(kind, DataPacket(frame.data[0], frame.data[1:]), source, destination)
    return None
