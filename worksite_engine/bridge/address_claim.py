"""J1939-81 address claim: a 64-bit NAME per node, the claim, contention (the lower NAME wins) and Cannot Claim.

Pure: frames in, frames out, the clock passed in. A node sends Address Claimed (PGN 60928, to the
global address, its NAME as the 8 data bytes, little-endian) and waits 250 ms before any other traffic
(J1939-81 for addresses 128-247). A claim from another NAME for the same address is contention: the
lower NAME keeps the address and claims it again; the higher one, if it is arbitrary-address-capable,
claims the next free address of its range, and otherwise sends Cannot Claim (source address 254, the
NULL address) and falls silent. A Request for PGN 60928 is answered with the claim, or with Cannot
Claim after a pseudo-random 0-153 ms (J1939-81), so that several nodes without an address do not
collide. Every claim heard is kept, so a node knows which NAME holds which address.
"""

from __future__ import annotations

import hashlib
import hmac
import random
from collections.abc import Sequence
from dataclasses import dataclass

from worksite_engine.bridge.frames import CanFrame
from worksite_engine.bridge.j1939 import GLOBAL_ADDRESS, addresses_of, frame_id, pgn_of

PGN_ADDRESS_CLAIMED = 0xEE00  # 60928, J1939-81
PGN_REQUEST = 0xEA00  # 59904, J1939-21
NULL_ADDRESS = 0xFE  # 254: the source of Cannot Claim
CLAIM_PRIORITY = 6  # J1939-81's default for Address Claimed and Request
# J1939-81: after its claim, a node at a self-configurable address (128-247) waits 250 ms for contention
# before it sends anything else.
CLAIM_SETTLE_S = 0.25
CANNOT_CLAIM_MAX_DELAY_S = 0.153  # J1939-81: Cannot Claim answering a Request waits 0 to 153 ms, at random
# Self-configurable addresses (J1939 appendix B: 128-247; 0-127 and 248-253 are preassigned). The gateway
# takes 0x80, vehicles the rest: vehicle n of the old numbering (1-119) is 0x80 + n (decision #882).
SELF_CONFIGURABLE = range(0x80, 0xF8)
VEHICLE_ADDRESSES = range(0x81, 0xF8)

# NAME field values (J1939-81 and the SAE/ISO NAME listings, as published in isobus.net's export).
INDUSTRY_GROUP_CONSTRUCTION = 3
FUNCTION_LOADER_CONTROL = 0x87  # industry group 3, vehicle system 0: "Loader Control"
FUNCTION_OFF_VEHICLE_GATEWAY = 28  # global function: the node between the machines and the control centre
# No SAE-assigned manufacturer code: until the project has one, 0 (settable, docs/can-bridge.md).
MANUFACTURER_CODE = 0


@dataclass(frozen=True)
class J1939Name:
    """The 64-bit NAME (J1939-81 section 4.1.1); a lower value wins an address."""

    identity_number: int  # 21 bits, unique per node of one manufacturer and function
    function: int  # 8 bits
    arbitrary_address_capable: bool
    industry_group: int = INDUSTRY_GROUP_CONSTRUCTION  # 3 bits
    vehicle_system: int = 0  # 7 bits
    vehicle_system_instance: int = 0  # 4 bits
    function_instance: int = 0  # 5 bits
    ecu_instance: int = 0  # 3 bits
    manufacturer_code: int = MANUFACTURER_CODE  # 11 bits

    @property
    def value(self) -> int:
        return (
            (self.identity_number & 0x1FFFFF)
            | (self.manufacturer_code & 0x7FF) << 21
            | (self.ecu_instance & 0x7) << 32
            | (self.function_instance & 0x1F) << 35
            | (self.function & 0xFF) << 40
            | (self.vehicle_system & 0x7F) << 49
            | (self.vehicle_system_instance & 0xF) << 56
            | (self.industry_group & 0x7) << 60
            | int(self.arbitrary_address_capable) << 63
        )

    def to_bytes(self) -> bytes:
        return self.value.to_bytes(8, "little")

    @staticmethod
    def from_bytes(data: bytes) -> J1939Name:
        v = int.from_bytes(data[:8], "little")
        return J1939Name(
            identity_number=v & 0x1FFFFF,
            manufacturer_code=(v >> 21) & 0x7FF,
            ecu_instance=(v >> 32) & 0x7,
            function_instance=(v >> 35) & 0x1F,
            function=(v >> 40) & 0xFF,
            vehicle_system=(v >> 49) & 0x7F,
            vehicle_system_instance=(v >> 56) & 0xF,
            industry_group=(v >> 60) & 0x7,
            arbitrary_address_capable=bool(v >> 63),
        )


def vehicle_name(key: bytes) -> J1939Name:
    """A vehicle's NAME: its identity number is 21 bits of HMAC-SHA256 under its own key.

    The vehicle and the gateway (which holds every vehicle's key) compute the same NAME with no setting, it
    stays the same across restarts and readdressing, and 21 bits of a MAC say nothing usable about the key.
    """
    digest = hmac.new(key, b"worksite J1939 NAME identity", hashlib.sha256).digest()
    identity = int.from_bytes(digest[:3], "little") & 0x1FFFFF
    return J1939Name(identity, FUNCTION_LOADER_CONTROL, arbitrary_address_capable=True)


def gateway_name(identity_number: int) -> J1939Name:
    """The gateway's NAME: not arbitrary-address-capable, since the vehicles know it by its address."""
    return J1939Name(identity_number, FUNCTION_OFF_VEHICLE_GATEWAY, arbitrary_address_capable=False)


def claim_frame(name: J1939Name, address: int) -> CanFrame:
    return CanFrame(frame_id(CLAIM_PRIORITY, PGN_ADDRESS_CLAIMED, address, GLOBAL_ADDRESS), name.to_bytes())


def request_frame(pgn: int, source: int, destination: int = GLOBAL_ADDRESS) -> CanFrame:
    """A Request (PGN 59904) for ``pgn``: three data bytes, the requested PGN little-endian (J1939-21)."""
    return CanFrame(frame_id(CLAIM_PRIORITY, PGN_REQUEST, source, destination), pgn.to_bytes(3, "little"))


def parse_request(frame: CanFrame) -> tuple[int, int, int] | None:
    """(requester, destination, requested PGN) of a Request, or None for any other frame."""
    if pgn_of(frame.arbitration_id) != PGN_REQUEST or len(frame.data) < 3:
        return None
    source, destination = addresses_of(frame.arbitration_id)
    return source, destination, int.from_bytes(frame.data[:3], "little")


class AddressClaimer:
    """One node's address: claimed at start, defended, given up or moved under contention."""

    def __init__(self, name: J1939Name, preferred: int, candidates: Sequence[int] = (), seed: int | None = None):
        self.name = name
        self.preferred = preferred
        # Where an arbitrary-address-capable node goes when it loses: its range, preferred address first.
        self.candidates = [preferred, *(a for a in candidates if a != preferred)]
        self.address = preferred
        self.state = "unclaimed"  # claiming, claimed, lost
        self.claimed_by: dict[int, J1939Name] = {}  # address -> the NAME that holds it, from claims heard
        self._settled_at_s = 0.0
        self._cannot_claim_at_s: float | None = None
        self._random = random.Random(name.value if seed is None else seed)

    @property
    def ready(self) -> bool:
        """Whether the node may send anything but address-claim traffic."""
        return self.state == "claimed"

    def start(self, now_s: float) -> list[CanFrame]:
        return self._claim(self.preferred, now_s)

    def _claim(self, address: int, now_s: float) -> list[CanFrame]:
        self.address, self.state = address, "claiming"
        self._settled_at_s = now_s + CLAIM_SETTLE_S
        return [claim_frame(self.name, address)]

    def on_tick(self, now_s: float) -> list[CanFrame]:
        if self.state == "claiming" and now_s >= self._settled_at_s:
            self.state = "claimed"
        if self._cannot_claim_at_s is not None and now_s >= self._cannot_claim_at_s:
            self._cannot_claim_at_s = None
            return [claim_frame(self.name, NULL_ADDRESS)]
        return []

    def on_frame(self, frame: CanFrame, now_s: float) -> list[CanFrame]:
        pgn = pgn_of(frame.arbitration_id)
        if pgn == PGN_ADDRESS_CLAIMED and len(frame.data) >= 8:
            return self._on_claim(frame.arbitration_id & 0xFF, J1939Name.from_bytes(frame.data), now_s)
        request = parse_request(frame)
        if request is not None and request[2] == PGN_ADDRESS_CLAIMED:
            if request[1] in (GLOBAL_ADDRESS, self.address) or self.state == "lost":
                return self.answer_request(now_s)
        return []

    def answer_request(self, now_s: float) -> list[CanFrame]:
        """Our answer to a Request for Address Claimed: the claim, or Cannot Claim after its random delay."""
        if self.state == "lost":
            self._cannot_claim_at_s = now_s + self._random.uniform(0.0, CANNOT_CLAIM_MAX_DELAY_S)
            return []
        if self.state == "unclaimed":
            return []
        return [claim_frame(self.name, self.address)]

    def _on_claim(self, address: int, other: J1939Name, now_s: float) -> list[CanFrame]:
        if other == self.name:
            return []  # our own claim (an echo), or a twin, which no rule can settle
        for held, holder in list(self.claimed_by.items()):
            if holder == other and held != address:
                del self.claimed_by[held]  # it moved
        if address == NULL_ADDRESS:
            return []
        self.claimed_by[address] = other
        if self.state in ("unclaimed", "lost") or address != self.address:
            return []
        if self.name.value < other.value:
            return [claim_frame(self.name, self.address)]  # we keep it: say so again
        return self._lose(now_s)

    def _lose(self, now_s: float) -> list[CanFrame]:
        if self.name.arbitrary_address_capable:
            for address in self.candidates:
                if address not in self.claimed_by:
                    return self._claim(address, now_s)
        self.state, self.address = "lost", NULL_ADDRESS
        return [claim_frame(self.name, NULL_ADDRESS)]
