"""Bucket tip from the cylinders and back, against the cycle model's conventions."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from worksite_engine.vehicle.bucket_pose import (
    REACH_FIT_MAX_HEIGHT_M,
    REACH_FIT_PITCH_RAD,
    bucket_pitch_rad,
    cylinders_for_tip,
    level_tilt_cylinder_m,
    lift_for_tip_height,
    tip_ahead_m,
    tip_height_m,
    tip_reach_polynomial,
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


@pytest.mark.parametrize("model_id", ["reference-midsize", "large-30t"])
def test_reach_polynomial_matches_the_linkage_within_a_centimetre(model_id: str) -> None:
    machine = load_machine(model_id)
    fit = tip_reach_polynomial(machine)
    assert fit.max_error_m < 0.01
    # Poses between the fit's samples: the linkage's own tip against the polynomial at its height and pitch.
    rng = np.random.default_rng(5)
    link = machine.linkage
    checked = 0
    for lift, tilt in zip(
        rng.uniform(0.0, link.lift_cylinder_stroke_m, 600),
        rng.uniform(0.0, link.tilt_cylinder_stroke_m, 600),
        strict=True,
    ):
        height, pitch = tip_height_m(machine, lift, tilt), bucket_pitch_rad(machine, lift, tilt)
        if height > REACH_FIT_MAX_HEIGHT_M or not REACH_FIT_PITCH_RAD[0] <= pitch <= REACH_FIT_PITCH_RAD[1]:
            continue
        reach = tip_ahead_m(machine, lift, tilt) - machine.geometry.bucket_reach_m
        assert fit(height, pitch) == pytest.approx(reach, abs=0.01)
        checked += 1
    assert checked > 50


def test_reach_polynomial_evaluates_on_casadi_symbols() -> None:
    fit = tip_reach_polynomial(MACHINE)
    z, p = ca.SX.sym("z"), ca.SX.sym("p")
    f = ca.Function("reach", [z, p], [fit(z, p)])
    assert float(f(0.5, 0.3)) == pytest.approx(fit(0.5, 0.3), rel=1e-12)
    # Grounded and level the tip is a few cm ahead of bucket_reach_m (the edge rests 4 cm low at lift 0).
    assert 0.0 < fit(0.0, 0.0) < 0.06
