"""DM1 (J1939-73) and Requests (J1939-21), frame by frame: DTC layout, lamps, 1 s period, BAM, NACKs."""

from __future__ import annotations

from worksite_engine.bridge.address_claim import claim_frame, request_frame, vehicle_name
from worksite_engine.bridge.diagnostics import (
    BAM_PACKET_GAP_S,
    PGN_DM1,
    PGN_TP_CM,
    PGN_TP_DT,
    STREAM_TIMEOUT,
    Dm1Listener,
    Dm1Sender,
    Dtc,
    plan_refused,
)
from worksite_engine.bridge.frames import CanFrame
from worksite_engine.bridge.j1939 import addresses_of, pgn_of
from worksite_engine.bridge.network_manners import NetworkManners
from worksite_engine.bridge.requests import NACK, PGN_ACKNOWLEDGEMENT, RequestResponder, parse_acknowledgement
from worksite_engine.bridge.transfer_codes import ResultCode


def test_a_dtc_packs_its_19_bit_spn_fmi_and_occurrence_count() -> None:
    dtc = Dtc(spn=520194, fmi=19, occurrences=3)  # 0x7F002
    data = dtc.to_bytes()
    assert data == bytes((0x02, 0xF0, (0x7 << 5) | 19, 3))  # SPN bits 17-19 ride over the FMI (J1939-73)
    assert Dtc.from_bytes(data) == dtc
    assert Dtc.from_bytes(Dtc(639, 9, 1).to_bytes()) == Dtc(639, 9, 1)


def test_dm1_with_no_dtc_then_a_stream_timeout_then_none_again() -> None:
    dm1 = Dm1Sender(0x85)
    (idle,) = dm1.on_tick(0.0)
    assert pgn_of(idle.arbitration_id) == PGN_DM1 and addresses_of(idle.arbitration_id) == (0x85, 0xFF)
    assert idle.data == bytes((0x00, 0xFF, 0, 0, 0, 0, 0xFF, 0xFF))  # lamps off, no DTC, unused bytes 0xFF
    assert dm1.on_tick(0.5) == []  # once a second
    dm1.set_active(STREAM_TIMEOUT, 0.6)
    (stopped,) = dm1.on_tick(0.6)  # a change goes out at once
    assert stopped.data[0] == 0b0000_0100  # amber warning lamp on
    assert Dtc.from_bytes(stopped.data[2:6]) == Dtc(639, 9, 1) and stopped.data[6:] == b"\xff\xff"
    dm1.clear(STREAM_TIMEOUT, 0.7)
    dm1.set_active(STREAM_TIMEOUT, 0.8)
    (again,) = dm1.on_tick(0.8)
    assert Dtc.from_bytes(again.data[2:6]).occurrences == 2  # OC counts each time it became active


def test_two_dtcs_go_by_bam_and_a_listener_reassembles_them() -> None:
    dm1 = Dm1Sender(0x85)
    dm1.set_active(STREAM_TIMEOUT, 0.0)
    dm1.set_active(plan_refused(ResultCode.BAD_MAC), 0.0)
    first = dm1.on_tick(0.0)
    assert len(first) == 1 and pgn_of(first[0].arbitration_id) == PGN_TP_CM
    announce = first[0].data
    assert announce[0] == 32 and announce[1] | announce[2] << 8 == 10 and announce[3] == 2
    assert int.from_bytes(announce[5:8], "little") == PGN_DM1
    assert dm1.on_tick(BAM_PACKET_GAP_S / 2) == []  # J1939-21: 50-200 ms between a BAM's packets
    (one,) = dm1.on_tick(BAM_PACKET_GAP_S)
    (two,) = dm1.on_tick(2 * BAM_PACKET_GAP_S)
    assert pgn_of(one.arbitration_id) == pgn_of(two.arbitration_id) == PGN_TP_DT and (one.data[0], two.data[0]) == (
        1,
        2,
    )
    assert two.data[4:] == b"\xff" * 4  # 10 bytes: the last packet's unused bytes are 0xFF
    listener = Dm1Listener()
    assert [listener.on_frame(f) for f in (*first, one, two)] == [None, None, 0x85]
    dtcs, amber = listener.latest[0x85]
    assert amber and set(dtcs) == {Dtc(639, 9, 1), Dtc(520194, 19, 1)}


def test_requests_are_answered_for_what_the_node_sends_and_nacked_otherwise() -> None:
    responder = RequestResponder()
    responder.answer(PGN_DM1, lambda requester: [claim_frame(vehicle_name(b"k" * 32), 0x85)])
    assert len(responder.on_frame(request_frame(PGN_DM1, 0x80, 0x85), 0x85)) == 1
    assert len(responder.on_frame(request_frame(PGN_DM1, 0x80), 0x85)) == 1  # global: answered too
    (nack,) = responder.on_frame(request_frame(0xFEEE, 0x80, 0x85), 0x85)  # ET1: we do not send it
    assert pgn_of(nack.arbitration_id) == PGN_ACKNOWLEDGEMENT and addresses_of(nack.arbitration_id) == (0x85, 0xFF)
    assert parse_acknowledgement(nack) == (NACK, 0xFEEE, 0x80) and nack.data[1:4] == b"\xff\xff\xff"
    assert responder.on_frame(request_frame(0xFEEE, 0x80), 0x85) == []  # global: no NACK (J1939-21)
    assert responder.on_frame(request_frame(0xFEEE, 0x80, 0x86), 0x85) == []  # another node's


def test_the_manners_answer_with_the_latest_telemetry_frame_only_once_claimed() -> None:
    manners = NetworkManners(vehicle_name(b"k" * 32), 0x85)
    manners.answer_with_latest([0xF004])
    manners.start(0.0)
    eec1 = request_frame(0xF004, 0x80, 0x85)
    assert manners.on_frame(eec1, 0.1) == []  # still claiming: nothing but claim traffic
    manners.on_tick(0.3)
    assert manners.on_frame(eec1, 0.3) == []  # nothing sent yet to answer with
    sent = CanFrame(0x0CF00485, bytes(range(8)))
    manners.sent([sent])
    assert manners.on_frame(eec1, 0.4) == [sent]
    dm1_answer = manners.on_frame(request_frame(PGN_DM1, 0x80, 0x85), 0.5)
    assert len(dm1_answer) == 1 and pgn_of(dm1_answer[0].arbitration_id) == PGN_DM1
