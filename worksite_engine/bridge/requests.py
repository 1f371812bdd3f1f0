"""J1939-21 Requests (PGN 59904) answered for the PGNs a node sends, and NACKed (PGN 59392) for the rest.

Pure. A node registers, per PGN it sends, what answers a Request for it (the latest telemetry frame,
its DM1, its claim). A Request to this node's own address for a PGN it does not answer gets a NACK
(Acknowledgement, control byte 1); a Request to the global address gets no NACK (J1939-21 5.4.2: a
global request is answered only by those who have the PGN). The Acknowledgement goes to the global
address with the requester's address in byte 5, as J1939-21 (2006 on) has it.
"""

from __future__ import annotations

from collections.abc import Callable

from worksite_engine.bridge.address_claim import PGN_ADDRESS_CLAIMED, parse_request
from worksite_engine.bridge.frames import CanFrame
from worksite_engine.bridge.j1939 import GLOBAL_ADDRESS, frame_id, pgn_of

PGN_ACKNOWLEDGEMENT = 0xE800  # 59392
ACK, NACK, ACCESS_DENIED, CANNOT_RESPOND = 0, 1, 2, 3  # the Acknowledgement's control byte
ACK_PRIORITY = 6

Answer = Callable[[int], list[CanFrame]]  # requester address -> the frames that answer it


def acknowledgement_frame(control: int, pgn: int, source: int, requester: int) -> CanFrame:
    data = bytes((control, 0xFF, 0xFF, 0xFF, requester)) + pgn.to_bytes(3, "little")
    return CanFrame(frame_id(ACK_PRIORITY, PGN_ACKNOWLEDGEMENT, source, GLOBAL_ADDRESS), data)


def parse_acknowledgement(frame: CanFrame) -> tuple[int, int, int] | None:
    """(control, acknowledged PGN, requester address) of an Acknowledgement, or None."""
    if pgn_of(frame.arbitration_id) != PGN_ACKNOWLEDGEMENT or len(frame.data) < 8:
        return None
    return frame.data[0], int.from_bytes(frame.data[5:8], "little"), frame.data[4]


class RequestResponder:
    def __init__(self) -> None:
        self.answers: dict[int, Answer] = {}
        self.nacked: list[tuple[int, int]] = []  # (requester, PGN), for logs and tests

    def answer(self, pgn: int, answer: Answer) -> None:
        self.answers[pgn] = answer

    def on_frame(self, frame: CanFrame, own_address: int) -> list[CanFrame]:
        """The answer to ``frame`` if it is a Request this node should answer; the address claim answers its own."""
        request = parse_request(frame)
        if request is None:
            return []
        requester, destination, pgn = request
        if destination not in (own_address, GLOBAL_ADDRESS) or pgn == PGN_ADDRESS_CLAIMED:
            return []
        answer = self.answers.get(pgn)
        if answer is not None:
            return answer(requester)
        if destination == GLOBAL_ADDRESS:
            return []
        self.nacked.append((requester, pgn))
        return [acknowledgement_frame(NACK, pgn, own_address, requester)]
