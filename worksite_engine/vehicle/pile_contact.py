"""The pile's forces on a simulated machine, from the machine's own state (the full-order replay of a dig).

The optimizer's cycle model carries the bucket tip as states of its own, in the pile's frame. The
simulation models do not: their tip follows from the machine's pose and the two cylinders
(:mod:`worksite_engine.vehicle.bucket_pose`). :class:`PileContact` takes those, at every control
step, to the pile's frame (distance from the toe along the pile's heading, height above the
ground), and from the cutting depth max(h(x) - z, 0) (the ground itself is not dug) gives the
pile's resistance with the same :class:`~worksite_engine.soil.resistance.PileResistance` the
optimizer prices. The material the tip passes under, depth times the tip's advance into the pile,
fills the bucket: the payload.

:class:`PileContactOperator` wraps an operator (a simulator ``Controller``) and feeds those forces
and that payload to the model as its inputs, held over each control step:

* ``bucket_thrust_n`` = F^H while the machine drives forward, the pile resisting its advance on the
  driveline (eq. 7, 111);
* ``soil_force_x_n`` = F^H and ``soil_force_y_n`` = -F^N on the tip, through the linkage (eq. 20-21);
* ``payload_kg`` = bulk density * bucket width * fill area, at most ``max_payload_kg`` (the load the
  operator means to take: what the edge cuts beyond it is shaken off and left), until the operator's
  own reference payload starts to fall (the dump); from then on the reference's, never more than
  was carried (one dig per replay).

The tip's sideways offset from the pile's centre line is ignored (both models are planar).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from worksite_engine.soil.pile_profiles import PileProfile
from worksite_engine.soil.resistance import PileResistance
from worksite_engine.vehicle.bucket_pose import tip_pose_m
from worksite_engine.vehicle.machine_simulation import Controller
from worksite_engine.vehicle.params import MachineParams

# Tip advance speed into the pile from which it meets the pile's full resistance (the FEE is the
# force of a cut in progress; a tip at rest or backing out does not fail the soil ahead of it).
ADVANCING_M_S = 0.05


@dataclass(frozen=True)
class PilePlacement:
    """A pile on the site: its profile and material and where its toe is, facing ``heading_rad``."""

    profile: PileProfile
    resistance: PileResistance
    bulk_density_kg_m3: float
    toe_x_m: float
    toe_y_m: float
    heading_rad: float
    # Half the pile's width across its heading; beyond it there is no pile. The profiles are
    # cross-sections only; the default is the report's parabola's 8 m base, taking the heap as wide
    # as it is deep.
    half_width_m: float = 4.0


@dataclass
class PileContact:
    """The tip's place in the pile, the pile's forces on it and the fill, tracked step by step."""

    machine: MachineParams
    pile: PilePlacement
    fill_area_m2: float = 0.0
    _last_x_m: float | None = field(default=None, repr=False)
    _last_t_s: float = field(default=0.0, repr=False)

    def tip_in_pile_m(self, states: dict[str, float]) -> tuple[float, float, float]:
        """(distance from the toe into the pile, height above the ground, offset across it) of the tip, m."""
        ahead, height = tip_pose_m(self.machine, states["lift_cylinder_m"], states["tilt_cylinder_m"])
        heading = states["heading_rad"]
        tip_x = states["x_m"] + ahead * math.cos(heading) - self.pile.toe_x_m
        tip_y = states["y_m"] + ahead * math.sin(heading) - self.pile.toe_y_m
        along = tip_x * math.cos(self.pile.heading_rad) + tip_y * math.sin(self.pile.heading_rad)
        across = -tip_x * math.sin(self.pile.heading_rad) + tip_y * math.cos(self.pile.heading_rad)
        return along, height, across

    def depth_m(self, states: dict[str, float]) -> float:
        """Material above the tip, max(h(x) - max(z, 0), 0): zero beside the pile, and the site's
        floor is not dug (a tip below grade cuts only the pile above the ground)."""
        return self._depth_at_m(*self.tip_in_pile_m(states))

    def _depth_at_m(self, x_m: float, z_m: float, across_m: float) -> float:
        if abs(across_m) > self.pile.half_width_m:
            return 0.0
        return max(float(self.pile.profile.height_m(x_m)) - max(z_m, 0.0), 0.0)

    def step(self, t_s: float, states: dict[str, float]) -> dict[str, float]:
        """Forces for the coming control step; the fill grows by the depth over the tip's advance since the last.

        The pile resists a tip that cuts into it: the forces are scaled by the tip's advance speed
        over ADVANCING_M_S (up to 1), so a bucket standing or backing out of the pile meets none.
        """
        x_m, z_m, across_m = self.tip_in_pile_m(states)
        depth = self._depth_at_m(x_m, z_m, across_m)
        cutting = 0.0
        if self._last_x_m is not None and x_m > self._last_x_m:
            self.fill_area_m2 += depth * (x_m - self._last_x_m)
            cutting = min((x_m - self._last_x_m) / max(t_s - self._last_t_s, 1e-9) / ADVANCING_M_S, 1.0)
        self._last_x_m, self._last_t_s = x_m, t_s
        force_h, force_n = (cutting * float(f) for f in self.pile.resistance.forces_n(depth))
        # On the driveline the pile only resists a machine driving into it: the driveline applies the
        # thrust against the wheels' direction, so a tip cutting (by the lift) while the machine backs
        # away must not push it.
        thrust = force_h if states.get("final_drive_speed_rad_s", 0.0) > 0.0 else 0.0
        return {"bucket_thrust_n": thrust, "soil_force_x_n": force_h, "soil_force_y_n": -force_n}

    @property
    def payload_kg(self) -> float:
        return self.pile.bulk_density_kg_m3 * self.machine.geometry.bucket_width_m * self.fill_area_m2


class PileContactOperator:
    """An operator whose machine meets the pile: its commands plus the pile's forces and the dug payload."""

    def __init__(self, operator: Controller, contact: PileContact, max_payload_kg: float = math.inf) -> None:
        self.operator, self.contact, self.max_payload_kg = operator, contact, max_payload_kg
        self.end_s = operator.end_s
        self._reference_payload_kg = 0.0
        self._dumping = False
        self._carried_kg = 0.0

    def initial_commands(self) -> dict[str, float]:
        return self.operator.initial_commands()

    def __call__(self, t_s: float, states: dict[str, float], outputs: dict[str, float]) -> dict[str, float]:
        commands = dict(self.operator(t_s, states, outputs))
        reference = commands.get("payload_kg", 0.0)
        if not self._dumping and reference < self._reference_payload_kg - 1e-9:
            self._dumping = True
            self._carried_kg = min(self.contact.payload_kg, self.max_payload_kg)
        self._reference_payload_kg = reference
        commands.update(self.contact.step(t_s, states))
        carried = min(self.contact.payload_kg, self.max_payload_kg)
        commands["payload_kg"] = min(reference, self._carried_kg) if self._dumping else carried
        return commands
