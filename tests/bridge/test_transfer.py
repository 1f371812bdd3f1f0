"""Plan transfer, frame by frame: every fault of the issue, and the refusals that keep a corrupt plan out."""

from __future__ import annotations

import pytest

from tests.bridge.transfer_harness import GATEWAY, KEY, VEHICLE, Vehicle, new_sender, reference_payload, run
from worksite_engine.bridge.faults import FaultSettings
from worksite_engine.bridge.manifest import build_manifest
from worksite_engine.bridge.setpoints import decode_payload
from worksite_engine.bridge.transfer_codes import ResultCode
from worksite_engine.bridge.transfer_sender import PlanSender

FAULTS = {
    "none": FaultSettings(),
    "loss 1 %": FaultSettings(loss=0.01),
    "loss 10 %": FaultSettings(loss=0.10),
    "bursts 5 %": FaultSettings(burst_loss=0.05, mean_burst_frames=6),
    "duplicates": FaultSettings(duplicate=0.10),
    "reordering": FaultSettings(reorder=0.10),
    "corrupt bytes": FaultSettings(corrupt=0.03),
    "all at once": FaultSettings(loss=0.03, burst_loss=0.03, duplicate=0.05, reorder=0.05, corrupt=0.02),
}


@pytest.mark.parametrize("name", FAULTS)
@pytest.mark.parametrize("seed", [1, 2])
def test_the_plan_arrives_intact_under_each_fault(name: str, seed: int) -> None:
    fault = FAULTS[name]
    down = FaultSettings(**{**fault.__dict__, "seed": seed})
    up = FaultSettings(**{**fault.__dict__, "seed": seed + 100})
    vehicle, sender = Vehicle(), new_sender()
    run(sender, vehicle.receiver(), down, up)
    assert sender.state == "delivered", sender.reason
    assert len(vehicle.accepted) == 1 and vehicle.accepted[0][1] == sender.body
    assert decode_payload(vehicle.accepted[0][1], GATEWAY, VEHICLE)[0] == 10
    if name == "none":
        assert sender.chunks_retransmitted == 0 and sender.chunks_sent == sender.packets_total


def test_a_link_loss_resumes_from_the_last_acked_chunk() -> None:
    vehicle, sender = Vehicle(), new_sender()
    run(sender, vehicle.receiver(), cut=(0.3, 2.0))
    assert sender.state == "delivered"
    # Only the window in flight at the cut went twice, not the plan.
    assert sender.chunks_retransmitted <= 2 * 16
    assert vehicle.accepted[0][1] == sender.body


def test_a_restarted_gateway_resumes_the_vehicles_transfer() -> None:
    vehicle = Vehicle()
    receiver = vehicle.receiver()
    first = new_sender()
    run(first, receiver, limit_s=0.4)
    assert not first.done and first.acked_chunks > 100
    second = new_sender()  # a new process: same plan, same manifest
    run(second, receiver, start_s=1.0)
    assert second.state == "delivered"
    assert second.chunks_sent < second.manifest.chunk_count - 100
    assert vehicle.accepted[0][1] == second.body


def test_a_restarted_vehicle_takes_the_plan_from_the_start() -> None:
    vehicle, sender = Vehicle(), new_sender()
    run(sender, vehicle.receiver(), limit_s=0.4)
    restarted = vehicle.receiver()  # memory on disk survives; the half-received chunks do not
    run(sender, restarted, start_s=1.0)
    assert sender.state == "delivered" and vehicle.accepted[0][1] == sender.body


def test_a_vehicle_that_never_answers_fails_the_delivery_with_a_reason() -> None:
    sender = new_sender()
    run(sender, Vehicle().receiver(), down=FaultSettings(loss=1.0))
    assert sender.state == "failed"
    assert "no answer from the vehicle at address 0x85" in sender.reason
    assert sender.attempts == sender.config.max_attempts


def test_a_forged_plan_is_refused() -> None:
    vehicle, sender = Vehicle(), new_sender(key=b"not the vehicle's key at all....")
    run(sender, vehicle.receiver())
    assert sender.state == "failed" and "MAC" in sender.reason
    assert vehicle.accepted == [] and vehicle.memory.last_sequence == -1


def test_a_plan_altered_after_signing_is_refused() -> None:
    manifest, body = build_manifest(7, 1, reference_payload(), KEY)
    altered = bytearray(body)
    altered[100] ^= 0x01  # the chunks' own CRC-8 is recomputed by the sender, so only the CRC-32 can see it
    vehicle = Vehicle()
    sender = PlanSender(manifest, bytes(altered), GATEWAY, VEHICLE)
    run(sender, vehicle.receiver())
    assert sender.state == "failed" and "CRC-32" in sender.reason and sender.crc_failures == 2
    assert vehicle.accepted == []


def test_a_replayed_plan_and_a_stale_sequence_are_refused() -> None:
    vehicle = Vehicle()
    receiver = vehicle.receiver()
    run(new_sender(plan_id=7, sequence=5), receiver)
    assert len(vehicle.accepted) == 1
    # The same frames again are only the vehicle repeating its answer: accepted once, never run twice.
    again = new_sender(plan_id=7, sequence=5)
    run(again, receiver)
    assert again.state == "delivered" and len(vehicle.accepted) == 1
    replay = new_sender(plan_id=7, sequence=6)  # a validly signed old plan id under a new sequence
    run(replay, receiver)
    assert replay.state == "failed" and "replay" in replay.reason
    stale = new_sender(plan_id=8, sequence=4)
    run(stale, receiver)
    assert stale.state == "failed" and "newer plan" in stale.reason
    assert [code for _, code in receiver.rejections] == [ResultCode.REPLAYED_PLAN, ResultCode.STALE_SEQUENCE]
    newer = new_sender(plan_id=9, sequence=6)
    run(newer, receiver)
    assert newer.state == "delivered" and len(vehicle.accepted) == 2


def test_every_refusal_is_counted_beyond_the_remembered_ones() -> None:
    """The list of refusals is bounded (a forger's flood cannot grow it); the count goes on, so DM1 keeps up."""
    from worksite_engine.bridge.manifest import manifest_frames
    from worksite_engine.bridge.transfer_receiver import REMEMBERED_REJECTIONS

    receiver = Vehicle().receiver()
    forged, _ = build_manifest(5, 1, reference_payload(), b"someone else's key, 32 bytes....")
    refusals = REMEMBERED_REJECTIONS + 6
    for _ in range(refusals):
        for frame in manifest_frames(forged, GATEWAY, VEHICLE):
            receiver.on_frame(frame, 0.0)
    assert receiver.rejection_count == refusals and len(receiver.rejections) == REMEMBERED_REJECTIONS
