"""Real frames on python-can buses: plans delivered, telemetry heard, logs cantools reads, streams that stop safely."""

from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from tests.bridge.bus_helpers import (
    listen_telemetry,
    multicast_settings,
    start_vehicle_process,
    vehicle_thread,
    virtual_settings,
    wait_until_up,
    write_key,
)
from tests.bridge.transfer_harness import GATEWAY, KEY, VEHICLE, new_sender, reference_trajectory
from worksite_engine.bridge import codec
from worksite_engine.bridge.bus.delivery import deliver
from worksite_engine.bridge.bus.exchange import run_exchange
from worksite_engine.bridge.bus.link import CanLink, frame_bits_worst_case
from worksite_engine.bridge.bus.settings import parse_bus
from worksite_engine.bridge.command_sender import START_STREAM, CommandSender, FreshnessCounter
from worksite_engine.bridge.errors import BusSettingsError
from worksite_engine.bridge.faults import FaultSettings
from worksite_engine.bridge.setpoints import resample
from worksite_engine.bridge.streaming import stream_frames


def test_frame_lengths_match_the_issue() -> None:
    assert frame_bits_worst_case(8) == 160 and 67 + 64 == 131


def test_bad_bus_settings_are_refused_with_a_sentence() -> None:
    with pytest.raises(BusSettingsError, match="interface:channel"):
        parse_bus("virtual")
    with pytest.raises(BusSettingsError, match="not known to python-can"):
        parse_bus("nosuchcard:0")
    with pytest.raises(BusSettingsError, match="bitrate"):
        parse_bus("virtual:x", 5_000_000)


@pytest.mark.parametrize(
    "faults",
    [None, FaultSettings(loss=0.05, burst_loss=0.03, duplicate=0.03, reorder=0.03, corrupt=0.02, seed=5)],
    ids=["clean", "faulty"],
)
def test_a_plan_crosses_a_virtual_bus_and_telemetry_comes_back(tmp_path: Path, faults: FaultSettings | None) -> None:
    settings = virtual_settings()
    with vehicle_thread(settings, tmp_path / "state.json", faults=faults) as vehicle:
        with CanLink(settings, faults=faults) as gateway:
            sender = deliver(gateway, new_sender(plan_id=11, sequence=1))
            assert sender.state == "delivered", sender.reason
            heard = listen_telemetry(gateway, 0.5)
    assert vehicle.plan is not None and vehicle.plan[0].plan_id == 11
    telemetry = heard.latest(VEHICLE)
    assert telemetry is not None and telemetry.plan_id == 11 and telemetry.state in ("preparing", "driving")
    # The vehicle drives the plan from its start: it is where the plan is.
    assert abs(telemetry.x_m - reference_trajectory()["x_m"][0]) < 1.0
    assert (tmp_path / "state.json").exists()


def test_a_captured_log_decodes_with_cantools(tmp_path: Path) -> None:
    settings = virtual_settings()
    log = tmp_path / "gateway.log"
    with vehicle_thread(settings, tmp_path / "state.json"):
        with CanLink(settings, log_path=log) as gateway:
            assert deliver(gateway, new_sender()).state == "delivered"
            listen_telemetry(gateway, 0.3)
    site_dbc = tmp_path / "site.dbc"
    site_dbc.write_text(codec.site_dbc([VEHICLE], GATEWAY))
    decoded = subprocess.run(
        [sys.executable, "-m", "cantools", "decode", str(site_dbc)],
        stdin=log.open(),
        capture_output=True,
        text=True,
        check=True,
    ).stdout
    for expected in (
        "PlanTransfer_80_85(",
        "Function: Manifest1",
        "PlanTransfer_85_80(",
        "EtpCm_80_85(",
        "EtpControl: RTS",
        "EtpCm_85_80(",
        "EtpControl: CTS",
        "EtpControl: EOMA",
        "EtpDt_80_85(",
        "PlanTransfer_85_80(",
        "Function: Result",
        "EEC1_85_FF(",
        "EngineSpeed:",
        "SitePosition_85_FF(",
        "PosX:",
    ):
        assert expected in decoded
    assert "Unknown frame" not in decoded


def test_a_stopped_stream_stops_the_machine(tmp_path: Path) -> None:
    settings = virtual_settings()
    setpoints = resample(reference_trajectory(), 10)[100:110]  # mid-cycle: the machine is moving
    with vehicle_thread(settings, tmp_path / "state.json", stream_timeout_s=0.3) as vehicle:
        with CanLink(settings) as gateway:
            counter = FreshnessCounter(KEY, GATEWAY, VEHICLE)
            start = CommandSender(counter, START_STREAM)
            run_exchange(gateway, start)
            assert start.state == "done", start.reason
            for setpoint in setpoints:
                gateway.send_all(stream_frames(setpoint, KEY, counter.next(), GATEWAY, VEHICLE))
                time.sleep(0.1)
            assert vehicle.state == "streaming" and vehicle.watchdog.status.setpoints == len(setpoints)
            stopped_at = time.monotonic()
            while vehicle.state != "stopped_stream_timeout" and time.monotonic() - stopped_at < 2.0:
                time.sleep(0.01)
            waited_s = time.monotonic() - stopped_at
            heard = listen_telemetry(gateway, 0.3)
    assert vehicle.state == "stopped_stream_timeout" and waited_s < 0.3 + 0.15
    telemetry = heard.latest(VEHICLE)
    assert telemetry is not None and telemetry.speed_m_s == 0.0 and telemetry.state == "stopped_stream_timeout"
    assert abs(telemetry.x_m - setpoints[-1].x_m) < 0.01


def test_a_vehicle_process_killed_mid_transfer_gets_the_plan_after_restart(tmp_path: Path) -> None:
    settings = multicast_settings()
    key_file = write_key(tmp_path)
    first = start_vehicle_process(settings, key_file)
    second = None
    try:
        wait_until_up(first)
        with CanLink(settings) as gateway:
            sender = new_sender(plan_id=21, sequence=3)
            gateway.send_all(sender.start(time.monotonic()))
            killed = False
            while not sender.done:
                frame = gateway.recv(0.001)
                now = time.monotonic()
                if frame is not None:
                    gateway.send_all(sender.on_frame(frame, now))
                gateway.send_all(sender.on_tick(now))
                if not killed and sender.acked_chunks > 300:
                    first.kill()
                    first.wait()
                    killed = True
                    second = start_vehicle_process(settings, key_file)
            assert killed and sender.state == "delivered", sender.reason
            heard = listen_telemetry(gateway, 0.5)
    finally:
        first.kill()
        if second is not None:  # also when the test fails: a vehicle left running would answer later tests
            second.terminate()
            second.wait(5)
    telemetry = heard.latest(VEHICLE)
    assert telemetry is not None and telemetry.plan_id == 21
    # The state file survived: the same plan id again is a replay.
    assert '"last_sequence":3' in key_file.with_suffix(".state.json").read_text()


def test_the_vehicle_command_refuses_a_bad_key_file(tmp_path: Path) -> None:
    bad = tmp_path / "short.key"
    bad.write_text("abcd\n")
    process = start_vehicle_process(virtual_settings(), bad)
    _, err = process.communicate(timeout=30)
    assert process.returncode == 2 and "use at least 16" in err and "Traceback" not in err


def test_a_forged_and_a_replayed_plan_are_refused_over_a_bus(tmp_path: Path) -> None:
    settings = virtual_settings()
    with vehicle_thread(settings, tmp_path / "state.json") as vehicle:
        with CanLink(settings) as gateway:
            forged = deliver(gateway, new_sender(plan_id=31, sequence=1, key=b"someone else's key, 32 bytes...."))
            assert deliver(gateway, new_sender(plan_id=32, sequence=2)).state == "delivered"
            replayed = deliver(gateway, new_sender(plan_id=32, sequence=3))
    assert forged.state == "failed" and "not made with this vehicle's key" in forged.reason
    assert replayed.state == "failed" and "replay" in replayed.reason
    assert vehicle.plan is not None and vehicle.plan[0].plan_id == 32


def test_the_vehicle_drives_the_plan_on_the_reduced_order_model(tmp_path: Path) -> None:
    settings = virtual_settings()
    with vehicle_thread(settings, tmp_path / "state.json") as vehicle:
        with CanLink(settings) as gateway:
            assert deliver(gateway, new_sender(plan_id=41, sequence=1)).state == "delivered"
            deadline = time.monotonic() + 90.0
            while vehicle.state == "preparing" and time.monotonic() < deadline:
                time.sleep(0.1)
            assert vehicle.state == "driving", vehicle.drive_error
            time.sleep(3.0)
            heard = listen_telemetry(gateway, 0.5)
    telemetry = heard.latest(VEHICLE)
    assert telemetry is not None and telemetry.state == "driving" and telemetry.progress_percent > 5.0
    # The simulated machine: it burns fuel, its engine runs above low idle, and it is near the plan.
    assert telemetry.fuel_rate_l_h > 1.0 and telemetry.engine_speed_rad_s > vehicle.low_idle_rad_s - 5.0
    trajectory = reference_trajectory()
    planned_x = np.interp(telemetry.sample_index / 10, trajectory["t_s"], trajectory["x_m"])
    assert abs(telemetry.x_m - planned_x) < 1.5
