"""The pile's forces and the payload dug, from the machine's state; and a real dig on the full-order model."""

from __future__ import annotations

import math

import numpy as np
import pytest

from worksite_engine.baseline.forward_simulation import simulate_baseline
from worksite_engine.baseline.pile_dig import pile_dig
from worksite_engine.baseline.profiles import PHASE_NAMES, baseline_profiles
from worksite_engine.baseline.scene import BaselineScene
from worksite_engine.soil.materials import load_material
from worksite_engine.soil.pile_profiles import StraightPile, report_parabola
from worksite_engine.soil.resistance import pile_resistance
from worksite_engine.vehicle.bucket_pose import level_tilt_cylinder_m, tip_ahead_m, tip_height_m
from worksite_engine.vehicle.params import load_machine
from worksite_engine.vehicle.pile_contact import PileContact, PilePlacement

MACHINE = load_machine("reference-midsize")
GRAVEL = load_material("gravel", "moist")
FEE = pile_resistance("fee", material=GRAVEL, width_m=MACHINE.geometry.bucket_width_m, rake_angle_rad=math.pi / 4)
SLOPE = math.atan(0.5)


def _pile(profile=None, heading_rad: float = 0.0) -> PilePlacement:
    # Toe one reach ahead of the origin along the heading: a machine at the origin has its grounded tip at the toe.
    reach = MACHINE.geometry.bucket_reach_m
    return PilePlacement(
        profile or StraightPile(slope_rad=SLOPE),
        FEE,
        GRAVEL.bulk_density_kg_m3,
        reach * math.cos(heading_rad),
        reach * math.sin(heading_rad),
        heading_rad,
    )


def _state(
    x_m: float, lift_m: float, tilt_m: float, heading_rad: float = 0.0, y_m: float = 0.0, wheels_rad_s: float = 1.0
) -> dict[str, float]:
    return {
        "x_m": x_m,
        "y_m": y_m,
        "heading_rad": heading_rad,
        "lift_cylinder_m": lift_m,
        "tilt_cylinder_m": tilt_m,
        "final_drive_speed_rad_s": wheels_rad_s,
    }


def test_depth_is_the_surface_above_the_tip_by_hand() -> None:
    contact = PileContact(MACHINE, _pile())
    lift, tilt = 0.1, level_tilt_cylinder_m(MACHINE)
    state = _state(1.0, lift, tilt)
    # By hand: tip distance into the pile = 1 m of travel + the linkage's reach at this pose - the
    # reach at rest; the straight face rises 0.5 m per metre.
    into = 1.0 + tip_ahead_m(MACHINE, lift, tilt) - MACHINE.geometry.bucket_reach_m
    expected = 0.5 * into - tip_height_m(MACHINE, lift, tilt)
    assert expected > 0.1
    assert contact.depth_m(state) == pytest.approx(expected, rel=1e-9)


def test_depth_does_not_depend_on_where_the_pile_faces() -> None:
    lift, tilt = 0.1, level_tilt_cylinder_m(MACHINE)
    east = PileContact(MACHINE, _pile()).depth_m(_state(1.0, lift, tilt))
    heading = 2.5
    rotated = PileContact(MACHINE, _pile(heading_rad=heading)).depth_m(
        _state(math.cos(heading), lift, tilt, heading, math.sin(heading))
    )
    assert rotated == pytest.approx(east, rel=1e-9)


def test_no_pile_beside_it_and_the_ground_is_not_dug() -> None:
    contact = PileContact(MACHINE, _pile())
    lift, tilt = 0.1, level_tilt_cylinder_m(MACHINE)
    assert contact.depth_m(_state(1.0, lift, tilt, y_m=6.0)) == 0.0  # 6 m to the side of a 4 m half-width
    # A tip pointing below grade well short of the toe cuts nothing.
    assert contact.depth_m(_state(-3.0, 0.0, 0.05)) == 0.0


def test_forces_act_on_a_tip_cutting_in_and_not_on_one_backing_out() -> None:
    contact = PileContact(MACHINE, _pile())
    lift, tilt = 0.1, level_tilt_cylinder_m(MACHINE)
    contact.step(0.0, _state(1.0, lift, tilt))
    cutting = contact.step(0.05, _state(1.02, lift, tilt))  # 0.4 m/s into the pile
    depth = contact.depth_m(_state(1.02, lift, tilt))
    force_h, force_n = (float(f) for f in FEE.forces_n(depth))
    assert cutting["bucket_thrust_n"] == pytest.approx(force_h) and force_h > 1000.0
    assert cutting["soil_force_x_n"] == pytest.approx(force_h)
    assert cutting["soil_force_y_n"] == pytest.approx(-force_n)
    backing = contact.step(0.10, _state(1.0, lift, tilt))
    assert backing == {"bucket_thrust_n": 0.0, "soil_force_x_n": 0.0, "soil_force_y_n": 0.0}


def test_a_tip_cutting_while_the_machine_backs_away_loads_the_linkage_not_the_wheels() -> None:
    contact = PileContact(MACHINE, _pile())
    level = level_tilt_cylinder_m(MACHINE)
    contact.step(0.0, _state(1.0, 0.10, level, wheels_rad_s=-2.0))
    # The lift swings the tip forward into the pile faster than the machine backs away.
    forces = contact.step(0.05, _state(0.99, 0.12, level, wheels_rad_s=-2.0))
    assert forces["soil_force_x_n"] > 1000.0
    assert forces["bucket_thrust_n"] == 0.0


def test_fill_is_depth_times_advance() -> None:
    contact = PileContact(MACHINE, _pile())
    lift, tilt = 0.1, level_tilt_cylinder_m(MACHINE)
    xs = np.linspace(1.0, 1.5, 51)
    for k, x in enumerate(xs):
        contact.step(0.05 * k, _state(float(x), lift, tilt))
    # The tip's height is fixed and the face rises linearly: depth grows linearly, the fill is a trapezoid.
    d0, d1 = contact.depth_m(_state(1.0, lift, tilt)), contact.depth_m(_state(1.5, lift, tilt))
    by_hand = 0.5 * (d0 + d1) * 0.5
    assert contact.fill_area_m2 == pytest.approx(by_hand, rel=0.03)  # right-endpoint sums, 1 cm steps
    assert contact.payload_kg == pytest.approx(
        contact.fill_area_m2 * GRAVEL.bulk_density_kg_m3 * MACHINE.geometry.bucket_width_m
    )


@pytest.fixture(scope="module")
def dug():
    scene = BaselineScene()
    reach = MACHINE.geometry.bucket_reach_m
    pile = PilePlacement(
        report_parabola(),
        FEE,
        GRAVEL.bulk_density_kg_m3,
        scene.pile_x_m + reach * math.cos(scene.pile_heading_rad),
        scene.pile_y_m + reach * math.sin(scene.pile_heading_rad),
        scene.pile_heading_rad,
    )
    profile = baseline_profiles(MACHINE, scene, pile)
    return scene, pile, profile, simulate_baseline(MACHINE, profile, pile=pile, payload_kg=scene.payload_kg)


def test_the_baselines_planned_dig_cuts_the_payloads_cross_section(dug) -> None:
    scene, pile, _profile, _run = dug
    cut = pile_dig(scene, MACHINE, pile)
    needed = scene.payload_kg / (GRAVEL.bulk_density_kg_m3 * MACHINE.geometry.bucket_width_m)
    assert cut.fill_area_m2 == pytest.approx(needed, rel=0.01)


def test_the_full_order_machine_meets_the_pile_and_carries_the_load(dug) -> None:
    scene, pile, profile, run = dug
    trace = run.trace
    start, end = next((s, e) for name, s, e in profile.phase_bounds_s if name == PHASE_NAMES[0])
    contact = PileContact(MACHINE, pile)
    depths = []
    for k in np.flatnonzero((trace.t_s >= start) & (trace.t_s <= end)):
        state = {name: float(values[k]) for name, values in trace.states.items()}
        contact.step(float(trace.t_s[k]), state)
        depths.append(contact.depth_m(state))
    assert max(depths) > 0.2  # it cut into the pile
    assert contact.payload_kg >= scene.payload_kg  # and took at least the load
    # Digging against the pile costs fuel the bare-ground dig does not.
    bare = simulate_baseline(MACHINE, baseline_profiles(MACHINE, scene))
    bare_s = next(e - s for name, s, e in bare.profile.phase_bounds_s if name == PHASE_NAMES[0])
    assert run.fuel_by_phase_g[PHASE_NAMES[0]] / (end - start) > bare.fuel_by_phase_g[PHASE_NAMES[0]] / bare_s
