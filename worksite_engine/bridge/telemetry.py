"""Telemetry from a vehicle at 10 Hz: standard J1939 where a PGN exists (EEC1, CCVS1, LFE1), PropB for the rest."""

from __future__ import annotations

import math

from api_schemas.can_bridge import TelemetryValues
from worksite_engine.bridge import codec
from worksite_engine.bridge.codec import Decoded
from worksite_engine.bridge.frames import CanFrame
from worksite_engine.units import rad_s_to_rpm, rpm_to_rad_s

TELEMETRY_RATE_HZ = 10  # issue 17
KM_H_PER_M_S = 3.6
# In the order of a burst: PlanProgress last, so a listener that stores at it has the burst's position and plan.
TELEMETRY_MESSAGES = ("EEC1", "CCVS1", "LFE1", "SitePosition", "SiteAttitude", "PlanProgress")
# ProgState values (the DBC's value table).
STATES = ("idle", "receiving", "driving", "done", "stopped_stream_timeout", "streaming", "stopped", "preparing")


Telemetry = TelemetryValues


def telemetry_frames(t: Telemetry, source: int, counter: int) -> list[CanFrame]:
    counter &= 0x0F
    values: list[tuple[str, dict[str, float]]] = [
        ("EEC1", {"EngineSpeed": rad_s_to_rpm(t.engine_speed_rad_s), "ActualEnginePercentTorque": 0}),
        ("CCVS1", {"WheelBasedVehicleSpeed": abs(t.speed_m_s) * KM_H_PER_M_S}),
        ("LFE1", {"EngineFuelRate": t.fuel_rate_l_h}),
        ("SitePosition", {"PosX": t.x_m, "PosY": t.y_m, "PosCounter": counter}),
        (
            "SiteAttitude",
            {
                "Heading": min(t.heading_rad % (2 * math.pi), 6.2832),
                "LiftCylinder": t.lift_cylinder_m,
                "BucketAngle": t.bucket_angle_rad,
                "AttitudeCounter": counter,
            },
        ),
        (
            "PlanProgress",
            {
                "ProgPlanId": t.plan_id,
                "ProgPercent": t.progress_percent,
                "ProgState": STATES.index(t.state),
                "ProgSampleIndex": t.sample_index,
            },
        ),
    ]
    return [codec.encode(name, signals, source) for name, signals in values]


class TelemetryAssembler:
    """The latest telemetry of each vehicle address, from whichever frames have arrived."""

    def __init__(self) -> None:
        self._values: dict[int, dict[str, float | int | str]] = {}
        self.updated_s: dict[int, float] = {}

    def on_decoded(self, decoded: Decoded) -> bool:
        if decoded.name not in TELEMETRY_MESSAGES:
            return False
        s = decoded.signals
        values = self._values.setdefault(decoded.source, {})
        if decoded.name == "EEC1":
            values["engine_speed_rad_s"] = rpm_to_rad_s(s["EngineSpeed"])
        elif decoded.name == "CCVS1":
            values["speed_m_s"] = s["WheelBasedVehicleSpeed"] / KM_H_PER_M_S
        elif decoded.name == "LFE1":
            values["fuel_rate_l_h"] = s["EngineFuelRate"]
        elif decoded.name == "SitePosition":
            values.update(x_m=s["PosX"], y_m=s["PosY"])
        elif decoded.name == "SiteAttitude":
            values.update(
                heading_rad=s["Heading"], lift_cylinder_m=s["LiftCylinder"], bucket_angle_rad=s["BucketAngle"]
            )
        else:
            state = int(s["ProgState"])
            values.update(
                plan_id=int(s["ProgPlanId"]),
                progress_percent=s["ProgPercent"],
                state=STATES[state] if state < len(STATES) else "idle",
                sample_index=int(s["ProgSampleIndex"]),
            )
        self.updated_s[decoded.source] = decoded.timestamp_s
        return True

    def latest(self, source: int) -> Telemetry | None:
        """The vehicle's telemetry once every field has been heard at least once."""
        values = self._values.get(source, {})
        if any(name not in values for name in TelemetryValues.model_fields):
            return None
        return TelemetryValues.model_validate(values)
