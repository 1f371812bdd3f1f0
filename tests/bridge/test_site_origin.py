"""Plans relative to a site origin (issue 24): a UTM site's cycle crosses a real python-can virtual bus.

The same cycle at (0, 0) and on the West Bijou survey's UTM site (origin at its south-west corner, stated
in the manifest) decodes on the vehicle to the same site poses, shifted, within 1 mm; the vehicle's
relative telemetry turned back with the origin puts it on the plan; what the DBC cannot carry is refused
with a sentence naming the field, the value and the range.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import pytest

from tests.bridge.bus_helpers import listen_telemetry, vehicle_thread, virtual_settings
from tests.bridge.transfer_harness import GATEWAY, KEY, VEHICLE, new_sender, reference_trajectory
from tests.shifted_scene import GULLY_CORNER_M, MILLIMETRE_M, SHIFT_M
from worksite_engine import api
from worksite_engine.bridge import codec
from worksite_engine.bridge.bus.delivery import deliver
from worksite_engine.bridge.bus.link import CanLink
from worksite_engine.bridge.bus.vehicle_process import VehicleNode
from worksite_engine.bridge.errors import SignalRangeError
from worksite_engine.bridge.manifest import ManifestAssembler, build_manifest, manifest_frames, verify
from worksite_engine.bridge.setpoints import Setpoint, resample
from worksite_engine.bridge.site_origin import SiteOrigin
from worksite_engine.bridge.telemetry import TELEMETRY_MESSAGES, Telemetry, telemetry_frames


def _shifted_trajectory() -> dict[str, list[float]]:
    trajectory = dict(reference_trajectory())
    trajectory["x_m"] = [x + SHIFT_M[0] for x in trajectory["x_m"]]
    trajectory["y_m"] = [y + SHIFT_M[1] for y in trajectory["y_m"]]
    return trajectory


def _xy(setpoints: list[Setpoint]) -> np.ndarray:
    return np.array([(sp.x_m, sp.y_m) for sp in setpoints])


def _deliver(
    tmp_path: Path, trajectory: dict[str, list[float]], origin_m: tuple[int, int], plan_id: int
) -> tuple[VehicleNode, Telemetry | None]:
    """Send ``trajectory`` from ``origin_m`` over a virtual bus; the vehicle, once driving, and its telemetry."""
    settings = virtual_settings()
    payload = api.vehicle_plan_payload(trajectory, GATEWAY, VEHICLE, 10, origin_m)
    with vehicle_thread(settings, tmp_path / f"state-{plan_id}.json") as vehicle:
        with CanLink(settings) as gateway:
            sender = deliver(gateway, new_sender(plan_id=plan_id, payload=payload, origin_m=origin_m))
            assert sender.state == "delivered", sender.reason
            deadline = time.monotonic() + 20.0
            while vehicle.state not in ("driving", "done") and time.monotonic() < deadline:
                gateway.recv(0.01)
            heard = listen_telemetry(gateway, 0.5)
    assert vehicle.state in ("driving", "done"), vehicle.drive_error
    return vehicle, heard.latest(VEHICLE)


def test_the_same_cycle_at_the_origin_and_on_a_utm_site_decodes_to_the_same_site_poses(tmp_path: Path) -> None:
    here, _ = _deliver(tmp_path, reference_trajectory(), (0, 0), plan_id=21)
    there, telemetry = _deliver(tmp_path, _shifted_trajectory(), GULLY_CORNER_M, plan_id=22)
    assert (there.origin.x_m, there.origin.y_m) == GULLY_CORNER_M  # read off the manifest's frames
    site_here, site_there = _xy(here.site_setpoints()), _xy(there.site_setpoints())
    assert site_here.shape == site_there.shape
    assert np.max(np.abs(site_there - np.array(SHIFT_M) - site_here)) <= MILLIMETRE_M
    # And each is the plan the gateway meant, within the DBC's 1 mm quantization.
    meant = _xy(resample(_shifted_trajectory(), 10))
    assert np.max(np.abs(site_there - meant)) <= 0.5 * MILLIMETRE_M + 1e-9
    # The wire carries metres from the origin: small numbers, whatever the CRS.
    relative = _xy(there.plan[2]) if there.plan is not None else np.zeros((0, 2))
    assert np.max(np.abs(relative)) < 200.0
    # Telemetry is relative too; the origin turns it back onto the plan (the tracking error is ~1 m).
    assert telemetry is not None and telemetry.plan_id == 22
    x_m, y_m = SiteOrigin(*GULLY_CORNER_M).site_xy(telemetry.x_m, telemetry.y_m)
    assert np.min(np.hypot(meant[:, 0] - x_m, meant[:, 1] - y_m)) < 2.0


def test_the_manifest_states_the_origin_under_its_mac() -> None:
    manifest, body = build_manifest(5, 1, b"plan bytes", KEY, GULLY_CORNER_M)
    assembler = ManifestAssembler()
    heard = None
    for frame in reversed(manifest_frames(manifest, GATEWAY, VEHICLE)):  # in any order
        decoded = codec.decode(frame)
        heard = assembler.add(int(decoded.function or 0), decoded.signals)
    assert heard == manifest and (heard.origin_x_m, heard.origin_y_m) == GULLY_CORNER_M
    assert verify(manifest, body, KEY) is None
    moved = type(manifest)(**{**manifest.__dict__, "origin_y_m": GULLY_CORNER_M[1] + 1})
    assert verify(moved, body, KEY) == "mac"  # an altered origin is an altered plan


def test_a_utm_cycle_sent_from_origin_zero_is_refused_naming_the_field_value_and_range() -> None:
    with pytest.raises(SignalRangeError) as refused:
        api.vehicle_plan_payload(_shifted_trajectory(), GATEWAY, VEHICLE, 10, (0, 0))
    sentence = str(refused.value)
    assert "trajectory's x_m is 559,754.000 m at t = 0.0 s" in sentence
    assert "-8,388.608 to 8,388.607 m" in sentence and "PoseX" in sentence and "origin x = 0 m" in sentence
    far = dict(reference_trajectory())
    far["speed_m_s"] = [40.0 for _ in far["speed_m_s"]]
    with pytest.raises(SignalRangeError, match=r"speed_m_s is 40 m/s at t = 0.0 s.*-32.77 to 32.77 m/s.*DrvSpeed"):
        api.vehicle_plan_payload(far, GATEWAY, VEHICLE, 10, (0, 0))
    # The codec's own refusal is a sentence too, not cantools' message.
    with pytest.raises(
        SignalRangeError, match=r"signal PoseX cannot carry 9,000 m: its range is -8,388.608 to 8,388.607 m"
    ):
        codec.encode(
            codec.PLAN_TRANSFER,
            {"Function": codec.SETPOINT_POSE, "PoseX": 9000.0, "PoseY": 0.0, "PoseCounter": 0},
            GATEWAY,
            VEHICLE,
        )


def test_the_origin_is_the_terrain_corner_floored() -> None:
    assert api.plan_site_origin(559_705.0, 4_380_220.0) == GULLY_CORNER_M
    assert api.plan_site_origin(-35.5, -110.0) == (-36, -110)
    assert api.plan_site_origin(None, None) == (0, 0)
    with pytest.raises(SignalRangeError, match="M5OriginX"):
        api.plan_site_origin(3e9, 0.0)


def test_a_telemetry_burst_ends_with_plan_progress() -> None:
    # The gateway stores telemetry at PlanProgress, so the position it turns back is that burst's, under its plan.
    telemetry = Telemetry(
        x_m=1.0, y_m=2.0, heading_rad=0.0, lift_cylinder_m=1.0, bucket_angle_rad=0.0, engine_speed_rad_s=80.0,
        speed_m_s=0.0, fuel_rate_l_h=1.0, plan_id=3, progress_percent=0.0, state="idle", sample_index=0,
    )  # fmt: skip
    names = [codec.decode(frame).name for frame in telemetry_frames(telemetry, VEHICLE, 0)]
    assert tuple(names) == TELEMETRY_MESSAGES and names[-1] == "PlanProgress"
