"""The vehicle's pure protocol, frame by frame: authentication, sessions, safe stops, replays and restarts."""

from __future__ import annotations

import pytest

from tests.bridge.secure_harness import (
    FORGER,
    WRONG_KEY,
    Gateway,
    command,
    feed,
    new_protocol,
    results,
    run_with_forger,
)
from tests.bridge.transfer_harness import (
    GATEWAY,
    KEY,
    VEHICLE,
    new_sender,
    reference_payload,
    reference_trajectory,
    run,
)
from worksite_engine.bridge.command_sender import RUN_PLAN, START_STREAM, STOP, CommandSender
from worksite_engine.bridge.manifest import build_manifest, manifest_frames
from worksite_engine.bridge.setpoints import encode_payload, resample
from worksite_engine.bridge.transfer_codes import ResultCode
from worksite_engine.bridge.transfer_sender import PlanSender
from worksite_engine.bridge.vehicle_protocol import VehicleProtocol

SETPOINTS = resample(reference_trajectory(), 10)


def delivered(protocol: VehicleProtocol, plan_id: int, sequence: int, start_s: float = 0.0) -> float:
    sender = new_sender(plan_id=plan_id, sequence=sequence)
    end_s = run(sender, protocol, start_s=start_s)  # type: ignore[arg-type]
    assert sender.state == "delivered", sender.reason
    return end_s


def prepared(protocol: VehicleProtocol, now_s: float, duration_s: float = 25.0) -> list:
    """The simulation the node would run, done: the protocol hears it like the node's thread reports."""
    out = []
    while protocol.to_prepare:
        out += protocol.plan_prepared(protocol.to_prepare.pop(0).manifest.plan_id, duration_s, now_s)
    return out


# --- sessions and forgers -------------------------------------------------------------------------------------


def forged_manifest(source: int, key: bytes, plan_id: int = 7, sequence: int = 1) -> list:
    manifest, _ = build_manifest(plan_id, sequence, b"forged" * 10, key)
    return manifest_frames(manifest, source, VEHICLE)


@pytest.mark.parametrize(
    "forgery",
    [(FORGER, KEY, 900, 99), (FORGER, WRONG_KEY, 900, 99), (GATEWAY, WRONG_KEY, 900, 99), (GATEWAY, WRONG_KEY, 7, 1)],
    ids=["0x99 under the key", "0x99", "0x80 spoofed", "0x80 spoofed, the real plan's id and sequence"],
)
def test_a_forger_cannot_take_over_or_stall_a_delivery(forgery: tuple[int, bytes, int, int]) -> None:
    source, key, plan_id, sequence = forgery
    clean_s = run_with_forger(new_sender(), new_protocol(), [], every_s=1e9)
    vehicle = new_protocol()
    sender = new_sender()
    # A newer sequence than the real one: were the manifest believed, it would replace the transfer. Sent
    # before the real manifest too, when the vehicle's refusal carries the real transfer's tag.
    forged = forged_manifest(source, key, plan_id, sequence)
    forged_s = run_with_forger(sender, vehicle, forged, every_s=0.5)
    assert sender.state == "delivered", sender.reason
    assert forged_s <= 2.0 * clean_s and sender.chunks_retransmitted == 0
    assert vehicle.plan is not None and vehicle.plan.body == sender.body
    assert vehicle.memory.last_sequence == 1


def test_a_manifest_from_an_unexpected_source_is_answered_and_changes_nothing() -> None:
    vehicle = new_protocol()
    out = feed(vehicle, forged_manifest(0x81, KEY, plan_id=5), 0.0)
    assert results(out) == [(ResultCode.WRONG_SOURCE, 5)] and out[0].arbitration_id & 0xFF == VEHICLE
    assert (out[0].arbitration_id >> 8) & 0xFF == 0x81  # told to the gateway that is not ours
    assert vehicle.receiver._session is None and vehicle.memory.last_sequence == -1


def test_a_plan_made_for_another_gateway_address_is_refused_and_the_vehicle_keeps_serving() -> None:
    vehicle = new_protocol()
    payload = encode_payload(SETPOINTS, 10, 0x81, VEHICLE)  # the route made it for 0x81, the gateway is 0x80
    sender = new_sender(plan_id=3, sequence=1, payload=payload)
    run(sender, vehicle)  # type: ignore[arg-type]
    assert sender.state == "failed" and "another gateway address" in sender.reason
    assert vehicle.plan is None and vehicle.memory.last_sequence == -1
    delivered(vehicle, 4, 2, start_s=5.0)
    assert vehicle.plan is not None and vehicle.plan.manifest.plan_id == 4


# --- commands ---------------------------------------------------------------------------------------------------


def test_commands_need_the_key_and_fresh_freshness() -> None:
    vehicle = new_protocol()
    delivered(vehicle, 7, 1)
    prepared(vehicle, 2.0)
    assert vehicle.run.state == "driving"
    forged = command(STOP, 7, 5, key=WRONG_KEY)
    out = feed(vehicle, forged, 2.1)
    assert results(out) == [(ResultCode.BAD_AUTH, 7)] and vehicle.run.state == "driving"
    from_forger = command(STOP, 7, 5, source=FORGER)
    assert results(feed(vehicle, from_forger, 2.2)) == [(ResultCode.WRONG_SOURCE, 7)]
    assert vehicle.run.state == "driving"
    stop = command(STOP, 7, 5)
    assert results(feed(vehicle, stop, 2.3)) == [(ResultCode.ACCEPTED, 7)]
    assert vehicle.run.state == "stopped" and vehicle.run.latched
    run_plan = command(RUN_PLAN, 7, 6)
    assert results(feed(vehicle, run_plan, 2.4)) == [(ResultCode.STARTED, 7)]
    assert vehicle.run.state == "driving"
    # The same Stop again (a replay) is stale: refused, with the freshness the vehicle stands at.
    out = feed(vehicle, stop, 2.5)
    assert results(out) == [(ResultCode.BAD_AUTH, 7)] and vehicle.run.state == "driving"
    assert len(out) == 2 and out[1].data[0] == 0x43  # FreshnessSync


def test_a_restarted_gateway_catches_up_with_the_vehicles_freshness() -> None:
    vehicle = new_protocol()
    for freshness in range(1, 40):
        feed(vehicle, command(STOP, 0, freshness), 0.0)
    restarted = CommandSender(Gateway().counter, START_STREAM)
    wire = restarted.start(1.0)
    for _ in range(4):
        answers = [a for f in wire for a in vehicle.on_frame(f, 1.0)]
        wire = [w for a in answers for w in restarted.on_frame(a, 1.0)]
    assert restarted.state == "done" and restarted.attempts == 2 and vehicle.run.state == "streaming"
    # A gateway far ahead (it sent for hours to a vehicle that was off) is brought back too.
    ahead = Gateway()
    ahead.counter.last = 500_000
    far = CommandSender(ahead.counter, STOP)
    wire = far.start(2.0)
    for _ in range(4):
        answers = [a for f in wire for a in vehicle.on_frame(f, 2.0)]
        wire = [w for a in answers for w in far.on_frame(a, 2.0)]
    assert far.state == "done" and vehicle.run.state == "stopped"


# --- safe states ------------------------------------------------------------------------------------------------


def test_a_stop_holds_when_an_earlier_plans_simulation_finishes() -> None:
    vehicle, gateway = new_protocol(), Gateway()
    end_s = delivered(vehicle, 7, 1)
    assert vehicle.run.state == "preparing"
    feed(vehicle, gateway.command(START_STREAM), end_s)
    feed(vehicle, gateway.setpoint(SETPOINTS[100]), end_s + 0.1)
    for k in range(40):  # the stream stops; time passes
        feed(vehicle, [], end_s + 0.2 + 0.05 * k)
    assert vehicle.run.state == "stopped_stream_timeout"
    assert prepared(vehicle, end_s + 36.0) == []  # the plan's simulation is ready 36 s later
    feed(vehicle, [], end_s + 36.1)
    assert vehicle.run.state == "stopped_stream_timeout"
    answer = results(feed(vehicle, gateway.command(RUN_PLAN, 7), end_s + 37.0))
    assert answer == [(ResultCode.STARTED, 7)] and vehicle.run.state == "driving"


def stream(vehicle: VehicleProtocol, gateway: Gateway, indices: list[int], start_s: float) -> list:
    out = feed(vehicle, gateway.command(START_STREAM), start_s)
    for k, index in enumerate(indices):
        out += feed(vehicle, gateway.setpoint(SETPOINTS[index]), start_s + 0.1 * (k + 1))
    return out


@pytest.mark.parametrize("counters", [[10, 11, 12, 12, 13, 14], [5, 6, 7, 8, 9, 3, 4, 5]], ids=["stuck", "backwards"])
def test_a_stuck_or_backward_counter_stops_the_stream_and_keeps_it_stopped(counters: list[int]) -> None:
    vehicle, gateway = new_protocol(), Gateway()
    stream(vehicle, gateway, counters, 0.0)
    fault = next(k for k in range(1, len(counters)) if (counters[k] - counters[k - 1]) % 16 in (0, 10))
    assert vehicle.counts.setpoints_acted == fault
    assert vehicle.run.state == "stopped" and "rolling counter" in vehicle.run.stop_reason
    for k in range(20):  # good setpoints afterwards, for a while: still stopped
        feed(vehicle, gateway.setpoint(SETPOINTS[40 + k]), 2.0 + 0.1 * k)
    assert vehicle.run.state == "stopped" and vehicle.counts.setpoints_acted == fault
    stream(vehicle, gateway, [60, 61], 10.0)
    assert vehicle.run.state == "streaming" and vehicle.counts.setpoints_acted == fault + 2


def test_no_forged_setpoint_is_acted_on() -> None:
    vehicle, gateway = new_protocol(), Gateway()
    stream(vehicle, gateway, [100, 101, 102], 0.0)
    forged_key, spoofer = Gateway(key=WRONG_KEY), Gateway(source=FORGER)
    forged_key.counter.last = spoofer.counter.last = 1000  # far ahead: freshness alone would let them in
    acted = []
    for k in range(30):
        now_s = 0.4 + 0.1 * k
        real = SETPOINTS[103 + k]
        forged = SETPOINTS[(103 + k + 1) % len(SETPOINTS)]  # the next counter, another pose
        feed(vehicle, forged_key.setpoint(forged) + spoofer.setpoint(forged), now_s - 0.05)
        feed(vehicle, gateway.setpoint(real), now_s)
        assert vehicle.watchdog.latest is not None
        acted.append(vehicle.watchdog.latest.sample_index)
    assert acted == [103 + k for k in range(30)] and vehicle.run.state == "streaming"
    replayed = gateway.setpoint(SETPOINTS[133])
    feed(vehicle, replayed, 3.5)
    assert results(feed(vehicle, replayed, 3.55)) == [(ResultCode.BAD_AUTH, 0)]  # a captured one again: stale
    assert vehicle.counts.setpoints_acted == 3 + 30 + 1


def test_setpoints_without_an_authenticated_start_stream_are_not_acted_on() -> None:
    vehicle, gateway = new_protocol(), Gateway()
    out = feed(vehicle, gateway.setpoint(SETPOINTS[5]), 0.0)
    assert results(out) == [(ResultCode.HELD, 0)] and vehicle.counts.setpoints_acted == 0
    assert vehicle.run.state == "idle"


def test_a_stalled_control_loop_stops_the_machine() -> None:
    vehicle = new_protocol()
    delivered(vehicle, 7, 1)
    prepared(vehicle, 2.0)
    feed(vehicle, [], 2.1)
    feed(vehicle, [], 2.7)  # the loop was frozen for 0.6 s
    assert vehicle.run.state == "stopped" and "stalled" in vehicle.run.stop_reason


# --- replay and restarts ----------------------------------------------------------------------------------------


def test_a_superseded_plan_is_refused_as_replayed_before_and_after_a_restart() -> None:
    vehicle = new_protocol()
    delivered(vehicle, 7, 1)
    delivered(vehicle, 8, 2, start_s=5.0)
    for protocol in (vehicle, VehicleProtocol(VEHICLE, GATEWAY, KEY, vehicle.saved())):
        old = new_sender(plan_id=7, sequence=1)
        run(old, protocol, start_s=10.0)  # type: ignore[arg-type]
        assert old.state == "failed" and old.result_code == ResultCode.REPLAYED_PLAN


def test_a_plan_killed_while_preparing_runs_after_the_restart() -> None:
    vehicle = new_protocol()
    delivered(vehicle, 7, 1)
    restarted = VehicleProtocol(VEHICLE, GATEWAY, KEY, vehicle.saved())
    assert restarted.run.state == "preparing" and [p.manifest.plan_id for p in restarted.to_prepare] == [7]
    assert restarted.plan is not None and restarted.plan.body == vehicle.plan.body  # type: ignore[union-attr]
    assert results(prepared(restarted, 30.0)) == [(ResultCode.STARTED, 7)]
    assert restarted.run.state == "driving"


def test_a_plan_killed_while_driving_stops_after_the_restart_and_waits_for_run_plan() -> None:
    vehicle = new_protocol()
    delivered(vehicle, 7, 1)
    prepared(vehicle, 2.0)
    restarted = VehicleProtocol(VEHICLE, GATEWAY, KEY, vehicle.saved())
    assert restarted.run.state == "stopped" and restarted.run.latched and restarted.to_prepare == []
    assert restarted.run.status_of(7) == ResultCode.STARTED
    for k in range(10):
        feed(restarted, [], 3.0 + k)
    assert restarted.run.state == "stopped"


def test_a_plan_taken_during_a_stop_is_held_and_never_reported_started() -> None:
    vehicle, gateway = new_protocol(), Gateway()
    feed(vehicle, gateway.command(STOP), 0.0)
    delivered(vehicle, 7, 1, start_s=1.0)
    assert prepared(vehicle, 5.0) == [] and vehicle.run.state == "stopped"
    query = PlanSender(*build_manifest(7, 1, reference_payload(), KEY), GATEWAY, VEHICLE)
    run(query, vehicle, start_s=6.0)  # type: ignore[arg-type]  # the manifest again: how the plan stands
    assert query.result_code == ResultCode.HELD


def test_the_vehicles_state_survives_a_kill_at_any_point() -> None:
    """A delivery, preparation, driving, a stream and a stop, with a kill after every 25th frame the vehicle
    handles: each restart (from what the node would have on disk) is never moving, keeps a plan it said
    Accepted, and runs a plan that was preparing."""
    vehicle, gateway = new_protocol(), Gateway()
    on_disk = vehicle.saved()
    said_accepted: int | None = None
    sender = new_sender(plan_id=7, sequence=1)
    wire = [("v", f) for f in sender.start(0.0)]
    now_s, handled, kills = 0.0, 0, 0
    script = [gateway.command(START_STREAM), gateway.setpoint(SETPOINTS[50]), gateway.command(STOP)]
    while wire or script:
        if not wire:
            wire = [("v", f) for f in script.pop(0)]
        direction, frame = wire.pop(0)
        now_s += 0.001
        if direction == "g":
            wire += [("v", f) for f in sender.on_frame(frame, now_s)]
            continue
        answers = vehicle.on_frame(frame, now_s) + vehicle.on_tick(now_s)
        if vehicle.dirty:  # the node writes the state file before it sends the answers
            on_disk, vehicle.dirty = vehicle.saved(), False
        if (ResultCode.ACCEPTED, 7) in results(answers):
            said_accepted = 7
            answers += prepared(vehicle, now_s)  # its simulation, done at once
            on_disk = vehicle.saved()
        wire += [("g", f) for f in answers]
        handled += 1
        if handled % 25 == 0:
            kills += 1
            restarted = VehicleProtocol(VEHICLE, GATEWAY, KEY, on_disk)
            assert restarted.run.state not in ("driving", "streaming")
            if said_accepted is not None:
                assert restarted.plan is not None and restarted.plan.manifest.plan_id == said_accepted
                assert restarted.run.status_of(7) in (ResultCode.STARTED, ResultCode.ACCEPTED, ResultCode.HELD)
            if restarted.run.state == "preparing":
                assert [p.manifest.plan_id for p in restarted.to_prepare] == [7]
    # A kill after every 25th frame of the whole exchange: none of it goes unkilled (873 body packets and more).
    assert kills == handled // 25 and handled > 873 and said_accepted == 7 and sender.state == "delivered"
    assert vehicle.run.state == "stopped"
