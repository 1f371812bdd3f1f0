"""A plan's site origin: the point its CAN poses are metres from, so a plan fits the DBC on a site of any CRS.

Site coordinates on a projected CRS are in the millions (a UTM northing of 4,380,330 m), and the DBC's
pose signals carry +-8,388.607 m at 1 mm. So a plan goes out relative to an origin in whole metres that
its manifest states (M5OriginX, M6OriginY, under the MAC): the south-west corner of the site's terrain,
floored, or (0, 0) on a site without terrain (docs/can-bridge.md, "Site origin"). The vehicle adds the
origin back to each setpoint; its position telemetry is relative to the same origin, and the gateway
adds it back before it stores the telemetry. Whole metres keep the addition exact in float64.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace

from worksite_engine.bridge import codec
from worksite_engine.bridge.errors import SignalRangeError
from worksite_engine.bridge.setpoints import Setpoint

# The trajectory column each checked setpoint signal carries (heading is wrapped into its range on the wire).
COLUMN_SIGNALS = {
    "x_m": "PoseX",
    "y_m": "PoseY",
    "lift_cylinder_m": "AttLiftCylinder",
    "bucket_angle_rad": "AttBucketAngle",
    "engine_speed_rad_s": "DrvEngineSpeed",
    "speed_m_s": "DrvSpeed",
}
_ORIGIN_LIMIT_M = 2**31 - 1  # M5OriginX / M6OriginY: signed 32-bit whole metres


@dataclass(frozen=True)
class SiteOrigin:
    """Site coordinates (m) of the point a plan's CAN poses are measured from, in whole metres."""

    x_m: int = 0
    y_m: int = 0

    @staticmethod
    def of_corner(min_x_m: float, min_y_m: float) -> SiteOrigin:
        """The origin at a terrain's south-west corner, floored to whole metres."""
        x_m, y_m = math.floor(min_x_m), math.floor(min_y_m)
        if max(abs(x_m), abs(y_m)) > _ORIGIN_LIMIT_M:
            raise SignalRangeError(
                f"the site's terrain starts at ({min_x_m:,.0f}, {min_y_m:,.0f}) m, beyond the +-{_ORIGIN_LIMIT_M:,} m "
                "a plan's site origin can state on CAN (M5OriginX, M6OriginY)"
            )
        return SiteOrigin(x_m, y_m)

    @property
    def as_tuple(self) -> tuple[int, int]:
        return (self.x_m, self.y_m)

    def relative(self, setpoint: Setpoint) -> Setpoint:
        """The setpoint as it goes on the wire: metres from this origin."""
        return replace(setpoint, x_m=setpoint.x_m - self.x_m, y_m=setpoint.y_m - self.y_m)

    def site(self, setpoint: Setpoint) -> Setpoint:
        """A setpoint off the wire back in site coordinates."""
        return replace(setpoint, x_m=setpoint.x_m + self.x_m, y_m=setpoint.y_m + self.y_m)

    def site_xy(self, x_m: float, y_m: float) -> tuple[float, float]:
        """A relative position (telemetry's PosX, PosY) in site coordinates."""
        return x_m + self.x_m, y_m + self.y_m


def check_plan_fits(setpoints: Sequence[Setpoint], origin: SiteOrigin, rate_hz: int) -> None:
    """Refuse, with a sentence naming the trajectory's field, its value and the range, what the DBC cannot carry.

    ``setpoints`` are in site coordinates; positions are checked as metres from ``origin``.
    """
    _, most, _ = codec.signal_range(codec.PLAN_TRANSFER, "DrvSampleIndex")
    if len(setpoints) - 1 > most:
        raise SignalRangeError(
            f"the trajectory gives {len(setpoints):,} setpoints at {rate_hz} Hz; a plan sent over CAN carries at "
            f"most {int(most) + 1:,} (worksite.dbc's DrvSampleIndex): send a shorter plan or a lower rate"
        )
    offsets = {"x_m": origin.x_m, "y_m": origin.y_m}
    for column, signal in COLUMN_SIGNALS.items():
        low, high, unit = codec.signal_range(codec.PLAN_TRANSFER, signal)
        for setpoint in setpoints:
            value = float(getattr(setpoint, column))
            wire = value - offsets.get(column, 0)
            if low <= wire <= high:
                continue
            at = f"at t = {setpoint.sample_index / rate_hz:.1f} s"
            if column in offsets:
                axis = "x" if column == "x_m" else "y"
                raise SignalRangeError(
                    f"the trajectory's {column} is {value:,.3f} {unit} {at}, {wire:,.3f} {unit} from the plan's site "
                    f"origin {axis} = {offsets[column]:,} {unit}; a plan sent over CAN carries {column} from "
                    f"{low:,.3f} to {high:,.3f} {unit} of its origin (worksite.dbc's {signal}). The origin is the "
                    "south-west corner of the site's terrain ((0, 0) without one): upload the site's terrain, "
                    "or plan the cycle on it"
                )
            raise SignalRangeError(
                f"the trajectory's {column} is {value:,.4g} {unit} {at}; a plan sent over CAN carries {column} from "
                f"{low:,.4g} to {high:,.4g} {unit} (worksite.dbc's {signal})"
            )
