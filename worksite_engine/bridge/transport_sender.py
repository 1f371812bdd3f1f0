"""The originator's half of a TP/ETP session: answer each CTS with the packets it asks for, and time the round trip.

The receiver drives the session (J1939-21 and ISO 11783-3 are receiver-paced): each CTS names the
next packet and how many to send, and is the only retransmission request. So this side keeps no
retransmission timer of its own beyond the plan sender's resume handshake; it measures the round
trip (RFC 6298's estimator) to size that handshake's timeout. Pure and clocked by the caller.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from worksite_engine.bridge.frames import CanFrame
from worksite_engine.bridge.j1939 import DEFAULT_BITRATE_BIT_S
from worksite_engine.bridge.rto import MIN_ALLOWANCE_S, RttEstimator
from worksite_engine.bridge.transport_frames import (
    MAX_PACKETS_PER_CTS,
    PLAN_BODY_PGN,
    Abort,
    Cts,
    DataPacket,
    Dpo,
    Eoma,
    Message,
    Rts,
    encode,
    frame_time_s,
    kind_for,
    packet_count,
    packet_data,
)

# Half the vehicle's least allowance: a duplicated CTS comes at once, a real request for the same packets later.
DUPLICATE_WINDOW_S = MIN_ALLOWANCE_S / 2


@dataclass
class _Served:
    cts: Cts
    departure_s: float  # when the batch's last frame is estimated to leave
    first: int
    end: int  # exclusive
    retransmitted: bool  # any packet of the batch went before (Karn's rule: no sample)


@dataclass
class BodySender:
    body: bytes
    source: int
    destination: int
    bitrate_bit_s: int = DEFAULT_BITRATE_BIT_S
    rtt: RttEstimator = field(default_factory=RttEstimator)
    acked_packets: int = 0  # every packet up to this number has arrived (the CTS asks from the first missing)
    packets_sent: int = 0
    packets_retransmitted: int = 0
    end_of_message: bool = False  # the receiver sent EOMA: the whole body is in
    aborts: int = 0
    awaiting_cts: bool = False  # an RTS went and no CTS has come since
    _sent: set[int] = field(default_factory=set)
    _served: _Served | None = None
    _rts_departure_s: float | None = None  # the RTS awaiting its first CTS, unless it was a retry (Karn)

    def __post_init__(self) -> None:
        self.kind = kind_for(len(self.body))
        self.total_packets = packet_count(len(self.body))
        self.frame_time_s = frame_time_s(self.bitrate_bit_s)

    def _frame(self, message: Message) -> CanFrame:
        return encode(message, self.kind, self.source, self.destination)

    def rts(self, now_s: float, queued_frames: int, retry: bool) -> CanFrame:
        """The RTS, sent after ``queued_frames`` others; it opens the session, or resumes it after a timeout."""
        self._rts_departure_s = None if retry else now_s + (queued_frames + 1) * self.frame_time_s
        self._served = None
        self.awaiting_cts = True
        return self._frame(Rts(len(self.body), PLAN_BODY_PGN, MAX_PACKETS_PER_CTS))

    def departure_s(self, now_s: float) -> float:
        """When the last frame handed out so far leaves the link (paced at its worst-case frame time)."""
        return self._served.departure_s if self._served is not None else now_s

    def left(self, now_s: float) -> None:
        """The link has sent every frame handed out so far, by ``now_s``."""
        if self._served is not None:
            self._served.departure_s = max(self._served.departure_s, now_s)
        if self._rts_departure_s is not None:
            self._rts_departure_s = max(self._rts_departure_s, now_s)

    def on_message(self, message: Message, now_s: float) -> list[CanFrame] | None:
        """The frames that answer ``message`` (a CM frame from the receiver); None if it changes nothing."""
        if isinstance(message, Cts) and message.pgn == PLAN_BODY_PGN:
            return self._on_cts(message, now_s)
        if isinstance(message, Eoma) and message.pgn == PLAN_BODY_PGN and message.size_b == len(self.body):
            self.end_of_message = True
            self.acked_packets = self.total_packets
            self._sample(now_s, self.total_packets + 1)
            return []
        if isinstance(message, Abort) and message.pgn == PLAN_BODY_PGN:
            self.aborts += 1  # the plan sender opens again (PlanSender.on_frame)
        return None

    def _sample(self, now_s: float, next_packet: int) -> None:
        if self._rts_departure_s is not None:
            self.rtt.sample(now_s - self._rts_departure_s)
            self._rts_departure_s = None
        served = self._served
        # EOMA was sent when the last packet arrived: one round trip after it left. (A CTS is no such sample: the
        # receiver times the next one to arrive as a batch ends, transport_receiver.BodyReceiver._next_due_s.)
        last = served is not None and next_packet > self.total_packets and next_packet == served.end
        if served is not None and last and not served.retransmitted:
            self.rtt.sample(now_s - served.departure_s)
            served.retransmitted = True  # one sample per batch

    def _on_cts(self, cts: Cts, now_s: float) -> list[CanFrame] | None:
        served = self._served
        if cts.count == 0:
            return []  # a hold (ISO 11783-3): the receiver is busy; it sends another CTS when it is ready
        if not 1 <= cts.next_packet <= self.total_packets:
            return None
        # The same CTS again right as its batch left is the link's duplicate: the vehicle asks for the same packets
        # again only once they are overdue, at least its least allowance (20 ms) after they could have arrived.
        if served is not None and cts == served.cts and now_s < served.departure_s + DUPLICATE_WINDOW_S:
            return None
        self._sample(now_s, cts.next_packet)
        self.awaiting_cts = False
        self.acked_packets = max(self.acked_packets, cts.next_packet - 1)
        first = cts.next_packet
        end = min(first + cts.count, self.total_packets + 1)
        frames = [] if self.kind == "tp" else [self._frame(Dpo(end - first, first - 1))]
        retransmitted = False
        for packet in range(first, end):
            sequence = packet if self.kind == "tp" else packet - (first - 1)
            frames.append(self._frame(DataPacket(sequence, packet_data(self.body, packet))))
            if packet in self._sent:
                self.packets_retransmitted += 1
                retransmitted = True
            self._sent.add(packet)
        self.packets_sent += end - first
        self._served = _Served(cts, now_s + len(frames) * self.frame_time_s, first, end, retransmitted)
        return frames
