"""Encode and decode the bridge's frames through cantools and the repository's DBC.

Scaling and range checks are the DBC's: a value outside a signal's range raises
:class:`SignalRangeError` with a sentence naming the signal, the value and the range, never a
silently clipped frame. Each frame's
integrity field is filled and checked here:

- plan-transfer frames (manifest, command, result) end in a CRC-8 (SAE J1850) over
  bytes 0-6 and both addresses, so a frame meant for another node or altered on the way is dropped;
- a plan's body goes over J1939-21 TP or ISO 11783-3 ETP (transport_frames.py), whose frames the DBC
  describes for log decoding; its integrity is the manifest's CRC-32 and MAC;
- live setpoints and the position/attitude telemetry carry J1939-71's 4-bit rolling counter and checksum.
"""

from __future__ import annotations

from collections.abc import Mapping
from copy import deepcopy
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import cantools
from cantools.database.can import Database, Message
from cantools.database.errors import DecodeError, EncodeError

from worksite_engine.bridge.errors import FrameError, SignalRangeError
from worksite_engine.bridge.frames import CanFrame
from worksite_engine.bridge.j1939 import GLOBAL_ADDRESS, crc8_j1850, j1939_checksum, pgn_of, with_addresses

DBC_PATH = Path(__file__).with_name("worksite.dbc")

PLAN_TRANSFER = "PlanTransfer"
# PlanTransfer's multiplexer values (the DBC's Function value table).
MANIFEST_1, MANIFEST_2, MANIFEST_3, MANIFEST_4 = 0x10, 0x11, 0x12, 0x13
MANIFEST_5, MANIFEST_6 = 0x14, 0x15  # the plan's site origin (x, y)
MANIFEST_7 = 0x16  # the manifest's own MAC (secure.py), checked before it may start or replace a transfer
MANIFESTS = (MANIFEST_1, MANIFEST_2, MANIFEST_3, MANIFEST_4, MANIFEST_5, MANIFEST_6, MANIFEST_7)
SETPOINT_POSE, SETPOINT_ATTITUDE, SETPOINT_DRIVE = 0x20, 0x21, 0x22
COMMAND = 0x30
RESULT = 0x42
# Authentication (secure.py): these carry a MAC in place of a CRC-8.
SETPOINT_AUTH, COMMAND_AUTH, FRESHNESS_SYNC = 0x23, 0x31, 0x43
_CRC_FUNCTIONS = {
    MANIFEST_1: "M1Crc8",
    MANIFEST_2: "M2Crc8",
    MANIFEST_3: "M3Crc8",
    MANIFEST_4: "M4Crc8",
    MANIFEST_5: "M5Crc8",
    MANIFEST_6: "M6Crc8",
    COMMAND: "CmdCrc8",
    RESULT: "ResCrc8",
}
# Frames with a J1939 counter and checksum: multiplexer value (or None) -> the signals' name prefix.
_COUNTED: dict[tuple[str, int | None], str] = {
    (PLAN_TRANSFER, SETPOINT_POSE): "Pose",
    (PLAN_TRANSFER, SETPOINT_ATTITUDE): "Att",
    (PLAN_TRANSFER, SETPOINT_DRIVE): "Drv",
    ("SitePosition", None): "Pos",
    ("SiteAttitude", None): "Attitude",
}


@dataclass(frozen=True)
class Decoded:
    name: str
    signals: dict[str, float]
    source: int
    destination: int  # 0xFF for broadcast PGNs
    timestamp_s: float

    @property
    def function(self) -> int | None:
        value = self.signals.get("Function")
        return None if value is None else int(value)


@lru_cache(maxsize=1)
def database() -> Database:
    """The bridge's DBC, loaded once (strict: overlapping signals are an error)."""
    loaded = cantools.database.load_file(DBC_PATH, strict=True)
    assert isinstance(loaded, Database)
    return loaded


@lru_cache(maxsize=1)
def _by_pgn() -> dict[int, Message]:
    return {pgn_of(message.frame_id): message for message in database().messages}


def _counted_prefix(name: str, function: int | None) -> str | None:
    return _COUNTED.get((name, function)) or _COUNTED.get((name, None))


def signal_range(name: str, signal: str) -> tuple[float, float, str]:
    """(minimum, maximum, unit) of ``signal`` in DBC message ``name``, scaled (the DBC's own bracket)."""
    found = database().get_message_by_name(name).get_signal_by_name(signal)
    assert found.minimum is not None and found.maximum is not None  # every signal of the bridge's DBC has a range
    return float(found.minimum), float(found.maximum), found.unit or ""


def out_of_range(message: Message, values: Mapping[str, float]) -> str | None:
    """A sentence naming the first signal whose value is outside its DBC range, or None."""
    for signal in message.signals:
        if signal.name not in values or signal.minimum is None or signal.maximum is None:
            continue
        value = float(values[signal.name])
        if not signal.minimum <= value <= signal.maximum:
            unit = f" {signal.unit}" if signal.unit else ""
            return (
                f"{message.name}'s signal {signal.name} cannot carry {value:,.10g}{unit}: "
                f"its range is {signal.minimum:,.10g} to {signal.maximum:,.10g}{unit} (worksite.dbc)"
            )
    return None


def _check_bytes(data: bytearray, source: int, destination: int) -> bytes:
    return bytes(data[0:7]) + bytes((source, destination))


def encode(
    name: str,
    signals: Mapping[str, float],
    source: int,
    destination: int = GLOBAL_ADDRESS,
) -> CanFrame:
    """One frame of DBC message ``name`` from ``source`` to ``destination``, integrity field filled in.

    A rolling counter is the caller's (``<prefix>Counter``); the checksum and CRCs are computed here.
    """
    message = database().get_message_by_name(name)
    function = int(signals["Function"]) if "Function" in signals else None
    values = dict(signals)
    crc_signal = _CRC_FUNCTIONS.get(function) if function is not None else None
    if crc_signal is not None:
        values[crc_signal] = 0
    prefix = _counted_prefix(name, function)
    if prefix is not None:
        values[f"{prefix}Checksum"] = 0
    problem = out_of_range(message, values)
    if problem is not None:
        raise SignalRangeError(problem)
    try:
        # Unused bits are 1s: J1939-71's "not available", so a reader never sees a field we did not fill as zero.
        data = bytearray(message.encode(values, strict=True, scaling=True, padding=True))
    except (EncodeError, KeyError, ValueError) as exc:
        raise SignalRangeError(f"cannot encode {name}: {exc}") from exc
    arbitration_id = with_addresses(message.frame_id, source, destination)
    if crc_signal is not None:
        data[7] = crc8_j1850(_check_bytes(data, source, destination))
    elif prefix is not None:
        counter = data[7] & 0x0F
        data[7] = counter | (j1939_checksum(bytes(data[:7]), counter, arbitration_id) << 4)
    return CanFrame(arbitration_id, bytes(data))


def decode(frame: CanFrame) -> Decoded:
    """Decode a frame and verify its CRC or checksum; :class:`FrameError` if it is not ours or fails."""
    message = _by_pgn().get(pgn_of(frame.arbitration_id))
    if message is None:
        raise FrameError(f"PGN 0x{pgn_of(frame.arbitration_id):05X} is not in the bridge's DBC")
    if len(frame.data) != message.length:
        raise FrameError(f"{message.name} has {len(frame.data)} bytes, the DBC says {message.length}")
    try:
        raw = message.decode(frame.data, decode_choices=False, scaling=True)
    except (DecodeError, KeyError, ValueError) as exc:
        raise FrameError(f"cannot decode {message.name}: {exc}") from exc
    assert isinstance(raw, dict)
    signals = {key: float(value) for key, value in raw.items()}  # type: ignore[arg-type]  # no choices: numbers
    source = frame.arbitration_id & 0xFF
    pdu_format = (frame.arbitration_id >> 16) & 0xFF
    destination = (frame.arbitration_id >> 8) & 0xFF if pdu_format < 240 else GLOBAL_ADDRESS
    data = bytearray(frame.data)
    function = int(signals["Function"]) if "Function" in signals else None
    crc_signal = _CRC_FUNCTIONS.get(function) if function is not None else None
    prefix = _counted_prefix(message.name, function)
    if crc_signal is not None:
        if data[7] != crc8_j1850(_check_bytes(data, source, destination)):
            raise FrameError(f"{message.name} from 0x{source:02X} fails its CRC-8")
    elif prefix is not None:
        counter = data[7] & 0x0F
        if data[7] >> 4 != j1939_checksum(bytes(data[:7]), counter, frame.arbitration_id):
            raise FrameError(f"{message.name} from 0x{source:02X} fails its checksum")
    return Decoded(message.name, signals, source, destination, frame.timestamp_s)


def site_dbc(vehicle_addresses: list[int], gateway_address: int) -> str:
    """The DBC with one copy of each message per real address pair, for tools that match identifiers exactly.

    ``cantools decode`` compares whole identifiers (or masked ones, which cannot tell a PDU1 destination from a
    PDU2 group extension), so a log from vehicle 0x05 decodes against this file and not against the template.
    """
    template = database()
    site = cantools.database.can.Database(
        messages=[], nodes=template.nodes, buses=template.buses, version=template.version, dbc_specifics=template.dbc
    )
    for message in template.messages:  # network management the gateway sends too (J1939-81, -21; issue 26)
        if "Gateway" in message.senders and "Vehicle" in message.senders:  # claims, global Requests, acks
            copy = deepcopy(message)
            copy.frame_id = with_addresses(message.frame_id, gateway_address)
            copy.name = f"{message.name}_{gateway_address:02X}_{GLOBAL_ADDRESS:02X}"
            site.messages.append(copy)
    for vehicle in vehicle_addresses:
        for message in template.messages:
            routes = [(gateway_address, vehicle)] if message.senders == ["Gateway"] else [(vehicle, GLOBAL_ADDRESS)]
            if message.name in (PLAN_TRANSFER, "TpCm", "EtpCm"):
                routes.append((vehicle, gateway_address))  # results and CTSs come back on the same PGN
            for source, destination in routes:
                copy = deepcopy(message)
                copy.frame_id = with_addresses(message.frame_id, source, destination)
                copy.name = f"{message.name}_{source:02X}_{destination:02X}"
                site.messages.append(copy)
    site.refresh()
    return str(site.as_dbc_string())
