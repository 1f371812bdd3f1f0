"""The responder's half of a TP/ETP session: grant batches by CTS, and ask again only for what is overdue.

The responder paces the session: the originator answers one CTS at a time (J1939-21 and ISO 11783-3
abort a session whose originator gets a CTS while it sends), so on a short link each batch costs a
turnaround and a batch of n packets fills n / (n + BDP) of the link, BDP being the packets it carries
in one round trip: a batch is ``BATCHES_PER_BDP`` times the measured bandwidth-delay product, within
the standards' 255 packets. Over a long link the next CTS is timed to reach the originator as its
batch ends (:meth:`BodyReceiver._next_due_s`), so the link stays busy.

A packet is asked for again only once it is overdue: no later than its expected arrival (the last
arrival plus its distance in packets times the measured spacing) plus the RTO's variation allowance
(RFC 6298, :mod:`~worksite_engine.bridge.rto`). Packets that come out of order fill their places and
cost nothing. A CTS that draws no answer within the RTO is sent again with backoff, and only CTSs that
were neither repeated nor timed give round-trip samples (Karn's rule). Pure and clocked by the caller.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from worksite_engine.bridge.frames import CanFrame
from worksite_engine.bridge.j1939 import DEFAULT_BITRATE_BIT_S
from worksite_engine.bridge.rto import MIN_ALLOWANCE_S, RttEstimator
from worksite_engine.bridge.transport_frames import (
    MAX_PACKETS_PER_CTS,
    PACKET_DATA_B,
    PLAN_BODY_PGN,
    Cts,
    DataPacket,
    Dpo,
    Eoma,
    Kind,
    Message,
    encode,
    frame_time_s,
    kind_for,
    packet_count,
)

# A batch of 4 BDPs keeps 4/5 of the link busy; 255 packets (the CTS's one byte) caps it over a radio.
BATCHES_PER_BDP = 4
# The least batch: 32 packets (224 B) is what the bridge's window granted before (decision #308), and keeps
# the turnarounds per plan few on a short link whose round trip is the hosts' processing alone.
MIN_BATCH_PACKETS = 32
# The packets a batch's mean spacing is measured over before it replaces the last one: 16 frames are ~10 ms at
# 250 kbit/s, longer than a host's polling bursts (1-2 ms).
SPACING_MIN_PACKETS = 16
MAX_CTS_REPEATS = 8  # then wait for the originator's RTS: at the RTO's 4 s cap, half a minute of asking


@dataclass
class _Batch:
    first: int
    end: int  # exclusive
    cts_sent_s: float
    serial: int  # one transmission of its packets (a duplicated frame is not a second copy)
    repeats: int = 0
    timed: bool = False  # asked for while the batch before still arrived: its answer waits for that batch's end
    first_packet: int | None = None  # the first of its packets to arrive, and when
    first_arrival_s: float = 0.0
    other_dpo: bool = False  # a DPO for another batch came (a CTS altered on the way): its packets are not ours
    answered: bool = False  # a DPO or packet of it arrived
    last_arrival_s: float = 0.0
    highest: int = 0  # the highest packet of the batch that arrived (first - 1 before any)

    def __post_init__(self) -> None:
        self.highest = self.first - 1


@dataclass
class BodyReceiver:
    size_b: int
    address: int
    peer: int
    rtt: RttEstimator = field(default_factory=RttEstimator)
    bitrate_bit_s: int = DEFAULT_BITRATE_BIT_S
    packets: dict[int, bytes] = field(default_factory=dict)
    ctss_sent: int = 0
    _batch: _Batch | None = None  # the batch arriving (or asked for)
    _next: _Batch | None = None  # the batch asked for while the one before still arrives
    _previous: _Batch | None = None  # the batch before, whose late packets may still come
    _first_missing: int = 1
    _serial: int = 0
    # After the body failed its CRC-32: every packet's copies by batch; a packet counts once two copies agree.
    _copies: dict[int, dict[int, bytes]] | None = None
    confirm_rounds: int = 0

    def __post_init__(self) -> None:
        self.kind: Kind = kind_for(self.size_b)
        self.total_packets = packet_count(self.size_b)
        self.frame_time_s = frame_time_s(self.bitrate_bit_s)
        self.spacing_s = self.frame_time_s  # the measured spacing of a batch's packets, never below a frame's slot

    @property
    def complete(self) -> bool:
        return self._first_missing > self.total_packets

    def body(self) -> bytes:
        data = b"".join(self.packets[k] for k in range(1, self.total_packets + 1))
        return data[: self.size_b]

    def eoma(self) -> CanFrame:
        return self._frame(Eoma(self.size_b, PLAN_BODY_PGN))

    def _frame(self, message: Message) -> CanFrame:
        return encode(message, self.kind, self.address, self.peer)

    def batch_packets(self) -> int:
        """The next batch: BATCHES_PER_BDP x (round trip / packet spacing), the standards' 255 at most."""
        # Before any sample, the estimator's initial round trip: the link's known bound, as RFC 6298's initial RTO.
        bdp = self.rtt.rtt_s / self.spacing_s
        return min(MAX_PACKETS_PER_CTS, max(MIN_BATCH_PACKETS, math.ceil(BATCHES_PER_BDP * bdp)))

    def _advance(self) -> None:
        while self._first_missing in self.packets:
            self._first_missing += 1

    def _in_flight_end(self, packet: int, now_s: float) -> int | None:
        """The end of the batch asked for that may still bring ``packet`` (not yet overdue), or None."""
        for batch in (self._next, self._batch):
            if batch is None or not batch.first <= packet < batch.end:
                continue
            deadline_s = self._batch_deadline_s(batch)
            if batch is self._next or (deadline_s is not None and now_s < deadline_s):
                return batch.end
        return None

    def _request(self, now_s: float) -> list[CanFrame]:
        """A CTS for the first run of packets that have not come and are not on the way, within one batch."""
        first = self._first_missing
        while first <= self.total_packets:
            on_the_way_to = self._in_flight_end(first, now_s)
            if on_the_way_to is not None:
                first = on_the_way_to
            elif first in self.packets:
                first += 1
            else:
                break
        limit = min(first + self.batch_packets(), self.total_packets + 1)
        previous = self._batch
        if self.kind == "etp" and previous is not None and previous.first < first < previous.end:
            # An ETP.DT is numbered from its batch's offset, so a packet of the previous batch that comes after all
            # would be read as ``first - previous.first`` packets further on: a batch no longer than that ends
            # before any such place (and a very late one lands past it and is dropped).
            limit = min(limit, first + first - previous.first)
        end = first
        while end < limit and end not in self.packets and self._in_flight_end(end, now_s) is None:
            end += 1
        if end == first:
            return []
        self._serial += 1
        batch = _Batch(first, end, now_s, self._serial)
        if previous is not None and previous.answered and self._in_flight_batch(now_s):
            batch.timed = True
            self._next = batch  # timed to reach the originator as the batch on the way ends (see _next_due_s)
        else:
            self._previous, self._batch = previous or self._previous, batch
        self.ctss_sent += 1
        return [self._frame(Cts(end - first, first, PLAN_BODY_PGN))]

    def _in_flight_batch(self, now_s: float) -> bool:
        batch = self._batch
        deadline_s = None if batch is None else self._batch_deadline_s(batch)
        return batch is not None and deadline_s is not None and now_s < deadline_s and not self._batch_in(batch)

    def _batch_in(self, batch: _Batch) -> bool:
        return all(k in self.packets for k in range(batch.first, batch.end))

    def on_rts(self, now_s: float) -> list[CanFrame]:
        """The originator opens or resumes the session: the outstanding CTS again, or one from our progress."""
        batch = self._next or self._batch
        if batch is not None and not batch.answered and batch.repeats < MAX_CTS_REPEATS:
            return [self._frame(Cts(batch.end - batch.first, batch.first, PLAN_BODY_PGN))]
        if self._in_flight_batch(now_s):
            return []  # its packets are still coming (a duplicated RTS): the CTS after them follows as usual
        # The originator starts afresh after its timeout: nothing it was asked for before is on the way.
        self._previous, self._batch, self._next = self._batch, None, None
        return self._request(now_s)

    def _promote(self, now_s: float) -> None:
        """The batch asked for ahead starts arriving: the one before has ended (frames keep their order)."""
        assert self._next is not None
        self._previous, self._batch, self._next = self._batch, self._next, None
        self._answered(self._batch, now_s)

    def on_message(self, message: Message, now_s: float) -> list[CanFrame]:
        if self._batch is None:
            return []
        if isinstance(message, Dpo):
            # ISO 11783-3: the DPO's offset is the CTS's next packet minus one. A lost DPO costs little: packets are
            # counted from the batch asked for, and one that cannot be the current batch's starts the next.
            if message.pgn != PLAN_BODY_PGN:
                return []
            if self._next is not None and message.offset == self._next.first - 1:
                self._promote(now_s)
            elif message.offset == self._batch.first - 1:
                self._batch.other_dpo = False
                self._answered(self._batch, now_s)
            else:
                self._batch.other_dpo = True
            return []
        if not isinstance(message, DataPacket) or len(message.data) != PACKET_DATA_B or message.sequence == 0:
            return []
        if self._next is not None and (
            self._starts_next(message) if self.kind == "etp" else self._next.first <= message.sequence < self._next.end
        ):
            self._promote(now_s)
        batch = self._batch
        if batch.other_dpo:
            return []
        straggler = self._straggler(message) if self.kind == "etp" else None
        if straggler is not None:
            self._store(straggler, message.data, -1)  # the batch before's, come after the next one's DPO
            self._advance()
            return self._after_packet(batch, now_s)
        packet = message.sequence if self.kind == "tp" else batch.first - 1 + message.sequence
        if not 1 <= packet <= self.total_packets:
            return []
        if self.kind == "etp" and (packet >= batch.end or self._late(message)):
            return []  # a late packet of another batch
        if batch.first <= packet < batch.end:
            self._answered(batch, now_s)
            if batch.first_packet is None:
                batch.first_packet, batch.first_arrival_s = packet, now_s
            elif packet > batch.highest and packet - batch.first_packet >= SPACING_MIN_PACKETS:
                # The batch's mean spacing so far: frames that reach us in bursts (a host's polling) average out.
                spacing_s = (now_s - batch.first_arrival_s) / (packet - batch.first_packet)
                self.spacing_s = max(self.frame_time_s, spacing_s)
            batch.last_arrival_s, batch.highest = now_s, max(batch.highest, packet)
        self._store(packet, message.data, batch.serial)
        self._advance()
        return self._after_packet(batch, now_s)

    def _after_packet(self, batch: _Batch, now_s: float) -> list[CanFrame]:
        if self.complete:
            self._batch = self._next = None
            return []
        if self._next is None and self._batch_in(batch):
            return self._request(now_s)  # the whole batch is in: the next one at once
        return []

    def _straggler(self, packet: DataPacket) -> int | None:
        """The place in the batch before of an ETP.DT that comes after the current batch's DPO, if it is one: that
        place is still empty, and the current batch has not got near the sequence number (its packets come in
        order within a reordering window of MIN_ALLOWANCE_S)."""
        batch, previous = self._batch, self._previous
        if batch is None or previous is None or packet.sequence > previous.end - previous.first:
            return None
        place = previous.first - 1 + packet.sequence
        window = math.ceil(MIN_ALLOWANCE_S / self.spacing_s)
        progress = batch.highest - (batch.first - 1)  # packets of the current batch in order so far
        if place in self.packets or packet.sequence <= progress + window:
            return None
        return place

    def _starts_next(self, packet: DataPacket) -> bool:
        """Whether an ETP.DT after a lost DPO belongs to the batch asked for ahead: it cannot be the current one's
        (beyond its count, or its place holds other data), or it is further behind the current batch's highest
        packet than a late frame can be (the allowance in packet slots)."""
        batch = self._batch
        assert batch is not None
        if packet.sequence > batch.end - batch.first:
            return True
        held = self.packets.get(batch.first - 1 + packet.sequence)
        if held is not None and held != packet.data:
            return True
        lag = math.ceil(self.rtt.allowance_s / self.spacing_s)
        return packet.sequence + lag < batch.highest - (batch.first - 1)

    def _store(self, packet: int, data: bytes, serial: int) -> None:
        if self._copies is None:
            self.packets.setdefault(packet, data)
            return
        copies = self._copies.setdefault(packet, {})
        if data in copies.values() and serial not in copies:
            self.packets.setdefault(packet, data)
        copies.setdefault(serial, data)

    def confirm(self, now_s: float) -> list[CanFrame]:
        """The whole body is in but fails its CRC-32 (bytes altered past CAN's own CRC): ask for every packet
        again, and keep a packet once two transmissions of it agree. Altered copies differ, so they are asked for
        until two agree; no per-packet check is needed, and the transport stays the standard one."""
        self.confirm_rounds += 1
        self._copies = {packet: {0: data} for packet, data in self.packets.items()}
        self.packets, self._first_missing, self._batch, self._previous, self._next = {}, 1, None, None, None
        return self._request(now_s)

    def _late(self, packet: DataPacket) -> bool:
        """Whether an ETP.DT is the previous batch's, late (reordered) or again (duplicated): the place its sequence
        number had there holds the same data. A packet of this batch that happens to equal it is asked for again
        later (by then the batch before is another one), so this never stores wrong data."""
        previous = self._previous
        if previous is None or packet.sequence > previous.end - previous.first:
            return False
        return self.packets.get(previous.first - 1 + packet.sequence) == packet.data

    def _answered(self, batch: _Batch, now_s: float) -> None:
        if batch.answered:
            return
        batch.answered = True
        batch.last_arrival_s = now_s
        if batch.repeats == 0 and not batch.timed:
            # Karn's rule: a repeated CTS's answer gives no sample; nor does a timed one's, which the originator
            # answers only once its batch is out.
            self.rtt.sample(now_s - batch.cts_sent_s)

    def _batch_deadline_s(self, batch: _Batch) -> float | None:
        if not batch.answered:
            return None
        return self._expected_end_s(batch) + self.rtt.allowance_s

    def _next_due_s(self, batch: _Batch) -> float:
        """When to ask for the next batch while this one still arrives: so that the CTS reaches the originator just
        after it sent this batch's last packet. That packet arrives here at the batch's expected end, a one-way
        delay after it left, and the CTS takes the other way: so the CTS may go a round trip before that end, the
        least round trip measured (a CTS that came sooner would be one during a transfer, which J1939-21 and
        ISO 11783-3 abort), plus the allowance for a late frame. On a short link that is after the batch's end,
        and the batch's own completion asks first."""
        assert self.rtt.min_rtt_s is not None
        return self._expected_end_s(batch) - self.rtt.min_rtt_s + MIN_ALLOWANCE_S

    def _expected_end_s(self, batch: _Batch) -> float:
        """When the batch's last packet should arrive: its last arrival plus the packets still to come, spaced."""
        return batch.last_arrival_s + (batch.end - 1 - batch.highest) * self.spacing_s

    def on_tick(self, now_s: float) -> list[CanFrame]:
        """A CTS unanswered for an RTO goes again; overdue packets are asked for; over a long link the next batch
        is asked for before this one ends."""
        batch, ahead = self._batch, self._next
        if batch is None:
            return []
        unanswered = ahead if ahead is not None else batch
        if not unanswered.answered:
            if now_s < unanswered.cts_sent_s + self.rtt.rto_s or unanswered.repeats >= MAX_CTS_REPEATS:
                return []
            self.rtt.backoff()
            unanswered.repeats += 1
            unanswered.cts_sent_s = now_s
            self.ctss_sent += 1
            return [self._frame(Cts(unanswered.end - unanswered.first, unanswered.first, PLAN_BODY_PGN))]
        deadline_s = self._batch_deadline_s(batch)
        if deadline_s is not None and now_s >= deadline_s:
            return self._request(now_s)  # what is missing is overdue: ask for it
        due_s = self._next_due_s(batch) if self.rtt.samples else math.inf
        if now_s >= due_s and due_s < self._expected_end_s(batch):  # a long link: ask before the batch ends
            return self._request(now_s)
        return []
