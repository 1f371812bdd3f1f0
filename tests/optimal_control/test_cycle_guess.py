"""The guessed dig on a pile that only just holds the payload within the bucket's reach."""

from __future__ import annotations

import numpy as np

from worksite_engine.optimal_control.cycle_guess import _crowd_path, cut_area_m2
from worksite_engine.soil.pile_profiles import PolylinePile
from worksite_engine.vehicle.params import load_machine


def test_a_pile_holding_less_than_ten_percent_over_the_payload_in_reach_still_gets_a_guess() -> None:
    # A low dome's face (benchmarks/terrain_faces.py): 0.97 m^2 within the large loader's reach. Asking for
    # 0.95 m^2 passes the refusal check (it holds the payload) but not the guess's 10 % spare, which
    # indexed past the reach (IndexError) before the guess stopped at the reach.
    machine = load_machine("large-30t")
    distances = [0.5 * k for k in range(17)]
    dome = PolylinePile(tuple(distances), tuple(0.12 * d + 0.012 * d * d for d in distances))
    reach_x = np.linspace(0.0, machine.geometry.bucket_reach_m, 801)
    within = float(cut_area_m2(dome, reach_x, np.zeros_like(reach_x))[-1])
    required = within / 1.05
    driving, standing = _crowd_path(machine, dome, required)
    assert driving["fill_m2"][-1] >= required  # it drives in to the reach, cutting all the pile holds there
    assert driving["x_m"][-1] <= machine.geometry.bucket_reach_m
    assert all(np.all(np.isfinite(v)) for v in (*driving.values(), *standing.values()))
