"""A plan's setpoints: the optimizer's trajectory resampled at the vehicle's rate and quantized by the DBC.

A setpoint is three PlanTransfer frames (pose, attitude, drive). The same frames are streamed live
(:mod:`~worksite_engine.bridge.streaming`) and, concatenated, are a transferred plan's payload, so
the vehicle decodes both through one path and the DBC's scaling is the only quantization.

On the wire a setpoint's position is metres from the plan's site origin, which the manifest states
(:mod:`~worksite_engine.bridge.site_origin`); a :class:`Setpoint` holds whichever the caller gives it.
"""

from __future__ import annotations

import math
import struct
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from worksite_engine.bridge import codec
from worksite_engine.bridge.errors import FrameError, SignalRangeError
from worksite_engine.bridge.frames import CanFrame

# The vehicle's setpoint rate unless its settings say otherwise (issue 17).
DEFAULT_RATE_HZ = 10
# The optimizer's trajectory columns a setpoint carries, in the units of their names.
SETPOINT_COLUMNS = (
    "x_m",
    "y_m",
    "heading_rad",
    "lift_cylinder_m",
    "bucket_angle_rad",
    "engine_speed_rad_s",
    "speed_m_s",
)
FRAMES_PER_SETPOINT = 3
# Payload header: format version, rate (Hz), setpoint count, reserved.
_HEADER = struct.Struct("<BBHI")
PAYLOAD_VERSION = 2  # 2: poses relative to the manifest's site origin
# Version 1 carried site coordinates: the same as version 2 with the origin at (0, 0), which its manifests state.
READ_VERSIONS = (1, PAYLOAD_VERSION)


@dataclass(frozen=True)
class Setpoint:
    sample_index: int
    x_m: float
    y_m: float
    heading_rad: float  # wrapped to [0, 2 pi) on the wire
    lift_cylinder_m: float
    bucket_angle_rad: float
    engine_speed_rad_s: float
    speed_m_s: float


def resample(
    trajectory: Mapping[str, Sequence[float] | Sequence[str]], rate_hz: int = DEFAULT_RATE_HZ
) -> list[Setpoint]:
    """Setpoints every ``1 / rate_hz`` s from t = 0 to the trajectory's end, linearly interpolated."""
    if not 1 <= rate_hz <= 100:
        raise SignalRangeError(f"a setpoint rate of {rate_hz} Hz is outside 1-100 Hz")
    missing = [name for name in ("t_s", *SETPOINT_COLUMNS) if name not in trajectory]
    if missing:
        raise SignalRangeError(
            f"the trajectory has no {', '.join(missing)} column(s) to send; a vehicle needs every setpoint "
            "(a transport-only solution carries no bucket angle: send a loading-cycle job)"
        )
    t_s = np.asarray(trajectory["t_s"], dtype=float)
    count = int(math.floor(t_s[-1] * rate_hz + 1e-9)) + 1
    grid_s = np.arange(count) / rate_hz
    columns = {name: np.interp(grid_s, t_s, np.asarray(trajectory[name], dtype=float)) for name in SETPOINT_COLUMNS}
    return [Setpoint(k, *(float(columns[name][k]) for name in SETPOINT_COLUMNS)) for k in range(count)]


def setpoint_frames(setpoint: Setpoint, source: int, destination: int) -> list[CanFrame]:
    """The setpoint's three frames; the rolling counter is the sample index modulo 16."""
    counter = setpoint.sample_index & 0x0F
    heading = setpoint.heading_rad % (2.0 * math.pi)
    signals: list[dict[str, float]] = [
        {"Function": codec.SETPOINT_POSE, "PoseX": setpoint.x_m, "PoseY": setpoint.y_m, "PoseCounter": counter},
        {
            "Function": codec.SETPOINT_ATTITUDE,
            "AttHeading": min(heading, 6.2832),
            "AttLiftCylinder": setpoint.lift_cylinder_m,
            "AttBucketAngle": setpoint.bucket_angle_rad,
            "AttCounter": counter,
        },
        {
            "Function": codec.SETPOINT_DRIVE,
            "DrvEngineSpeed": setpoint.engine_speed_rad_s,
            "DrvSpeed": setpoint.speed_m_s,
            "DrvSampleIndex": setpoint.sample_index,
            "DrvCounter": counter,
        },
    ]
    return [codec.encode(codec.PLAN_TRANSFER, values, source, destination) for values in signals]


def setpoint_from_signals(
    pose: Mapping[str, float], attitude: Mapping[str, float], drive: Mapping[str, float]
) -> Setpoint:
    return Setpoint(
        int(drive["DrvSampleIndex"]),
        pose["PoseX"],
        pose["PoseY"],
        attitude["AttHeading"],
        attitude["AttLiftCylinder"],
        attitude["AttBucketAngle"],
        drive["DrvEngineSpeed"],
        drive["DrvSpeed"],
    )


def encode_payload(setpoints: Sequence[Setpoint], rate_hz: int, source: int, destination: int) -> bytes:
    """A plan's payload: a header, then each setpoint's three frames' data bytes."""
    body = b"".join(frame.data for sp in setpoints for frame in setpoint_frames(sp, source, destination))
    return _HEADER.pack(PAYLOAD_VERSION, rate_hz, len(setpoints), 0) + body


def decode_payload(payload: bytes, source: int, destination: int) -> tuple[int, list[Setpoint]]:
    """(rate in Hz, setpoints) of a payload; :class:`FrameError` if any frame in it fails its checksum."""
    if len(payload) < _HEADER.size:
        raise FrameError("the plan payload is shorter than its header")
    version, rate_hz, count, _ = _HEADER.unpack_from(payload)
    if version not in READ_VERSIONS or rate_hz == 0:
        raise FrameError(f"plan payload version {version} at {rate_hz} Hz is not one this vehicle reads")
    end = _HEADER.size + count * FRAMES_PER_SETPOINT * 8
    if len(payload) < end:
        raise FrameError(f"the plan payload holds fewer than its {count} setpoints")
    arbitration_id = codec.encode(
        codec.PLAN_TRANSFER, {"Function": codec.COMMAND, "CmdCode": 0, "CmdPlanId": 0}, source, destination
    ).arbitration_id
    setpoints = []
    for k in range(count):
        offset = _HEADER.size + k * FRAMES_PER_SETPOINT * 8
        parts = [
            codec.decode(CanFrame(arbitration_id, payload[offset + 8 * j : offset + 8 * j + 8])).signals
            for j in range(FRAMES_PER_SETPOINT)
        ]
        setpoints.append(setpoint_from_signals(*parts))
    return rate_hz, setpoints


def reconstruct(setpoints: Sequence[Setpoint], rate_hz: int, t_s: Sequence[float]) -> dict[str, np.ndarray]:
    """The vehicle's reading of its setpoints at times ``t_s``: linear between samples, heading unwrapped."""
    grid_s = np.array([sp.sample_index for sp in setpoints], dtype=float) / rate_hz
    times = np.clip(np.asarray(t_s, dtype=float), grid_s[0], grid_s[-1])
    out: dict[str, np.ndarray] = {}
    for name in SETPOINT_COLUMNS:
        values = np.array([getattr(sp, name) for sp in setpoints], dtype=float)
        if name == "heading_rad":
            values = np.unwrap(values)
        out[name] = np.interp(times, grid_s, values)
    return out
