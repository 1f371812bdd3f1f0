"""J1939-81 address claim, frame by frame: NAME layout, claim, settle, contention both ways, Cannot Claim, Requests."""

from __future__ import annotations

from worksite_engine.bridge.address_claim import (
    CANNOT_CLAIM_MAX_DELAY_S,
    CLAIM_SETTLE_S,
    NULL_ADDRESS,
    PGN_ADDRESS_CLAIMED,
    VEHICLE_ADDRESSES,
    AddressClaimer,
    J1939Name,
    claim_frame,
    gateway_name,
    request_frame,
    vehicle_name,
)
from worksite_engine.bridge.frames import CanFrame
from worksite_engine.bridge.j1939 import addresses_of, pgn_of


def _name(identity: int, arbitrary: bool = True) -> J1939Name:
    return J1939Name(identity, function=0x87, arbitrary_address_capable=arbitrary)


def test_the_name_packs_as_j1939_81_lays_it_out() -> None:
    name = J1939Name(
        identity_number=0x1ABCDE, function=0x87, arbitrary_address_capable=True, industry_group=3,
        vehicle_system=7, vehicle_system_instance=2, function_instance=5, ecu_instance=1, manufacturer_code=0x123,
    )  # fmt: skip
    # Bit by bit from J1939-81 4.1.1: identity 0-20, manufacturer 21-31, ECU instance 32-34, function instance
    # 35-39, function 40-47, reserved 48, vehicle system 49-55, its instance 56-59, industry group 60-62, AAC 63.
    expected = 0x1ABCDE | 0x123 << 21 | 1 << 32 | 5 << 35 | 0x87 << 40 | 7 << 49 | 2 << 56 | 3 << 60 | 1 << 63
    assert name.value == expected
    assert name.to_bytes() == expected.to_bytes(8, "little")
    assert J1939Name.from_bytes(name.to_bytes()) == name


def test_a_claim_is_pgn_60928_to_the_global_address_and_settles_after_250_ms() -> None:
    claimer = AddressClaimer(_name(10), 0x85, VEHICLE_ADDRESSES)
    (claim,) = claimer.start(0.0)
    assert pgn_of(claim.arbitration_id) == PGN_ADDRESS_CLAIMED and addresses_of(claim.arbitration_id) == (0x85, 0xFF)
    assert claim.arbitration_id >> 26 == 6 and claim.data == _name(10).to_bytes()
    assert not claimer.ready
    claimer.on_tick(CLAIM_SETTLE_S - 0.01)
    assert not claimer.ready
    claimer.on_tick(CLAIM_SETTLE_S)
    assert claimer.ready and claimer.address == 0x85


def test_the_lower_name_keeps_the_address_and_claims_it_again() -> None:
    claimer = AddressClaimer(_name(10), 0x85, VEHICLE_ADDRESSES)
    claimer.start(0.0)
    claimer.on_tick(1.0)
    answer = claimer.on_frame(claim_frame(_name(99), 0x85), 1.1)
    assert answer == [claim_frame(_name(10), 0x85)] and claimer.address == 0x85 and claimer.ready


def test_the_higher_arbitrary_name_moves_to_the_next_free_address() -> None:
    claimer = AddressClaimer(_name(99), 0x85, VEHICLE_ADDRESSES)
    claimer.start(0.0)
    claimer.on_frame(claim_frame(_name(50), 0x81), 0.05)  # 0x81 is taken too
    moved = claimer.on_frame(claim_frame(_name(10), 0x85), 0.1)
    assert moved == [claim_frame(_name(99), 0x82)] and claimer.address == 0x82 and not claimer.ready
    claimer.on_tick(0.1 + CLAIM_SETTLE_S)
    assert claimer.ready and claimer.claimed_by[0x85] == _name(10)


def test_a_name_that_cannot_move_sends_cannot_claim_and_falls_silent() -> None:
    claimer = AddressClaimer(gateway_name(99), 0x80)
    claimer.start(0.0)
    (cannot,) = claimer.on_frame(claim_frame(gateway_name(3), 0x80), 0.1)
    assert addresses_of(cannot.arbitration_id)[0] == NULL_ADDRESS and cannot.data == gateway_name(99).to_bytes()
    assert claimer.state == "lost" and not claimer.ready
    claimer.on_tick(5.0)
    assert not claimer.ready
    # A Request for Address Claimed: Cannot Claim again, after a pseudo-random 0-153 ms (J1939-81).
    assert claimer.on_frame(request_frame(PGN_ADDRESS_CLAIMED, 0x80 + 3), 6.0) == []
    assert claimer.on_tick(6.0 + CANNOT_CLAIM_MAX_DELAY_S + 0.001) == [claim_frame(gateway_name(99), NULL_ADDRESS)]


def test_own_echo_and_other_addresses_do_not_disturb_a_claim() -> None:
    claimer = AddressClaimer(_name(10), 0x85, VEHICLE_ADDRESSES)
    claimer.start(0.0)
    assert claimer.on_frame(claim_frame(_name(10), 0x85), 0.01) == []  # our own claim heard back
    assert claimer.on_frame(claim_frame(_name(1), 0x90), 0.02) == []  # another node, another address
    claimer.on_tick(1.0)
    assert claimer.ready and claimer.claimed_by == {0x90: _name(1)}
    # That node moves: the table follows it.
    claimer.on_frame(claim_frame(_name(1), 0x91), 2.0)
    assert claimer.claimed_by == {0x91: _name(1)}


def test_a_request_for_address_claimed_is_answered_with_the_claim() -> None:
    claimer = AddressClaimer(_name(10), 0x85, VEHICLE_ADDRESSES)
    claimer.start(0.0)
    claimer.on_tick(1.0)
    assert claimer.on_frame(request_frame(PGN_ADDRESS_CLAIMED, 0x80), 1.0) == [claim_frame(_name(10), 0x85)]
    assert claimer.on_frame(request_frame(PGN_ADDRESS_CLAIMED, 0x80, 0x85), 1.0) == [claim_frame(_name(10), 0x85)]
    assert claimer.on_frame(request_frame(PGN_ADDRESS_CLAIMED, 0x80, 0x86), 1.0) == []  # asked of another node
    assert claimer.on_frame(CanFrame(0x18EAFF80, b"\x00"), 1.0) == []  # too short to be a request


def test_vehicle_names_come_from_their_keys_and_differ() -> None:
    first, second = vehicle_name(b"a" * 32), vehicle_name(b"b" * 32)
    assert first == vehicle_name(b"a" * 32) and first != second
    assert first.arbitrary_address_capable and first.industry_group == 3 and first.function == 0x87
    assert not gateway_name(1).arbitrary_address_capable and gateway_name(1).function == 28
