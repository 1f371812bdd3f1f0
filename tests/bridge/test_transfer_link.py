"""The transfer over a radio, frame by frame: delay, reordering, loss, and the round-trip estimator behind the timers.

The simulated link (transfer_harness.Wire) has the bus's bandwidth (a worst-case frame every 0.64 ms) and a
one-way delay per direction; the report's wireless gateway is bounded at 100 ms one way.
"""

from __future__ import annotations

import math

import pytest

from tests.bridge.transfer_harness import FRAME_TIME_S, GATEWAY, VEHICLE, Trace, Vehicle, new_sender, run
from worksite_engine.bridge.faults import FaultSettings
from worksite_engine.bridge.frames import CanFrame
from worksite_engine.bridge.manifest import manifest_frames
from worksite_engine.bridge.rto import MIN_ALLOWANCE_S, RttEstimator
from worksite_engine.bridge.transfer_receiver import PlanReceiver
from worksite_engine.bridge.transfer_sender import PlanSender
from worksite_engine.bridge.transport_frames import Abort, Cts, Dpo, Rts, encode, parse

ETP_CM_PF, ETP_DT_PF = 0xC8, 0xC7


def _deliver(delay_s: float = 0.0, loss: float = 0.0, seed: int = 1) -> tuple[float, PlanReceiver, Trace, PlanSender]:
    down, up = FaultSettings(loss=loss, seed=seed), FaultSettings(loss=loss, seed=seed + 100)
    vehicle, sender, trace = Vehicle(), new_sender(), Trace()
    receiver = vehicle.receiver()
    elapsed_s = run(sender, receiver, down, up, delay_s=delay_s, trace=trace)
    assert sender.state == "delivered", sender.reason
    assert vehicle.accepted[0][1] == sender.body
    return elapsed_s, receiver, trace, sender


@pytest.mark.parametrize("delay_s", [0.05, 0.1])
def test_over_a_radio_the_plan_takes_at_most_3x_its_time_and_nothing_goes_twice(delay_s: float) -> None:
    baseline_s, *_ = _deliver(0.0)
    elapsed_s, _, _, sender = _deliver(delay_s)
    assert elapsed_s <= 3 * baseline_s
    assert sender.chunks_retransmitted == 0  # target: <= 10 % (the old protocol resent 100-200 %)


def _cts_counts(trace: Trace) -> list[int]:
    counts = []
    for _, direction, frame in trace.arrivals:
        parsed = parse(frame)
        if direction == "g" and parsed is not None and isinstance(parsed.message, Cts):
            counts.append(parsed.message.count)
    return counts


def test_the_batch_follows_the_bandwidth_delay_product() -> None:
    """4 x the packets one round trip carries, within 32 and the CTS's 255."""
    for delay_s in (0.0, 0.003, 0.005, 0.1):
        _, receiver, trace, _ = _deliver(delay_s)
        # This link's round trip: a CTS's way up and its DPO's way down, each a frame time and the delay.
        rtt_s = 2 * (FRAME_TIME_S + delay_s)
        assert receiver.rtt.srtt_s == pytest.approx(rtt_s)
        expected = min(255, max(32, math.ceil(4 * rtt_s / FRAME_TIME_S)))  # 32, 46, 71, 255
        counts = _cts_counts(trace)
        assert counts[0] == 255  # before any sample: the product at the report's 100 ms bound
        assert counts[1:-1] == [expected] * (len(counts) - 2) and counts[-1] <= expected
        assert sum(counts) == 873


def test_reordering_on_a_jittery_radio_is_not_loss() -> None:
    """Frames overtake each other by up to 10 ms (16 frame slots): nothing is asked for twice."""
    vehicle, sender, trace = Vehicle(), new_sender(), Trace()
    run(sender, vehicle.receiver(), delay_s=0.05, jitter_s=0.01, trace=trace)
    arrived = [parse(f) for _, d, f in trace.arrivals if d == "v" and (f.arbitration_id >> 16) & 0xFF == ETP_DT_PF]
    sequences = [p.message.sequence for p in arrived if p is not None]  # type: ignore[union-attr]
    assert sum(1 for a, b in zip(sequences, sequences[1:], strict=False) if b < a) > 50  # really out of order
    assert sender.state == "delivered" and vehicle.accepted[0][1] == sender.body
    assert sender.chunks_retransmitted == 0


@pytest.mark.parametrize("delay_s", [0.0, 0.1])
def test_under_loss_only_what_did_not_arrive_is_sent_again(delay_s: float) -> None:
    _, _, trace, sender = _deliver(delay_s, loss=0.01, seed=3)
    assert 0 < sender.chunks_retransmitted
    # Packet numbers of the data frames as they left, from the DPOs before them, and which of them were lost.
    offset, arrived_at, sent = 0, {}, []
    for t, direction, frame, lost in trace.departures:
        parsed = parse(frame)
        if direction != "v" or parsed is None:
            continue
        if isinstance(parsed.message, Dpo):
            offset = parsed.message.offset
        elif (frame.arbitration_id >> 16) & 0xFF == ETP_DT_PF:
            packet = offset + frame.data[0]
            sent.append((t, packet))
            if not lost:
                arrived_at.setdefault(packet, t + delay_s + FRAME_TIME_S)
    lost_copies = sum(
        1 for _, d, f, lost in trace.departures if d == "v" and lost and (f.arbitration_id >> 16) & 0xFF == ETP_DT_PF
    )
    for t, packet in sent:
        # A packet that goes again had not arrived when the vehicle asked for it (a round trip before it left).
        earlier = [s for s, p in sent if p == packet and s < t]
        if earlier:
            assert arrived_at.get(packet, math.inf) > t - 2 * delay_s - 2 * FRAME_TIME_S
    assert sender.chunks_retransmitted <= lost_copies


def test_at_1_percent_loss_20_seeds_take_within_2x_of_each_other() -> None:
    times = [_deliver(loss=0.01, seed=seed)[0] for seed in range(20)]
    assert max(times) <= 2 * min(times), times


def test_the_estimator_follows_rfc_6298_computed_by_hand() -> None:
    rtt = RttEstimator()
    assert rtt.rto_s == 0.25 and rtt.srtt_s is None  # the initial RTO before a sample
    rtt.sample(0.1)  # first: SRTT = R, RTTVAR = R/2, RTO = SRTT + max(G, 4 RTTVAR) = 0.1 + 0.2
    assert (rtt.srtt_s, rtt.rttvar_s, rtt.rto_s) == pytest.approx((0.1, 0.05, 0.3))
    rtt.sample(0.2)  # RTTVAR = 3/4 0.05 + 1/4 |0.1 - 0.2| = 0.0625; SRTT = 7/8 0.1 + 1/8 0.2 = 0.1125
    assert (rtt.srtt_s, rtt.rttvar_s, rtt.rto_s) == pytest.approx((0.1125, 0.0625, 0.3625))
    rtt.sample(0.05)  # RTTVAR = 3/4 0.0625 + 1/4 0.0625 = 0.0625; SRTT = 7/8 0.1125 + 1/8 0.05 = 0.1046875
    assert (rtt.srtt_s, rtt.rttvar_s, rtt.rto_s) == pytest.approx((0.1046875, 0.0625, 0.3546875))
    for expected in (0.709375, 1.41875, 2.8375, 4.0, 4.0):  # backoff doubles, up to the 4 s cap
        rtt.backoff()
        assert rtt.rto_s == pytest.approx(expected)
    rtt.sample(0.1)  # a new sample replaces the backed-off value: 0.048046875 and 0.1041015625
    assert rtt.rto_s == pytest.approx(0.1041015625 + 4 * 0.048046875)
    fast = RttEstimator()
    for _ in range(50):
        fast.sample(0.001)  # RTTVAR decays toward 0: the floor, not SRTT + G = 3 ms, bounds the RTO
    assert fast.rto_s == 0.05 and fast.min_rtt_s == 0.001


def test_karns_rule_a_repeated_cts_gives_no_round_trip_sample() -> None:
    vehicle = Vehicle()
    receiver = vehicle.receiver()
    sender = new_sender()
    opening = manifest_frames(sender.manifest, GATEWAY, VEHICLE) + [
        encode(Rts(len(sender.body)), "etp", GATEWAY, VEHICLE)
    ]
    answers: list[CanFrame] = []
    for frame in opening:
        answers += receiver.on_frame(frame, 0.0)
    assert [type(parse(f).message) for f in answers] == [Cts]  # type: ignore[union-attr]
    assert receiver.on_tick(0.2) == []  # within the initial RTO (0.25 s)
    repeated = receiver.on_tick(0.26)
    assert repeated == answers and receiver.rtt.rto_s == 0.5  # the same CTS, and the RTO backed off
    receiver.on_frame(encode(Dpo(255, 0), "etp", GATEWAY, VEHICLE), 0.3)
    assert receiver.rtt.samples == 0  # the answer could be to either CTS: no sample


def test_a_lost_manifest_frame_costs_a_round_trip_not_a_timeout() -> None:
    vehicle, sender = Vehicle(), new_sender()
    receiver = vehicle.receiver()
    opening = sender.start(0.0)
    answers = [a for i, f in enumerate(opening) if i != 2 for a in receiver.on_frame(f, 0.005)]  # Manifest3 lost
    assert [type(parse(f).message) for f in answers] == [Abort]  # type: ignore[union-attr]
    again = [out for answer in answers for out in sender.on_frame(answer, 0.006)]
    assert again == opening and sender.attempts == 2  # at once, not after the 0.25 s timeout
    answers = [a for f in again for a in receiver.on_frame(f, 0.011)]
    assert [type(parse(f).message) for f in answers] == [Cts]  # type: ignore[union-attr]


@pytest.mark.parametrize("delay_s", [0.0, 0.1])
def test_frames_swapped_with_their_neighbour_are_not_resent(delay_s: float) -> None:
    """10 % of frames held back one place (faults.FaultyLink): ~90 data frames out of order. Only a batch's last
    frame, held until a frame that can come only after the next CTS, is overdue and goes again; over the radio
    one swapped with the next batch's DPO still finds its place (seed 0 puts one there)."""
    vehicle, sender, trace = Vehicle(), new_sender(), Trace()
    down, up = FaultSettings(reorder=0.1, seed=0), FaultSettings(reorder=0.1, seed=100)
    run(sender, vehicle.receiver(), down, up, delay_s=delay_s, trace=trace)
    assert sender.state == "delivered" and vehicle.accepted[0][1] == sender.body
    batches = len(_cts_counts(trace))
    assert sender.chunks_retransmitted <= batches  # the old protocol: 1,214 resends for shuffled chunks


def _data_departures(trace: Trace) -> list[tuple[float, int]]:
    """(departure, packet number) of each ETP data frame toward the vehicle, numbered from the DPO before it."""
    offset, out = 0, []
    for t, direction, frame, _ in trace.departures:
        parsed = parse(frame)
        if direction != "v" or parsed is None:
            continue
        if isinstance(parsed.message, Dpo):
            offset = parsed.message.offset
        elif (frame.arbitration_id >> 16) & 0xFF == ETP_DT_PF:
            out.append((t, offset + frame.data[0]))
    return out


@pytest.mark.parametrize("delay_s", [0.0, 0.1])
def test_a_lost_packet_is_asked_for_only_once_it_is_overdue(delay_s: float) -> None:
    clean = Trace()
    run(new_sender(), Vehicle().receiver(), delay_s=delay_s, trace=clean)
    left_s = dict((packet, t) for t, packet in _data_departures(clean))[100]
    vehicle, sender, trace = Vehicle(), new_sender(), Trace()
    receiver = vehicle.receiver()
    run(sender, receiver, delay_s=delay_s, cut=(left_s - 1e-6, left_s + 1e-6), trace=trace)  # packet 100 only
    assert sender.state == "delivered" and sender.chunks_retransmitted == 1
    parsed = [(t, parse(f)) for t, d, f, _ in trace.departures if d == "g"]
    asked = [(t, p.message) for t, p in parsed if p is not None and isinstance(p.message, Cts)]
    request_s = next(t for t, cts in asked if cts.next_packet == 100)
    # Packet 100 would have arrived a frame time and the delay after it left, and its batch's last packet (255) a
    # further 155 frame times on. It is overdue once a later packet has come and a late frame's allowance (at
    # least 20 ms) has passed: at 0 ms the batch's end plus the allowance, over the radio the next batch's start,
    # which is timed to come 20 ms after that end (RFC 8985's rule: a later packet delivered, and a reordering
    # window).
    end_s = left_s + delay_s + FRAME_TIME_S + 155 * FRAME_TIME_S
    assert end_s + MIN_ALLOWANCE_S - 2 * FRAME_TIME_S <= request_s <= end_s + receiver.rtt.rto_s
