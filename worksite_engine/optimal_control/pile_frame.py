"""The pile's own frame: where a cycle is solved, whatever site coordinates it was written in.

A cycle's physics does not change when the whole scene is moved or turned, but its numbers do:
a site surveyed in UTM puts the pile 300 km from the origin, where the NLP's positions lose
digits and its scaling (positions of order 10 m) no longer holds, and a scene turned by 90 deg
starts IPOPT from a differently rounded point. So a cycle is solved in the pile's frame (origin
at the toe, x along the loader's digging heading) and its trajectory is turned back into site
coordinates only when it is handed out (docs/model-decisions.md #77). Solutions of any two scenes
then live in the same frame, which is what lets one seed the solve of another.

The frame turns only when the position bounds are the default margin around the poses: an
explicit site box, turned, would no longer be a box, so with explicit bounds the frame is moved
to the toe but keeps the site's axes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from api_schemas.cycle_scenario import CycleScenario


@dataclass(frozen=True)
class PileFrame:
    """Site coordinates = origin + R(rotation) * frame coordinates; headings differ by ``rotation_rad``."""

    origin_x_m: float
    origin_y_m: float
    rotation_rad: float

    @staticmethod
    def of(scenario: CycleScenario) -> PileFrame:
        explicit = scenario.bounds.x_m is not None or scenario.bounds.y_m is not None
        rotation = 0.0 if explicit else scenario.pile.heading_rad
        return PileFrame(scenario.pile.x_m, scenario.pile.y_m, rotation)

    def to_frame(self, x_m: float, y_m: float, heading_rad: float) -> tuple[float, float, float]:
        c, s = math.cos(self.rotation_rad), math.sin(self.rotation_rad)
        dx, dy = x_m - self.origin_x_m, y_m - self.origin_y_m
        return c * dx + s * dy, -s * dx + c * dy, heading_rad - self.rotation_rad

    def to_site(
        self, x_m: np.ndarray, y_m: np.ndarray, heading_rad: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        c, s = math.cos(self.rotation_rad), math.sin(self.rotation_rad)
        return (
            self.origin_x_m + c * x_m - s * y_m,
            self.origin_y_m + s * x_m + c * y_m,
            heading_rad + self.rotation_rad,
        )

    def scenario_in_frame(self, scenario: CycleScenario) -> CycleScenario:
        """The same cycle with its pile, dump and (explicit) bounds in this frame's coordinates."""
        pile_x, pile_y, pile_heading = self.to_frame(scenario.pile.x_m, scenario.pile.y_m, scenario.pile.heading_rad)
        dump_x, dump_y, dump_heading = self.to_frame(scenario.dump.x_m, scenario.dump.y_m, scenario.dump.heading_rad)
        bounds = scenario.bounds
        if self.rotation_rad == 0.0:  # explicit bounds: the frame only moves, so a box stays a box

            def moved(bound: tuple[float | None, float | None] | None, by: float) -> tuple | None:
                if bound is None:
                    return None
                return tuple(None if value is None else value - by for value in bound)

            bounds = bounds.model_copy(
                update={"x_m": moved(bounds.x_m, self.origin_x_m), "y_m": moved(bounds.y_m, self.origin_y_m)}
            )
        return scenario.model_copy(
            update={
                "pile": scenario.pile.model_copy(update={"x_m": pile_x, "y_m": pile_y, "heading_rad": pile_heading}),
                "dump": scenario.dump.model_copy(update={"x_m": dump_x, "y_m": dump_y, "heading_rad": dump_heading}),
                "bounds": bounds,
            }
        )


SITE_FRAME = PileFrame(0.0, 0.0, 0.0)
