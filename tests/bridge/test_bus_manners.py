"""Issue 26's bus items on real python-can buses: claims and contention, Requests, DM1, 0xFF padding, the log's
T and R without echoes, udp_multicast channels that do not hear each other, and a controller that goes
error-passive, bus-off or runs out of transmit queue (through a fault-injecting bus, as there is no vcan)."""

from __future__ import annotations

import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from tests.bridge import bus_helpers as buses
from tests.bridge.fault_bus import FaultInjectingBus
from tests.bridge.transfer_harness import GATEWAY, KEY, VEHICLE, new_sender, reference_trajectory
from worksite_engine.bridge import codec
from worksite_engine.bridge.address_claim import PGN_ADDRESS_CLAIMED, J1939Name, request_frame, vehicle_name
from worksite_engine.bridge.bus.delivery import deliver
from worksite_engine.bridge.bus.exchange import run_exchange
from worksite_engine.bridge.bus.link import CanLink
from worksite_engine.bridge.bus.settings import BusSettings
from worksite_engine.bridge.bus.vehicle_process import VehicleNode
from worksite_engine.bridge.command_sender import START_STREAM, CommandSender, FreshnessCounter
from worksite_engine.bridge.diagnostics import Dm1Listener, Dtc
from worksite_engine.bridge.frames import CanFrame
from worksite_engine.bridge.j1939 import pgn_of
from worksite_engine.bridge.requests import NACK, parse_acknowledgement
from worksite_engine.bridge.setpoints import resample
from worksite_engine.bridge.streaming import stream_frames
from worksite_engine.bridge.transfer_codes import ResultCode


def _heard(link: CanLink, seconds: float) -> list[CanFrame]:
    frames, end = [], time.monotonic() + seconds
    while time.monotonic() < end:
        frame = link.recv(0.01)
        if frame is not None:
            frames.append(frame)
    return frames


@contextmanager
def _node(settings: BusSettings, key: bytes, state: Path, address: int = VEHICLE) -> Iterator[VehicleNode]:
    link = CanLink(settings)
    node = VehicleNode(link, address, key, state)
    thread = threading.Thread(target=node.run, daemon=True)
    thread.start()
    try:
        yield node
    finally:
        node.stop()
        thread.join(5)
        link.close()


def test_two_vehicles_at_one_address_end_at_two_and_the_lower_name_keeps_it(tmp_path: Path) -> None:
    settings = buses.virtual_settings()
    keys = [b"first vehicle's key, 32 bytes..", b"second vehicle's key, 32 bytes."]
    names = [vehicle_name(k) for k in keys]
    with CanLink(settings) as listener:
        with _node(settings, keys[0], tmp_path / "a.json") as a, _node(settings, keys[1], tmp_path / "b.json") as b:
            deadline = time.monotonic() + 5
            while not (a.manners.ready and b.manners.ready) and time.monotonic() < deadline:
                time.sleep(0.02)
            winner, loser = (a, b) if names[0].value < names[1].value else (b, a)
            assert winner.address == VEHICLE and loser.address != VEHICLE and 0x81 <= loser.address <= 0xF7
            # Both answer a Request for Address Claimed with their NAMEs at their addresses.
            listener.send(request_frame(PGN_ADDRESS_CLAIMED, GATEWAY))
            claims = {
                f.arbitration_id & 0xFF: J1939Name.from_bytes(f.data)
                for f in _heard(listener, 0.3)
                if pgn_of(f.arbitration_id) == PGN_ADDRESS_CLAIMED
            }
    assert claims[winner.address] == winner.manners.claimer.name and claims[loser.address] == loser.manners.claimer.name


def test_requests_dm1_and_padding_on_a_bus(tmp_path: Path) -> None:
    settings = buses.virtual_settings()
    setpoints = resample(reference_trajectory(), 10)[100:104]
    with buses.vehicle_thread(settings, tmp_path / "state.json", stream_timeout_s=0.3) as vehicle:
        with CanLink(settings) as gateway:
            gateway.send(request_frame(0xF004, GATEWAY, VEHICLE))  # EEC1: answered with the latest
            gateway.send(request_frame(0xFEEE, GATEWAY, VEHICLE))  # ET1: not ours, NACKed
            heard = _heard(gateway, 0.3)
            counter = FreshnessCounter(KEY, GATEWAY, VEHICLE)
            start = CommandSender(counter, START_STREAM)  # an authenticated StartStream (issue 26)
            run_exchange(gateway, start)
            assert start.state == "done", start.reason
            for setpoint in setpoints:  # a short stream, then silence: the watchdog stops the machine
                gateway.send_all(stream_frames(setpoint, KEY, counter.next(), GATEWAY, VEHICLE))
                time.sleep(0.1)
            stopped = _heard(gateway, 1.0)
    eec1 = [f for f in heard if f.arbitration_id == 0x0CF00400 | VEHICLE]
    assert eec1 and eec1[0].data[0] == 0xFF and eec1[0].data[5:] == b"\xff\xff\xff"  # not available, not 0
    nacks = [parse_acknowledgement(f) for f in heard if pgn_of(f.arbitration_id) == 0xE800]
    assert (NACK, 0xFEEE, GATEWAY) in nacks
    assert vehicle.state == "stopped_stream_timeout"
    listener = Dm1Listener()
    for frame in stopped:
        listener.on_frame(frame)
    dtcs, amber = listener.latest[VEHICLE]
    assert Dtc(639, 9, 1) in dtcs and amber


def test_a_refused_plan_raises_its_dtc(tmp_path: Path) -> None:
    settings = buses.virtual_settings()
    with buses.vehicle_thread(settings, tmp_path / "state.json"):
        with CanLink(settings) as gateway:
            forged = deliver(gateway, new_sender(plan_id=31, sequence=1, key=b"someone else's key, 32 bytes...."))
            listener = Dm1Listener()
            for frame in _heard(gateway, 1.2):
                listener.on_frame(frame)
    assert forged.state == "failed"
    # Its header MAC fails first (issue 26's authenticated manifest): BadAuth, once for each time it was sent.
    refused = [d for d in listener.latest[VEHICLE][0] if (d.spn, d.fmi) == (520192 + int(ResultCode.BAD_AUTH), 19)]
    assert refused and refused[0].occurrences >= 1


def test_the_log_marks_sent_frames_t_and_holds_no_echoes_on_udp_multicast(tmp_path: Path) -> None:
    settings = buses.multicast_settings()
    log = tmp_path / "gateway.log"
    with CanLink(settings, log_path=log) as gateway, CanLink(settings) as other:
        sent = codec.encode("CCVS1", {"WheelBasedVehicleSpeed": 3.0}, GATEWAY)
        gateway.send(sent)
        time.sleep(0.05)
        assert other.recv(0.5) is not None  # the other node hears it
        assert gateway.recv(0.2) is None  # its sender does not hear its own echo
        other.send(codec.encode("CCVS1", {"WheelBasedVehicleSpeed": 4.0}, VEHICLE))
        assert gateway.recv(0.5) is not None
    lines = [line for line in log.read_text().splitlines() if line.strip()]
    assert len(lines) == 2 and lines[0].endswith(" T") and lines[1].endswith(" R")


def test_udp_multicast_channels_do_not_hear_each_other() -> None:
    one, two = buses.multicast_settings(), buses.multicast_settings()
    assert one.channel != two.channel
    with CanLink(one) as a, CanLink(one) as a_peer, CanLink(two) as b:
        a.send(codec.encode("CCVS1", {"WheelBasedVehicleSpeed": 1.0}, 0x81))
        assert a_peer.recv(0.5) is not None
        assert b.recv(0.3) is None


def test_a_controller_out_of_queue_error_passive_and_bus_off_is_ridden_out(tmp_path: Path) -> None:
    settings = buses.virtual_settings()
    faulty = FaultInjectingBus(settings.channel)
    with buses.vehicle_thread(settings, tmp_path / "state.json"):
        link = CanLink(settings, bus=faulty)
        try:
            faulty.refuse_sends = 3  # ENOBUFS three times: the link waits, doubling, and sends
            faulty.error_passive()
            link.recv(0.01)
            assert link.health.state == "error_passive"
            sender = new_sender(plan_id=51, sequence=1)
            link.send_all(sender.start(time.monotonic()))
            assert link.health.counts.sends_refused == 3 and link.health.state == "active"
            off_at = None
            while not sender.done:
                frame = link.recv(0.001)
                now = time.monotonic()
                if frame is not None:
                    link.send_all(sender.on_frame(frame, now))
                link.send_all(sender.on_tick(now))
                if off_at is None and sender.acked_chunks > 300:
                    faulty.bus_off()
                    off_at = now
                    link.recv(0.01)
                    assert link.health.state == "bus_off"
                    assert "bus-off" in link.health.report()
                if off_at is not None and now - off_at > 0.5 and faulty.off:
                    faulty.restart()  # the kernel's restart-ms brings the controller back
            assert sender.state == "delivered", sender.reason
            assert link.health.state == "active" and link.health.counts.bus_offs == 1
            assert link.health.counts.frames_dropped > 0  # what the bus-off ate, resent by the transfer
        finally:
            link.close()


def test_a_vehicle_process_claims_its_address_under_its_keys_name(tmp_path: Path) -> None:
    settings = buses.multicast_settings()
    process = buses.start_vehicle_process(settings, buses.write_key(tmp_path))
    try:
        buses.wait_until_up(process)
        with CanLink(settings) as gateway:
            deadline, claims = time.monotonic() + 10, {}
            while VEHICLE not in claims and time.monotonic() < deadline:
                gateway.send(request_frame(PGN_ADDRESS_CLAIMED, GATEWAY))
                for frame in _heard(gateway, 0.4):
                    if pgn_of(frame.arbitration_id) == PGN_ADDRESS_CLAIMED:
                        claims[frame.arbitration_id & 0xFF] = J1939Name.from_bytes(frame.data)
    finally:
        process.terminate()
        process.wait(10)
    assert claims[VEHICLE] == vehicle_name(KEY)
