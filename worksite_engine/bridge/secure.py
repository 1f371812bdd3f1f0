"""Authentication of everything that can move or stop the machine: MACs under the vehicle's key, with freshness.

In the manner of AUTOSAR SecOC and J1939-91C: each authenticated message carries a truncated
HMAC-SHA256 under the vehicle's own key and a freshness value the vehicle checks (decision #860).

- **Manifest** (``Manifest7``): a 48-bit MAC over the manifest's fields. Its sequence number is the
  freshness (per vehicle, only ever grows, already kept across restarts), so the vehicle can tell an
  authentic new manifest from a forged one before it lets it start or replace a transfer.
- **Commands** (RunPlan, Stop, StartStream; ``Command`` then ``CommandAuth``) and **setpoints**
  (``SetpointPose/Attitude/Drive`` then ``SetpointAuth``): one 32-bit freshness counter per vehicle,
  of which the frame carries the low 16 bits; the vehicle reconstructs the full value as the
  smallest above the last it accepted with those bits (SecOC's truncated freshness) and the MAC,
  computed over the full value, decides. Commands carry a 40-bit MAC, setpoints a 32-bit one.
- **FreshnessSync** (vehicle to gateway): the last freshness the vehicle accepted, under the
  vehicle's 24-bit MAC, sent with a refused command, so a restarted gateway (which keeps no counter)
  continues above it.

Each kind of message has its own label in the MAC input (domain separation), so a MAC of one kind
never verifies as another. Everything here is pure: bytes in, integers out.
"""

from __future__ import annotations

import hashlib
import hmac
import struct

from worksite_engine.bridge import codec
from worksite_engine.bridge.frames import CanFrame

FRESHNESS_LOW_BITS = 16
FRESHNESS_WINDOW = 1 << FRESHNESS_LOW_BITS
FRESHNESS_MAX = (1 << 32) - 1
# MAC lengths in bits, as the frames allow (SecOC profiles truncate to 24-64 bits; decision #860).
MANIFEST_MAC_BITS = 48
COMMAND_MAC_BITS = 40
SETPOINT_MAC_BITS = 32
SYNC_MAC_BITS = 24

_MANIFEST_LABEL = b"worksite/manifest/1"
_COMMAND_LABEL = b"worksite/command/1"
_SETPOINT_LABEL = b"worksite/setpoint/1"
_SYNC_LABEL = b"worksite/freshness-sync/1"
_MANIFEST_FIELDS = struct.Struct("<IIHBIQii")


def truncated_mac(key: bytes, label: bytes, message: bytes, bits: int) -> int:
    """The first ``bits`` bits of HMAC-SHA256(key, label | message), as an integer."""
    digest = hmac.new(key, label + b"\x00" + message, hashlib.sha256).digest()
    return int.from_bytes(digest[: (bits + 7) // 8], "big") >> (-bits % 8)


def macs_equal(a: int, b: int) -> bool:
    return hmac.compare_digest(a.to_bytes(8, "big"), b.to_bytes(8, "big"))


def manifest_header_mac(
    key: bytes,
    plan_id: int,
    sequence: int,
    chunk_count: int,
    chunk_size_b: int,
    crc32: int,
    plan_mac: int,
    origin_m: tuple[int, int],
) -> int:
    """The manifest's own MAC; the payload's checksums and the plan MAC already bind the plan to its addresses."""
    fields = _MANIFEST_FIELDS.pack(plan_id, sequence, chunk_count, chunk_size_b, crc32, plan_mac, *origin_m)
    return truncated_mac(key, _MANIFEST_LABEL, fields, MANIFEST_MAC_BITS)


def reconstruct_freshness(last_accepted: int, low_bits: int) -> int:
    """The smallest freshness above ``last_accepted`` whose low 16 bits are ``low_bits`` (may exceed 32 bits)."""
    first = last_accepted + 1
    return first + ((low_bits - first) % FRESHNESS_WINDOW)


def command_mac(key: bytes, command_data7: bytes, freshness: int, source: int, destination: int) -> int:
    message = command_data7 + struct.pack("<I", freshness) + bytes((source, destination))
    return truncated_mac(key, _COMMAND_LABEL, message, COMMAND_MAC_BITS)


def setpoint_mac(key: bytes, frames_data: bytes, counter: int, freshness: int, source: int, destination: int) -> int:
    message = frames_data + struct.pack("<BI", counter & 0x0F, freshness) + bytes((source, destination))
    return truncated_mac(key, _SETPOINT_LABEL, message, SETPOINT_MAC_BITS)


def sync_mac(key: bytes, freshness: int, source: int, destination: int) -> int:
    message = struct.pack("<I", freshness) + bytes((source, destination))
    return truncated_mac(key, _SYNC_LABEL, message, SYNC_MAC_BITS)


def command_frames(
    key: bytes, code: int, plan_id: int, freshness: int, source: int, destination: int
) -> list[CanFrame]:
    """A ``Command`` and its ``CommandAuth``: the command's bytes 0-6 under the MAC with the full freshness."""
    command = codec.encode(
        codec.PLAN_TRANSFER, {"Function": codec.COMMAND, "CmdCode": code, "CmdPlanId": plan_id}, source, destination
    )
    mac = command_mac(key, command.data[:7], freshness, source, destination)
    auth = codec.encode(
        codec.PLAN_TRANSFER,
        {"Function": codec.COMMAND_AUTH, "CaFreshness": freshness % FRESHNESS_WINDOW, "CaMac": mac},
        source,
        destination,
    )
    return [command, auth]


def setpoint_auth_frame(
    key: bytes, setpoint_frames: list[CanFrame], freshness: int, source: int, destination: int
) -> CanFrame:
    """The ``SetpointAuth`` frame that follows a setpoint's three frames (their counter is the sample index mod 16)."""
    counter = setpoint_frames[0].data[7] & 0x0F
    data = b"".join(frame.data for frame in setpoint_frames)
    mac = setpoint_mac(key, data, counter, freshness, source, destination)
    return codec.encode(
        codec.PLAN_TRANSFER,
        {
            "Function": codec.SETPOINT_AUTH,
            "SaCounter": counter,
            "SaFreshness": freshness % FRESHNESS_WINDOW,
            "SaMac": mac,
        },
        source,
        destination,
    )


def sync_frame(key: bytes, freshness: int, source: int, destination: int) -> CanFrame:
    return codec.encode(
        codec.PLAN_TRANSFER,
        {
            "Function": codec.FRESHNESS_SYNC,
            "FsFreshness": freshness,
            "FsMac": sync_mac(key, freshness, source, destination),
        },
        source,
        destination,
    )
