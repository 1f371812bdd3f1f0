"""The responder's half of a TP/ETP session: grant batches by CTS, and ask again only for what is overdue.

The responder paces the session: one CTS outstanding at a time (J1939-21 and ISO 11783-3 abort a
session whose originator gets a CTS while it sends), so each batch costs a round trip and the batch
size decides how much of the link a radio's delay leaves in use: a batch of n packets fills
n / (n + BDP) of it, BDP being the packets the link carries in one round trip. So a batch is
``BATCHES_PER_BDP`` times the measured bandwidth-delay product, within the standards' 255 packets.

A packet is asked for again only once it is overdue: no later than its expected arrival (the last
arrival plus its distance in packets times the measured spacing) plus the RTO's variation allowance
(RFC 6298, :mod:`~worksite_engine.bridge.rto`). Packets that come out of order fill their places and
cost nothing. A CTS that draws no answer within the RTO is sent again with backoff, and only CTSs that
were not repeated give round-trip samples (Karn's rule). Pure and clocked by the caller.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from worksite_engine.bridge.frames import CanFrame
from worksite_engine.bridge.j1939 import DEFAULT_BITRATE_BIT_S
from worksite_engine.bridge.rto import ALPHA, RttEstimator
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
MAX_CTS_REPEATS = 8  # then wait for the originator's RTS: at the RTO's 4 s cap, half a minute of asking


@dataclass
class _Batch:
    first: int
    end: int  # exclusive
    cts_sent_s: float
    serial: int  # one transmission of its packets (a duplicated frame is not a second copy)
    repeats: int = 0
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
    _batch: _Batch | None = None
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

    def _request(self, now_s: float) -> list[CanFrame]:
        """A CTS for the run of missing packets from the first one, within one batch: only what has not come."""
        first, limit = self._first_missing, min(self._first_missing + self.batch_packets(), self.total_packets + 1)
        previous = self._batch
        if self.kind == "etp" and previous is not None and previous.first < first < previous.end:
            # An ETP.DT is numbered from its batch's offset, so a packet of the previous batch that comes after all
            # would be read as ``first - previous.first`` packets further on: a batch no longer than that ends
            # before any such place (and a very late one lands past it and is dropped).
            limit = min(limit, first + first - previous.first)
        end = first
        while end < limit and end not in self.packets:
            end += 1
        if end == first:
            return []
        self._previous = previous
        self._serial += 1
        self._batch = _Batch(first, end, now_s, self._serial)
        self.ctss_sent += 1
        return [self._frame(Cts(end - first, first, PLAN_BODY_PGN))]

    def on_rts(self, now_s: float) -> list[CanFrame]:
        """The originator opens or resumes the session: the outstanding CTS again, or one from our progress."""
        batch = self._batch
        if batch is not None and not batch.answered and batch.repeats < MAX_CTS_REPEATS:
            return [self._frame(Cts(batch.end - batch.first, batch.first, PLAN_BODY_PGN))]
        return self._request(now_s)

    def on_message(self, message: Message, now_s: float) -> list[CanFrame]:
        batch = self._batch
        if batch is None:
            return []
        if isinstance(message, Dpo):
            # ISO 11783-3: the DPO's offset is the CTS's next packet minus one. A lost DPO costs nothing: the
            # packets after a CTS are counted from its next packet anyway.
            if message.pgn == PLAN_BODY_PGN and message.offset == batch.first - 1:
                batch.other_dpo = False
                self._answered(batch, now_s)
            elif message.pgn == PLAN_BODY_PGN:
                batch.other_dpo = True
            return []
        if not isinstance(message, DataPacket) or len(message.data) != PACKET_DATA_B or batch.other_dpo:
            return []
        packet = message.sequence if self.kind == "tp" else batch.first - 1 + message.sequence
        if not 1 <= packet <= self.total_packets or message.sequence == 0:
            return []
        if self.kind == "etp" and (packet >= batch.end or self._late(message)):
            return []  # a late packet of another batch
        if batch.first <= packet < batch.end:
            if batch.answered and packet == batch.highest + 1:  # the spacing of two packets in a row
                elapsed_s = now_s - batch.last_arrival_s
                self.spacing_s = max(self.frame_time_s, (1 - ALPHA) * self.spacing_s + ALPHA * elapsed_s)
            self._answered(batch, now_s)
            batch.last_arrival_s, batch.highest = now_s, max(batch.highest, packet)
        self._store(packet, message.data, batch.serial)
        self._advance()
        if self.complete:
            self._batch = None
            return []
        if all(k in self.packets for k in range(batch.first, batch.end)):
            return self._request(now_s)  # the whole batch is in: the next one at once
        return []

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
        self.packets, self._first_missing, self._batch, self._previous = {}, 1, None, None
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
        if batch.repeats == 0:
            self.rtt.sample(now_s - batch.cts_sent_s)  # Karn's rule: a repeated CTS's answer gives no sample

    def deadline_s(self) -> float | None:
        """When the outstanding batch's missing packets are overdue (or its CTS unanswered), if one is out."""
        batch = self._batch
        if batch is None:
            return None
        if not batch.answered:
            return batch.cts_sent_s + self.rtt.rto_s
        expected_s = batch.last_arrival_s + (batch.end - 1 - batch.highest) * self.spacing_s
        return expected_s + self.rtt.allowance_s

    def on_tick(self, now_s: float) -> list[CanFrame]:
        batch, deadline_s = self._batch, self.deadline_s()
        if batch is None or deadline_s is None or now_s < deadline_s:
            return []
        if not batch.answered:
            if batch.repeats >= MAX_CTS_REPEATS:
                return []
            self.rtt.backoff()
            batch.repeats += 1
            batch.cts_sent_s = now_s
            self.ctss_sent += 1
            return [self._frame(Cts(batch.end - batch.first, batch.first, PLAN_BODY_PGN))]
        return self._request(now_s)  # what is missing is overdue: ask for it
