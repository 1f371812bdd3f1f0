"""Bucket tip from the cylinders and back, against the cycle model's conventions."""

from __future__ import annotations

import pytest

from worksite_engine.vehicle.bucket_pose import (
    bucket_pitch_rad,
    cylinders_for_tip,
    level_tilt_cylinder_m,
    lift_for_tip_height,
    tip_ahead_m,
    tip_height_m,
)
from worksite_engine.vehicle.params import load_machine

MACHINE = load_machine("reference-midsize")


def test_grounded_level_bucket_sits_one_reach_ahead_on_the_ground() -> None:
    level = level_tilt_cylinder_m(MACHINE)
    assert bucket_pitch_rad(MACHINE, 0.0, level) == pytest.approx(0.0, abs=1e-9)
    # The cycle model's approach pose: the tip bucket_reach_m ahead of the reference point, at grade.
    assert tip_ahead_m(MACHINE, 0.0, level) == pytest.approx(MACHINE.geometry.bucket_reach_m)
    assert tip_height_m(MACHINE, 0.0, level) == pytest.approx(0.0, abs=0.06)  # the edge rests a few cm low


def test_racking_back_curls_the_bucket_up_and_lifting_raises_the_tip() -> None:
    level = level_tilt_cylinder_m(MACHINE)
    assert bucket_pitch_rad(MACHINE, 0.0, level + 0.1) > 0.0
    assert tip_height_m(MACHINE, 0.3, level) > tip_height_m(MACHINE, 0.1, level) + 0.5


@pytest.mark.parametrize(("lift_m", "tilt_m"), [(0.1, 0.6), (0.3, 0.7), (0.5, 0.5)])
def test_cylinders_for_tip_inverts_a_reachable_pose(lift_m: float, tilt_m: float) -> None:
    height, pitch = tip_height_m(MACHINE, lift_m, tilt_m), bucket_pitch_rad(MACHINE, lift_m, tilt_m)
    found = cylinders_for_tip(MACHINE, height, pitch, (0.2, 0.6))
    assert tip_height_m(MACHINE, *found) == pytest.approx(height, abs=1e-6)
    assert bucket_pitch_rad(MACHINE, *found) == pytest.approx(pitch, abs=1e-5)


def test_a_pitch_past_the_rack_back_stop_is_held_at_the_stop_with_the_height_kept() -> None:
    lift, tilt = cylinders_for_tip(MACHINE, 1.2, 1.5, (0.2, 0.6))
    assert tilt == pytest.approx(MACHINE.linkage.tilt_cylinder_stroke_m)
    assert tip_height_m(MACHINE, lift, tilt) == pytest.approx(1.2, abs=0.02)


def test_lift_for_tip_height_is_clipped_to_the_stroke() -> None:
    level = level_tilt_cylinder_m(MACHINE)
    assert lift_for_tip_height(MACHINE, -5.0, level) == 0.0
    assert lift_for_tip_height(MACHINE, 50.0, level) == pytest.approx(MACHINE.linkage.lift_cylinder_stroke_m)
    lift = lift_for_tip_height(MACHINE, 1.0, level)
    assert tip_height_m(MACHINE, lift, level) == pytest.approx(1.0, abs=1e-6)
