"""The plan's body on the wire is a standard J1939-21 TP or ISO 11783-3 ETP session that any decoder reassembles.

The decoder here is written from the standards' field layouts alone (identifier bits, control bytes, byte
positions), not from the bridge's code, and reassembles the frames as they arrived at the vehicle.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import pytest

from tests.bridge.transfer_harness import GATEWAY, VEHICLE, Trace, Vehicle, new_sender, reference_payload, run
from worksite_engine.bridge.frames import CanFrame

# PDU formats (identifier bits 16-23) of the transports' PGNs.
TP_CM_PF, TP_DT_PF = 0xEC, 0xEB  # J1939-21: PGN 60416 and 60160
ETP_CM_PF, ETP_DT_PF = 0xC8, 0xC7  # ISO 11783-3: PGN 51200 and 50944


@dataclass
class Session:
    size: int
    pgn: int
    extended: bool
    data: dict[int, bytes] = field(default_factory=dict)  # packet number -> 7 bytes
    offset: int = 0  # ETP: the last DPO's packet offset
    ctss: list[tuple[int, int]] = field(default_factory=list)  # (packets to send, next packet)


@dataclass
class Decoder:
    """A passive reader of one bus: reassembles every TP/ETP session it sees end with an EOMA."""

    sessions: dict[tuple[int, int], Session] = field(default_factory=dict)
    messages: list[tuple[int, int, int, bytes]] = field(default_factory=list)  # (source, destination, PGN, data)

    def feed(self, frame: CanFrame) -> None:
        ident, data = frame.arbitration_id, frame.data
        priority, pf, ps, sa = ident >> 26, (ident >> 16) & 0xFF, (ident >> 8) & 0xFF, ident & 0xFF
        assert priority == 7 or pf not in (TP_CM_PF, TP_DT_PF, ETP_CM_PF, ETP_DT_PF)
        if pf in (TP_CM_PF, ETP_CM_PF):
            assert len(data) == 8
            control, pgn = data[0], data[5] | data[6] << 8 | data[7] << 16
            if control == 16:  # TP.CM_RTS: size in bytes 2-3, packets in byte 4
                self.sessions[(sa, ps)] = Session(data[1] | data[2] << 8, pgn, False)
                assert data[3] == -(-self.sessions[(sa, ps)].size // 7)
            elif control == 20:  # ETP.CM_RTS: size in bytes 2-5
                self.sessions[(sa, ps)] = Session(int.from_bytes(data[1:5], "little"), pgn, True)
            elif control in (17, 21):  # CTS from the responder: the session is (destination, source)
                session = self.sessions[(ps, sa)]
                following = data[2] if control == 17 else int.from_bytes(data[2:5], "little")
                session.ctss.append((data[1], following))
                if control == 17:
                    assert data[3:5] == b"\xff\xff"  # TP.CM_CTS bytes 4-5: reserved, 0xFF
            elif control == 22:  # ETP.CM_DPO: packets in byte 2, offset in bytes 3-5
                self.sessions[(sa, ps)].offset = int.from_bytes(data[2:5], "little")
            elif control in (19, 23):  # EndOfMsgAck from the responder
                session = self.sessions.pop((ps, sa))
                size = data[1] | data[2] << 8 if control == 19 else int.from_bytes(data[1:5], "little")
                assert size == session.size and session.pgn == pgn
                body = b"".join(session.data[k] for k in range(1, len(session.data) + 1))
                self.messages.append((ps, sa, pgn, body[: session.size]))
        elif pf in (TP_DT_PF, ETP_DT_PF) and (sa, ps) in self.sessions:
            session = self.sessions[(sa, ps)]
            packet = data[0] + (session.offset if session.extended else 0)
            session.data.setdefault(packet, data[1:8])


def _decoded(trace: Trace, direction: str = "v") -> Decoder:
    """Everything that crossed the link, in the order it arrived: the vehicle's bus as a logger sees it."""
    decoder = Decoder()
    for _, _, frame in sorted(trace.arrivals, key=lambda arrival: arrival[0]):
        decoder.feed(frame)
    return decoder


@pytest.mark.parametrize("delay_s", [0.0, 0.1])
def test_the_reference_plan_is_one_etp_message_a_standard_decoder_reassembles(delay_s: float) -> None:
    vehicle, sender, trace = Vehicle(), new_sender(), Trace()
    run(sender, vehicle.receiver(), delay_s=delay_s, trace=trace)
    assert sender.state == "delivered"
    decoder = _decoded(trace)
    assert decoder.messages == [(GATEWAY, VEHICLE, 0x1EF00, sender.body)]
    assert len(sender.body) > 1785  # beyond TP: ETP
    data_frames = [f for _, d, f, _ in trace.departures if (f.arbitration_id >> 16) & 0xFF == ETP_DT_PF]
    assert len(data_frames) == -(-len(sender.body) // 7)  # 7 bytes each, nothing sent twice
    assert all(len(f.data) == 8 for f in data_frames)
    last = data_frames[-1].data
    assert last[1 + len(sender.body) % 7 :] == b"\xff" * (7 - len(sender.body) % 7)  # unused bytes: 0xFF


def test_a_short_plan_goes_over_tp_and_reassembles() -> None:
    payload = reference_payload()[: 8 + 24 * 60]  # the header and 60 setpoints: 1,448 bytes, within TP's 1,785
    vehicle, sender, trace = Vehicle(), new_sender(payload=payload), Trace()
    run(sender, vehicle.receiver(), trace=trace)
    assert sender.state == "delivered" and vehicle.accepted[0][1] == sender.body
    decoder = _decoded(trace)
    assert decoder.messages == [(GATEWAY, VEHICLE, 0x1EF00, sender.body)]
    pfs = {(f.arbitration_id >> 16) & 0xFF for _, _, f, _ in trace.departures}
    assert TP_CM_PF in pfs and ETP_CM_PF not in pfs


@pytest.mark.parametrize("delay_s", [0.0, 0.05, 0.1])
def test_the_gateway_never_gets_a_cts_while_it_still_sends_a_batch(delay_s: float) -> None:
    """J1939-21 and ISO 11783-3 abort a session whose originator gets a CTS mid-batch (abort reason 4)."""
    vehicle, sender, trace = Vehicle(), new_sender(), Trace()
    run(sender, vehicle.receiver(), delay_s=delay_s, trace=trace)
    assert sender.state == "delivered"
    down = [(t, f) for t, d, f, _ in trace.departures if d == "v"]
    ctss = [t for t, d, f in trace.arrivals if d == "g" and (f.arbitration_id >> 16) & 0xFF == ETP_CM_PF]
    assert len(ctss) >= 4
    for arrived_s in ctss:
        # Had the gateway still been sending when this CTS came, the next frame out would be one of that batch's.
        following = next((f for t, f in down if t > arrived_s), None)
        assert following is None or (following.arbitration_id >> 16) & 0xFF != ETP_DT_PF
