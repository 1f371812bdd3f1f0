"""J1939 identifiers and the two integrity checks the DBC's frames carry.

Identifiers follow SAE J1939-21: priority (3 bits), data page, PDU format, PDU specific, source address.
PDU1 formats (PF < 240) are destination-specific: PS is the destination address.
"""

from __future__ import annotations

GLOBAL_ADDRESS = 0xFF
# J1939-11/-14: 250 kbit/s is the heavy-equipment default (500 kbit/s for -14 networks).
DEFAULT_BITRATE_BIT_S = 250_000
# Default addresses. 0x80 lies in J1939's self-configurable range (128-247), and so do the vehicles' 0x81-0xF7
# (address_claim.VEHICLE_ADDRESSES; decision #882): clear of the preassigned 0-127. Each node claims its own.
GATEWAY_ADDRESS = 0x80


def pgn_of(arbitration_id: int) -> int:
    """The PGN: data page and PDU format, with PDU specific only for broadcast (PDU2) formats."""
    pdu_format = (arbitration_id >> 16) & 0xFF
    page = (arbitration_id >> 24) & 0x3
    return (page << 16) | (pdu_format << 8) | (0 if pdu_format < 240 else (arbitration_id >> 8) & 0xFF)


def addresses_of(arbitration_id: int) -> tuple[int, int]:
    """(source, destination) of an identifier; destination is 0xFF for broadcast (PDU2) PGNs."""
    pdu_format = (arbitration_id >> 16) & 0xFF
    destination = (arbitration_id >> 8) & 0xFF if pdu_format < 240 else GLOBAL_ADDRESS
    return arbitration_id & 0xFF, destination


def frame_id(priority: int, pgn: int, source: int, destination: int = GLOBAL_ADDRESS) -> int:
    """A 29-bit identifier for ``pgn`` from ``source``; ``destination`` replaces PS for PDU1 PGNs.

    (cantools.j1939.frame_id_pack does the same but costs ~0.2 ms a call, a fifth of a frame's slot at 1 ms.)
    """
    pdu_format = (pgn >> 8) & 0xFF
    pdu_specific = destination if pdu_format < 240 else pgn & 0xFF
    return (
        ((priority & 0x7) << 26) | ((pgn & 0x30000) << 8) | (pdu_format << 16) | (pdu_specific << 8) | (source & 0xFF)
    )


def with_addresses(template_id: int, source: int, destination: int = GLOBAL_ADDRESS) -> int:
    """The DBC's identifier with the real source (and, for PDU1, destination) address."""
    return frame_id((template_id >> 26) & 0x7, pgn_of(template_id), source, destination)


def j1939_checksum(data7: bytes, counter: int, arbitration_id: int) -> int:
    """4-bit checksum of J1939-71's TSC1 (SPN 4207): bytes 0-6, the counter and the 4 identifier bytes."""
    total = sum(data7) + (counter & 0x0F) + sum(arbitration_id.to_bytes(4, "little"))
    return ((total >> 4) + total) & 0x0F


def crc8_j1850(data: bytes, initial: int = 0xFF) -> int:
    """CRC-8 SAE J1850 (poly 0x1D, init 0xFF, final xor 0xFF), the CRC of AUTOSAR E2E profile 1."""
    crc = initial
    for byte in data:
        crc ^= byte
        for _ in range(8):
            crc = ((crc << 1) ^ 0x1D) & 0xFF if crc & 0x80 else (crc << 1) & 0xFF
    return crc ^ 0xFF
