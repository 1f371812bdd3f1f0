"""A plan's manifest: what the vehicle checks before it runs a plan.

The MAC is HMAC-SHA256 under the vehicle's own key over the manifest's fields and the payload,
truncated to 64 bits (decision #306): a forged or altered plan fails it, and a plan made for one
vehicle fails on another.

The manifest also states the plan's site origin (whole metres, site coordinates): the plan's poses
are metres from it, so a plan fits the DBC's +-8.4 km pose signals on a site of any CRS, and the
vehicle adds it back (:mod:`~worksite_engine.bridge.site_origin`). The MAC covers it: a plan moved
by an altered origin is refused like any other altered plan.
"""

from __future__ import annotations

import hashlib
import hmac
import struct
import zlib
from dataclasses import dataclass, replace

from worksite_engine.bridge import codec
from worksite_engine.bridge.frames import CanFrame
from worksite_engine.bridge.secure import macs_equal, manifest_header_mac

CHUNK_SIZE_B = 5  # the unit the manifest counts the body in (chunk count x size = its length; decision 870)
MAC_BYTES = 8
_MAC_FIELDS = struct.Struct("<IIHBIii")


@dataclass(frozen=True)
class Manifest:
    plan_id: int
    sequence: int
    chunk_count: int
    chunk_size_b: int
    payload_crc32: int
    mac: int  # the first 8 bytes of the HMAC, big-endian
    origin_x_m: int = 0  # the site origin the plan's poses are relative to, whole metres
    origin_y_m: int = 0
    header_mac: int = 0  # Manifest7: the manifest's own MAC (secure.py), checked at the manifest

    @property
    def session_tag(self) -> int:
        return session_tag(self.plan_id, self.sequence)

    def header_mac_under(self, key: bytes) -> int:
        return manifest_header_mac(
            key,
            self.plan_id,
            self.sequence,
            self.chunk_count,
            self.chunk_size_b,
            self.payload_crc32,
            self.mac,
            (self.origin_x_m, self.origin_y_m),
        )

    def authentic(self, key: bytes) -> bool:
        """Whether the manifest itself was made with ``key`` (its sequence is its freshness)."""
        return macs_equal(self.header_mac, self.header_mac_under(key))


def session_tag(plan_id: int, sequence: int) -> int:
    """8 bits naming one transfer, mixed into every chunk's CRC; the same for a resumed transfer."""
    return zlib.crc32(struct.pack("<II", plan_id, sequence)) & 0xFF


def padded(payload: bytes, chunk_size_b: int = CHUNK_SIZE_B) -> bytes:
    """The payload padded with zeros to whole chunks (its own header says where the setpoints end)."""
    return payload + bytes(-len(payload) % chunk_size_b)


def plan_mac(
    key: bytes,
    plan_id: int,
    sequence: int,
    chunk_count: int,
    chunk_size_b: int,
    crc32: int,
    body: bytes,
    origin_m: tuple[int, int] = (0, 0),
) -> int:
    fields = _MAC_FIELDS.pack(plan_id, sequence, chunk_count, chunk_size_b, crc32, *origin_m)
    return int.from_bytes(hmac.new(key, fields + body, hashlib.sha256).digest()[:MAC_BYTES], "big")


def build_manifest(
    plan_id: int, sequence: int, payload: bytes, key: bytes, origin_m: tuple[int, int] = (0, 0)
) -> tuple[Manifest, bytes]:
    """The manifest and the padded payload it describes; ``origin_m`` is the site origin its poses are from."""
    body = padded(payload)
    count = len(body) // CHUNK_SIZE_B
    crc = zlib.crc32(body)
    mac = plan_mac(key, plan_id, sequence, count, CHUNK_SIZE_B, crc, body, origin_m)
    unsigned = Manifest(plan_id, sequence, count, CHUNK_SIZE_B, crc, mac, *origin_m)
    return replace(unsigned, header_mac=unsigned.header_mac_under(key)), body


def verify(manifest: Manifest, body: bytes, key: bytes) -> str | None:
    """None if the body matches the manifest under ``key``; otherwise which check failed ("crc" or "mac")."""
    if zlib.crc32(body) != manifest.payload_crc32:
        return "crc"
    expected = plan_mac(
        key,
        manifest.plan_id,
        manifest.sequence,
        manifest.chunk_count,
        manifest.chunk_size_b,
        manifest.payload_crc32,
        body,
        (manifest.origin_x_m, manifest.origin_y_m),
    )
    return None if hmac.compare_digest(expected.to_bytes(8, "big"), manifest.mac.to_bytes(8, "big")) else "mac"


def manifest_frames(manifest: Manifest, source: int, destination: int) -> list[CanFrame]:
    parts: list[dict[str, float]] = [
        {"Function": codec.MANIFEST_1, "M1PlanId": manifest.plan_id, "M1ChunkCount": manifest.chunk_count},
        {
            "Function": codec.MANIFEST_2,
            "M2Sequence": manifest.sequence,
            "M2ChunkSize": manifest.chunk_size_b,
            "M2SessionTag": manifest.session_tag,
        },
        {"Function": codec.MANIFEST_3, "M3PayloadCrc32": manifest.payload_crc32, "M3MacHigh": manifest.mac >> 48},
        {"Function": codec.MANIFEST_4, "M4MacLow": manifest.mac & ((1 << 48) - 1)},
        {"Function": codec.MANIFEST_5, "M5OriginX": manifest.origin_x_m, "M5SessionTag": manifest.session_tag},
        {"Function": codec.MANIFEST_6, "M6OriginY": manifest.origin_y_m, "M6SessionTag": manifest.session_tag},
        {"Function": codec.MANIFEST_7, "M7HeaderMac": manifest.header_mac, "M7SessionTag": manifest.session_tag},
    ]
    return [codec.encode(codec.PLAN_TRANSFER, values, source, destination) for values in parts]


class ManifestAssembler:
    """Collects the seven manifest frames (in any order, duplicates harmless) into a manifest."""

    def __init__(self) -> None:
        self._parts: dict[int, dict[str, float]] = {}

    def add(self, function: int, signals: dict[str, float]) -> Manifest | None:
        self._parts[function] = signals
        if len(self._parts) < len(codec.MANIFESTS):
            return None
        m1, m2, m3, m4, m5, m6, m7 = (self._parts[f] for f in codec.MANIFESTS)
        manifest = Manifest(
            int(m1["M1PlanId"]),
            int(m2["M2Sequence"]),
            int(m1["M1ChunkCount"]),
            int(m2["M2ChunkSize"]),
            int(m3["M3PayloadCrc32"]),
            (int(m3["M3MacHigh"]) << 48) | int(m4["M4MacLow"]),
            int(m5["M5OriginX"]),
            int(m6["M6OriginY"]),
            int(m7["M7HeaderMac"]),
        )
        tags = {int(m2["M2SessionTag"]), int(m5["M5SessionTag"]), int(m6["M6SessionTag"]), int(m7["M7SessionTag"])}
        if tags != {manifest.session_tag}:
            # Parts of two manifests (a late frame of an earlier one): keep collecting.
            return None
        self._parts.clear()
        return manifest
