"""The baseline cycle's scene and the operator's rules (report sec. 4.1, 4.2.1-4.2.2).

The report fixes the pile at (0, 0), the truck at (14, -4), a 1500 kg load of
medium-density material and a 3.93 m bucket hinge-pin height for dumping. The
report does not publish the operator's rules behind Fig. 46; the values below
are documented human-like choices for a 17 t loader in a short V-cycle.
"""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class BaselineScene:
    """Where the cycle happens and how the (rule-based) operator drives it. SI units."""

    # Report sec. 4.2.2: the loader's position at the pile face, where each dig starts.
    pile_x_m: float = 0.0
    pile_y_m: float = 0.0
    # Report sec. 4.2.2: dump-truck position.
    truck_x_m: float = 14.0
    truck_y_m: float = -4.0
    # Report sec. 4.2.1: a full bucket of medium-density material is about 1500 kg.
    payload_kg: float = 1500.0
    # Report sec. 4.2.2: the bucket hinge pin is raised to 3.93 m above the ground at the truck.
    dump_pin_height_m: float = 3.93
    # The loader enters the pile heading 150 deg (west-north-west), square on to the pile face; with
    # the truck approached heading east this is the shortest balanced V (about 46 m of travel per
    # cycle) of the layouts tried (pile headings 90-180 and -135/-90 deg, truck headings 0/-45/-90 deg).
    pile_heading_rad: float = 5.0 * math.pi / 6.0
    # The loader meets the truck's side square on, heading east (+x), i.e. facing the truck.
    dump_heading_rad: float = 0.0
    # Dump point = truck position minus this distance along the dump heading: the machine reference
    # point stops ~3 m short of the truck's centre line (half a truck body width ~1.25 m plus the
    # ~1.0 m dump reach and ~0.8 m from the reference point to the front of the tyres).
    dump_standoff_m: float = 3.0
    # Travel: operators run a V-cycle in 2nd gear at 7-8 km/h forward, a little slower backing up
    # (looking over the shoulder); both well under the ~4 m/s 2nd-gear top speed.
    forward_speed_m_s: float = 2.0
    reverse_speed_m_s: float = 1.8
    # A smooth operator accelerates at ~0.08 g and brakes a little harder (~0.1 g); full-throttle
    # launches of this class reach ~0.15-0.2 g.
    acceleration_m_s2: float = 0.8
    deceleration_m_s2: float = 1.0
    # Digging: crowd into the pile in 1st gear at ~1.4 km/h for about 6 s (typical fill time).
    dig_speed_m_s: float = 0.4
    dig_duration_s: float = 6.0
    # Digging into a pile that resists (baseline/pile_dig.py): the cutting edge runs this far below
    # the surface while crowding. Judgement: about a third of a 3 m^3 GP bucket's ~1.1 m floor, a bite
    # a 17 t machine carries in 1st gear without stalling; the edge then breaks out to the surface
    # over this long, lifting, as the rack-back finishes.
    dig_cut_depth_m: float = 0.35
    break_out_s: float = 1.0
    # Dumping: about 3 s with the machine standing at the truck (bucket tipped out and shaken).
    dump_duration_s: float = 3.0
    # Steering: a brisk but not aggressive articulation rate (the machine's fast rate is ~0.22 rad/s),
    # and at most 80 % of the frame stops, as operators keep off the stops.
    articulation_rate_rad_s: float = 0.18
    articulation_limit_fraction: float = 0.8
    # Lift raise at 0.12 m/s of cylinder (about 65 % of what full pump flow gives two 130 mm
    # cylinders at high idle), lower a little slower at 0.10 m/s; tilt at 0.15 m/s.
    lift_raise_speed_m_s: float = 0.12
    lift_lower_speed_m_s: float = 0.10
    tilt_speed_m_s: float = 0.15
    # Operators feather the levers: each cylinder reaches its speed in ~0.3 s.
    cylinder_ramp_time_s: float = 0.3
    # The lift starts this long after the machine pulls away towards the truck.
    lift_delay_s: float = 1.0
    # Bucket poses, as cylinder displacement from fully retracted. Lift: 0 = bucket on the ground;
    # carry at 10 % of the 0.9 m stroke after the dig. Tilt (extension racks back): 0.62 m puts the
    # floor level on the ground, 0.78 m is racked back for carrying, 0.05 m is dumped.
    lift_carry_m: float = 0.09
    tilt_level_m: float = 0.62
    tilt_rackback_m: float = 0.78
    tilt_dumped_m: float = 0.05
    # Sample period of the reference profiles.
    time_step_s: float = 0.05

    @property
    def dump_x_m(self) -> float:
        return self.truck_x_m - self.dump_standoff_m * math.cos(self.dump_heading_rad)

    @property
    def dump_y_m(self) -> float:
        return self.truck_y_m - self.dump_standoff_m * math.sin(self.dump_heading_rad)
