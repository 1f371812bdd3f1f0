"""Setpoints from a real optimizer trajectory: quantized by the DBC at 10 Hz and reconstructed by the vehicle."""

from __future__ import annotations

import numpy as np
import pytest

from tests.bridge.transfer_harness import GATEWAY, VEHICLE, reference_trajectory
from worksite_engine.bridge.errors import FrameError, SignalRangeError
from worksite_engine.bridge.setpoints import SETPOINT_COLUMNS, decode_payload, encode_payload, reconstruct, resample

# The reconstruction limits.
LIMITS = {
    "x_m": 0.01,
    "y_m": 0.01,
    "lift_cylinder_m": 0.01,
    "heading_rad": 0.01,
    "bucket_angle_rad": 0.01,
    "engine_speed_rad_s": 1.0,
    "speed_m_s": 0.01,
}


def _plan_at(t_s: np.ndarray) -> dict[str, np.ndarray]:
    trajectory = reference_trajectory()
    out = {}
    for name in SETPOINT_COLUMNS:
        values = np.asarray(trajectory[name], dtype=float)
        out[name] = np.interp(t_s, trajectory["t_s"], np.unwrap(values) if name == "heading_rad" else values)
    return out


@pytest.mark.parametrize("rate_hz", [10, 20])
def test_the_vehicle_reconstructs_the_plan_within_the_limits(rate_hz: int) -> None:
    trajectory = reference_trajectory()
    payload = encode_payload(resample(trajectory, rate_hz), rate_hz, GATEWAY, VEHICLE)
    got_rate, setpoints = decode_payload(payload, GATEWAY, VEHICLE)
    assert got_rate == rate_hz and len(setpoints) == int(trajectory["t_s"][-1] * rate_hz) + 1
    t_s = np.arange(len(setpoints)) / rate_hz
    got, want = reconstruct(setpoints, rate_hz, t_s), _plan_at(t_s)
    for name, limit in LIMITS.items():
        assert np.max(np.abs(got[name] - want[name])) <= limit, name
    # Between samples the vehicle interpolates; midway errors are the 10 Hz sampling's, reported in docs.
    mid = reconstruct(setpoints, rate_hz, t_s[:-1] + 0.5 / rate_hz)
    assert np.max(np.abs(mid["x_m"] - _plan_at(t_s[:-1] + 0.5 / rate_hz)["x_m"])) < 0.05


def test_a_trajectory_beyond_the_dbc_range_is_refused() -> None:
    trajectory = dict(reference_trajectory())
    trajectory["x_m"] = [x + 9000.0 for x in trajectory["x_m"]]
    with pytest.raises(SignalRangeError, match="PoseX"):
        encode_payload(resample(trajectory, 10), 10, GATEWAY, VEHICLE)


def test_a_damaged_payload_frame_is_detected() -> None:
    payload = bytearray(encode_payload(resample(reference_trajectory(), 10), 10, GATEWAY, VEHICLE))
    payload[40] ^= 0x04
    with pytest.raises(FrameError):
        decode_payload(bytes(payload), GATEWAY, VEHICLE)
