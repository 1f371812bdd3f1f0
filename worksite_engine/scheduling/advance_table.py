"""A candidate's cycle time and fuel along its face's advance: solved points, linear in between.

The face's toe moves into the material as it is dug, so a candidate's cycle changes with the bank
volume already taken from its face. The table holds the verified solves at the advance points
(``site_candidates.advance_tables`` builds it); every consumer reads a cycle's figures here, at the
face's advance when the cycle runs, so the schedule, the rows and the money use the same numbers.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class AdvanceTable:
    """A candidate's cycle time and fuel at solved points of its face's advance; linear in between."""

    removed_bank_m3: tuple[float, ...]
    cycle_time_s: tuple[float, ...]
    fuel_g: tuple[float, ...]

    def at(self, removed_bank_m3: float) -> tuple[float, float]:
        return (
            float(np.interp(removed_bank_m3, self.removed_bank_m3, self.cycle_time_s)),
            float(np.interp(removed_bank_m3, self.removed_bank_m3, self.fuel_g)),
        )

    def mean_over(self, removed_from_m3: float, removed_to_m3: float) -> tuple[float, float]:
        """Mean time and fuel per cycle while the face goes from one advance to another (trapezoids)."""
        if removed_to_m3 <= removed_from_m3 + 1e-9:
            return self.at(removed_from_m3)
        grid = np.linspace(removed_from_m3, removed_to_m3, 33)
        times = np.interp(grid, self.removed_bank_m3, self.cycle_time_s)
        fuels = np.interp(grid, self.removed_bank_m3, self.fuel_g)
        return float(np.mean(times)), float(np.mean(fuels))
