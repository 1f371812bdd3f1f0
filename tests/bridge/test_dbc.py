"""The repository's DBC: cantools reads it, and every frame round-trips with its scaling, ranges and checks."""

from __future__ import annotations

import subprocess
import sys

import cantools
import pytest

from worksite_engine.bridge import codec
from worksite_engine.bridge.errors import FrameError, SignalRangeError
from worksite_engine.bridge.frames import CanFrame
from worksite_engine.bridge.j1939 import addresses_of, crc8_j1850, pgn_of


def test_the_dbc_loads_strictly_with_j1939_ids() -> None:
    db = cantools.database.load_file(codec.DBC_PATH, strict=True)
    names = {m.name for m in db.messages}
    assert names == {
        "PlanTransfer",
        "TpCm",
        "TpDt",
        "EtpCm",
        "EtpDt",
        "EEC1",
        "CCVS1",
        "LFE1",
        "SitePosition",
        "SiteAttitude",
        "PlanProgress",
        "AddressClaimed",
        "DM1",
        "Request",
        "Acknowledgement",
    }
    pgns = {m.name: pgn_of(m.frame_id) for m in db.messages}
    assert (pgns["AddressClaimed"], pgns["DM1"], pgns["Request"], pgns["Acknowledgement"]) == (
        60928,
        65226,
        59904,
        59392,
    )
    assert pgns["PlanTransfer"] == 0xEF00
    assert (pgns["TpCm"], pgns["TpDt"], pgns["EtpCm"], pgns["EtpDt"]) == (0xEC00, 0xEB00, 0xC800, 0xC700)
    assert (pgns["EEC1"], pgns["CCVS1"], pgns["LFE1"]) == (61444, 65265, 65266)
    assert all(0xFF00 <= pgns[n] <= 0xFFFF for n in ("SitePosition", "SiteAttitude", "PlanProgress"))
    assert all(m.is_extended_frame and m.protocol == "j1939" for m in db.messages)


def test_cantools_command_line_dumps_the_dbc() -> None:
    out = subprocess.run(
        [sys.executable, "-m", "cantools", "dump", str(codec.DBC_PATH)], capture_output=True, text=True, check=True
    ).stdout
    assert "PlanTransfer" in out and "EngineSpeed" in out


def test_crc8_is_sae_j1850() -> None:
    assert crc8_j1850(b"123456789") == 0x4B  # the published check value


@pytest.mark.parametrize(
    ("name", "signals"),
    [
        ("EEC1", {"EngineSpeed": 1712.5, "ActualEnginePercentTorque": 40}),
        ("CCVS1", {"WheelBasedVehicleSpeed": 9.75}),
        ("LFE1", {"EngineFuelRate": 23.45}),
        ("SitePosition", {"PosX": -1234.567, "PosY": 8000.001, "PosCounter": 11}),
        ("SiteAttitude", {"Heading": 3.1416, "LiftCylinder": 0.8123, "BucketAngle": -0.5, "AttitudeCounter": 2}),
        ("PlanProgress", {"ProgPlanId": 4_000_000_000, "ProgPercent": 42.4, "ProgState": 2, "ProgSampleIndex": 250}),
    ],
)
def test_telemetry_round_trips_at_the_dbc_resolution(name: str, signals: dict[str, float]) -> None:
    frame = codec.encode(name, signals, source=0x05)
    decoded = codec.decode(frame)
    assert decoded.name == name and decoded.source == 0x05 and decoded.destination == 0xFF
    for key, value in signals.items():
        scale = codec.database().get_message_by_name(name).get_signal_by_name(key).scale
        assert decoded.signals[key] == pytest.approx(value, abs=scale / 2 + 1e-9)


def test_destination_specific_frames_carry_both_addresses() -> None:
    frame = codec.encode(
        codec.PLAN_TRANSFER, {"Function": codec.RESULT, "ResSessionTag": 3, "ResCode": 0, "ResPlanId": 9}, 0x05, 0x80
    )
    assert addresses_of(frame.arbitration_id) == (0x05, 0x80)
    assert codec.decode(frame).signals["ResPlanId"] == 9


def test_values_outside_a_signal_range_are_refused_with_the_signal_named() -> None:
    with pytest.raises(SignalRangeError, match="PoseX"):
        codec.encode(
            codec.PLAN_TRANSFER,
            {"Function": codec.SETPOINT_POSE, "PoseX": 9000.0, "PoseY": 0, "PoseCounter": 0},
            0x80,
            5,
        )
    with pytest.raises(SignalRangeError, match="EngineSpeed"):
        codec.encode("EEC1", {"EngineSpeed": -1.0, "ActualEnginePercentTorque": 0}, 5)


def test_altered_frames_fail_their_crc_or_checksum() -> None:
    result = codec.encode(
        codec.PLAN_TRANSFER, {"Function": codec.RESULT, "ResSessionTag": 3, "ResCode": 0, "ResPlanId": 9}, 5, 0x80
    )
    pose = codec.encode(
        codec.PLAN_TRANSFER, {"Function": codec.SETPOINT_POSE, "PoseX": 1.0, "PoseY": 2.0, "PoseCounter": 4}, 0x80, 5
    )
    for frame in (result, pose):
        altered = bytearray(frame.data)
        altered[3] ^= 0x10
        with pytest.raises(FrameError):
            codec.decode(CanFrame(frame.arbitration_id, bytes(altered)))
    # The same result sent to another node is not accepted either.
    with pytest.raises(FrameError):
        codec.decode(CanFrame(result.arbitration_id & ~0xFF00 | 0x8100, result.data))


def test_frames_that_are_not_ours_are_refused() -> None:
    with pytest.raises(FrameError, match="not in the bridge's DBC"):
        codec.decode(CanFrame(0x18FEEE05, bytes(8)))  # ET1 (engine temperature): not ours (DM1 is, since issue 26)
