"""Issue 26 on real python-can buses: forgers, address mismatches, kills while preparing, safe stops."""

from __future__ import annotations

import os
import subprocess
import sys
import threading
import time
from pathlib import Path

from tests.bridge.bus_helpers import (
    REPO,
    listen_telemetry,
    multicast_settings,
    start_vehicle_process,
    vehicle_thread,
    virtual_settings,
    write_key,
)
from tests.bridge.secure_harness import FORGER, WRONG_KEY
from tests.bridge.transfer_harness import GATEWAY, KEY, VEHICLE, new_sender, reference_trajectory
from worksite_engine.bridge.bus.delivery import deliver
from worksite_engine.bridge.bus.exchange import run_exchange
from worksite_engine.bridge.bus.link import CanLink
from worksite_engine.bridge.bus.settings import BusSettings
from worksite_engine.bridge.command_sender import (
    RUN_PLAN,
    START_STREAM,
    STOP,
    CommandSender,
    FreshnessCounter,
    StartWatcher,
    WatchConfig,
)
from worksite_engine.bridge.manifest import build_manifest, manifest_frames
from worksite_engine.bridge.setpoints import encode_payload, resample
from worksite_engine.bridge.streaming import stream_frames
from worksite_engine.bridge.transfer_codes import ResultCode
from worksite_engine.bridge.transfer_sender import PlanSender

SETPOINTS = resample(reference_trajectory(), 10)


class Forger(threading.Thread):
    """Another node on the bus sending a forged manifest every 0.5 s: from 0x99, and spoofing the gateway."""

    def __init__(self, settings: BusSettings, every_s: float = 0.5):
        super().__init__(daemon=True)
        manifest, _ = build_manifest(900, 99, b"forged" * 10, WRONG_KEY)
        self.frames = manifest_frames(manifest, FORGER, VEHICLE) + manifest_frames(manifest, GATEWAY, VEHICLE)
        self.settings, self.every_s, self.sent = settings, every_s, 0
        self.halt = threading.Event()

    def run(self) -> None:
        with CanLink(self.settings) as link:
            while not self.halt.wait(self.every_s):
                link.send_all(self.frames)
                self.sent += 1


def timed_delivery(link: CanLink, sender: PlanSender) -> float:
    started = time.monotonic()
    deliver(link, sender)
    assert sender.state == "delivered", sender.reason
    return time.monotonic() - started


def test_a_vehicle_process_refuses_mismatches_and_a_forger_neither_takes_over_nor_stalls_a_delivery(
    tmp_path: Path,
) -> None:
    settings = multicast_settings()
    key_file = write_key(tmp_path)
    vehicle = start_vehicle_process(settings, key_file)
    try:
        time.sleep(1.5)  # python start-up
        with CanLink(settings) as gateway:
            # The route made the payload for gateway 0x81, the gateway sends from 0x80: refused, not a dead vehicle.
            mismatched = encode_payload(SETPOINTS, 10, 0x81, VEHICLE)
            refused = new_sender(plan_id=1, sequence=1, payload=mismatched)
            deliver(gateway, refused)
            assert refused.state == "failed" and refused.result_code == ResultCode.BAD_PAYLOAD
            # A gateway at an address the vehicle was not given: told so, and nothing changes.
            manifest, body = build_manifest(2, 2, encode_payload(SETPOINTS, 10, 0x81, VEHICLE), KEY)
            with CanLink(settings) as other:
                stranger = deliver(other, PlanSender(manifest, body, 0x81, VEHICLE))
            assert stranger.state == "failed" and stranger.result_code == ResultCode.WRONG_SOURCE
            assert vehicle.poll() is None
            clean_s = timed_delivery(gateway, new_sender(plan_id=3, sequence=3))
            forger = Forger(settings)
            forger.start()
            try:
                forged = new_sender(plan_id=4, sequence=4)
                forged_s = timed_delivery(gateway, forged)
            finally:
                forger.halt.set()
                forger.join(5)
            heard = listen_telemetry(gateway, 0.5)
        assert forger.sent >= 1 and forged_s <= 2.0 * clean_s, (clean_s, forged_s, forger.sent)
        assert forged.chunks_retransmitted <= 0.05 * forged.manifest.chunk_count
        telemetry = heard.latest(VEHICLE)
        assert telemetry is not None and telemetry.plan_id == 4
        assert vehicle.poll() is None
        vehicle.terminate()
        vehicle.wait(10)
    finally:
        vehicle.kill()
    assert '"last_sequence":4' in key_file.with_suffix(".state.json").read_text()
    print(f"clean {clean_s:.2f} s, under a forger {forged_s:.2f} s ({forged_s / clean_s:.2f}x)")


def test_a_vehicle_process_killed_while_preparing_runs_the_plan_after_its_restart(tmp_path: Path) -> None:
    settings = multicast_settings()
    key_file = write_key(tmp_path)
    first = start_vehicle_process(settings, key_file)
    second = None
    try:
        time.sleep(1.5)
        with CanLink(settings) as gateway:
            sender = new_sender(plan_id=21, sequence=1)
            deliver(gateway, sender)
            assert sender.state == "delivered" and sender.result_code == ResultCode.ACCEPTED
            first.kill()  # preparing takes seconds: this is mid-preparation
            first.wait()
            second = start_vehicle_process(settings, key_file)
            watcher = StartWatcher(21, GATEWAY, VEHICLE, WatchConfig(limit_s=90.0))
            run_exchange(gateway, watcher)
            assert watcher.state == "done", watcher.reason
            heard = listen_telemetry(gateway, 0.5)
        telemetry = heard.latest(VEHICLE)
        assert telemetry is not None and telemetry.plan_id == 21 and telemetry.state in ("driving", "done")
    finally:
        first.kill()
        if second is not None:
            second.terminate()
            second.wait(10)


def command(gateway: CanLink, counter: FreshnessCounter, code: int, plan_id: int = 0) -> CommandSender:
    sender = CommandSender(counter, code, plan_id)
    run_exchange(gateway, sender)
    return sender


def test_over_a_bus_no_forged_setpoint_or_command_is_acted_on_and_a_stop_holds(tmp_path: Path) -> None:
    settings = virtual_settings()
    with vehicle_thread(settings, tmp_path / "state.json") as vehicle:
        with CanLink(settings) as gateway, CanLink(settings) as forger_link:
            counter = FreshnessCounter(KEY, GATEWAY, VEHICLE)
            assert command(gateway, counter, START_STREAM).state == "done"
            forger = FreshnessCounter(WRONG_KEY, GATEWAY, VEHICLE, last=10_000)
            for k in range(20):
                point = SETPOINTS[100 + k]
                fake = SETPOINTS[(150 + k) % len(SETPOINTS)]
                forger_link.send_all(stream_frames(fake, KEY, 50_000 + k, FORGER, VEHICLE))  # another source
                forger_link.send_all(stream_frames(fake, WRONG_KEY, forger.next(), GATEWAY, VEHICLE))  # spoofed
                gateway.send_all(stream_frames(point, KEY, counter.next(), GATEWAY, VEHICLE))
                time.sleep(0.1)
            counts = vehicle.protocol.counts
            assert counts.setpoints_acted == 20 and vehicle.watchdog.latest is not None
            assert vehicle.watchdog.latest.sample_index == 119 and vehicle.state == "streaming"
            forged_stop = CommandSender(FreshnessCounter(KEY, FORGER, VEHICLE), STOP)
            run_exchange(forger_link, forged_stop)
            assert forged_stop.result == ResultCode.WRONG_SOURCE and vehicle.state == "streaming"
            time.sleep(1.0)  # the stream has stopped: a timeout, then nothing resumes it
            assert vehicle.state == "stopped_stream_timeout"
            assert deliver(gateway, new_sender(plan_id=31, sequence=1)).state == "delivered"
            held = StartWatcher(31, GATEWAY, VEHICLE)
            run_exchange(gateway, held)
            assert held.state == "failed" and "holds a safe stop" in held.reason
            deadline = time.monotonic() + 90.0
            while 31 not in vehicle.traces and time.monotonic() < deadline:
                time.sleep(0.1)
            time.sleep(0.5)
            assert 31 in vehicle.traces and vehicle.state == "stopped_stream_timeout"  # prepared, and still held
            run = command(gateway, counter, RUN_PLAN, 31)
            assert run.state == "done" and run.result == ResultCode.STARTED and vehicle.state == "driving"


def test_the_vehicle_command_sends_authenticated_commands_to_a_vehicle_process(tmp_path: Path) -> None:
    settings = multicast_settings()
    key_file = write_key(tmp_path)
    vehicle = start_vehicle_process(settings, key_file)
    wrong = tmp_path / "wrong.key"
    wrong.write_text(WRONG_KEY.hex())
    try:
        time.sleep(1.5)
        base = [
            sys.executable,
            "-m",
            "backend.cli",
            "vehicle-command",
            "--bus",
            settings.label,
            "--vehicle-id",
            str(VEHICLE),
        ]
        env = {**os.environ, "PYTHONPATH": str(REPO)}
        stop = subprocess.run([*base, "--key-file", str(key_file), "stop"], env=env, capture_output=True, text=True)
        assert stop.returncode == 0 and "stop: ACCEPTED" in stop.stdout, stop.stderr
        forged = subprocess.run(
            [*base, "--key-file", str(wrong), "start-stream"], env=env, capture_output=True, text=True
        )
        assert forged.returncode == 1 and "not made with this vehicle's key" in forged.stderr
        with CanLink(settings) as gateway:
            heard = listen_telemetry(gateway, 0.5)
        telemetry = heard.latest(VEHICLE)
        assert telemetry is not None and telemetry.state == "stopped"
    finally:
        vehicle.terminate()
        vehicle.wait(10)
