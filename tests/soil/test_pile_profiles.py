"""Pile profiles: the report's parabola, straight and curved faces, terrain polylines, and fill areas.

Expected heights and areas are closed-form (the report's parabola, triangles, rectangles,
the integral of a parabola), never taken from a run.
"""

from __future__ import annotations

import math

import casadi as ca
import numpy as np
import pytest

from worksite_engine.errors import WorksiteInputError
from worksite_engine.soil.errors import PileProfileError
from worksite_engine.soil.pile_profiles import (
    CurvedPile,
    ParabolaPile,
    PileProfile,
    PolylinePile,
    StraightPile,
    fill_area_m2,
    pile_frame_coordinates,
    pile_profile_from_spec,
    report_parabola,
)

PROFILES: list[PileProfile] = [
    report_parabola(),
    StraightPile(slope_rad=math.radians(38.0), crest_height_m=2.5),
    StraightPile(slope_rad=math.radians(30.0)),
    CurvedPile(toe_slope_rad=math.radians(50.0), max_height_m=3.0),
    PolylinePile((0.0, 1.0, 2.5, 4.0, 6.0), (0.0, 0.9, 2.0, 2.2, 1.0)),
]
XS = np.linspace(-1.0, 9.0, 57)


def _symbolic_heights(profile: PileProfile, kind: type) -> np.ndarray:
    x = kind.sym("x")
    f = ca.Function("h", [x], [profile.height_ca(x)])
    return np.array([float(f(v)) for v in XS])


def test_parabola_matches_the_reports_equation() -> None:
    # Report digging frame (eq. 86-89): toe at x_b = 4 m, pile toward -x, z = 3 - (3/16) x_b^2 on [0, 4].
    pile = report_parabola()
    for x_b in (4.0, 3.5, 2.0, 1.0, 0.0):
        x, _ = pile_frame_coordinates(x_b, 0.0, toe_x_m=4.0, toe_z_m=0.0, facing=-1)
        assert pile.height_m(x) == pytest.approx(3.0 - 3.0 / 16.0 * x_b**2, abs=1e-12)
    # Toe slope 2h/L = 1.5, crest at L with zero slope; nothing before the toe or beyond the far toe.
    eps = 1e-6
    assert (pile.height_m(eps) - pile.height_m(0.0)) / eps == pytest.approx(1.5, rel=1e-5)
    assert pile.height_m(4.0 + eps) == pytest.approx(pile.height_m(4.0 - eps), abs=1e-11)
    assert pile.height_m(-0.5) == 0.0 and pile.height_m(8.5) == 0.0


def test_general_parabola() -> None:
    pile = ParabolaPile(peak_height_m=2.0, peak_distance_m=5.0)
    x = np.array([0.0, 1.0, 2.5, 5.0, 7.5, 10.0])
    assert np.allclose(pile.height_m(x), 2.0 * (x / 5.0) * (2.0 - x / 5.0))


@pytest.mark.parametrize("profile", PROFILES, ids=lambda p: p.kind)
@pytest.mark.parametrize("kind", [ca.SX, ca.MX])
def test_casadi_form_equals_numpy_form(profile: PileProfile, kind: type) -> None:
    assert np.allclose(_symbolic_heights(profile, kind), profile.height_m(XS), atol=1e-12)


def test_straight_and_curved_faces() -> None:
    s = math.tan(math.radians(38.0))
    straight = StraightPile(slope_rad=math.radians(38.0), crest_height_m=2.5)
    assert straight.height_m(1.0) == pytest.approx(s)
    assert straight.height_m(10.0) == pytest.approx(2.5)
    assert straight.breakpoints_m() == pytest.approx((0.0, 2.5 / s))
    curve = CurvedPile(toe_slope_rad=math.radians(50.0), max_height_m=3.0)
    eps = 1e-7
    assert curve.height_m(eps) / eps == pytest.approx(math.tan(math.radians(50.0)), rel=1e-6)
    assert curve.height_m(100.0) == pytest.approx(3.0)
    heights = curve.height_m(np.linspace(0.0, 6.0, 61))
    assert np.all(np.diff(heights) > 0.0) and np.all(np.diff(heights, 2) < 0.0)  # rising, concave


def test_polyline_interpolates_between_its_points() -> None:
    pile = PolylinePile((0.0, 2.0, 5.0), (0.0, 1.0, 2.5))
    assert pile.height_m([0.0, 2.0, 5.0]) == pytest.approx([0.0, 1.0, 2.5])
    assert pile.height_m(1.0) == pytest.approx(0.5)
    assert pile.height_m(3.5) == pytest.approx(1.75)
    assert pile.height_m(-3.0) == 0.0 and pile.height_m(9.0) == 2.5  # end heights held
    x = ca.MX.sym("x")
    f = ca.Function("h", [x], [pile.height_ca(x)])
    assert float(f(3.5)) == pytest.approx(1.75)


def test_polyline_from_a_terrain_cross_section() -> None:
    pile = PolylinePile.from_cross_section([10.0, 12.0, 15.0], [101.0, 102.0, 103.5])
    assert pile.distances_m == (0.0, 2.0, 5.0)
    assert pile.heights_m == (0.0, 1.0, 2.5)
    shifted = PolylinePile.from_cross_section([10.0, 12.0], [101.0, 102.0], toe_distance_m=11.0, toe_elevation_m=100.0)
    assert shifted.distances_m == (-1.0, 1.0) and shifted.heights_m == (1.0, 2.0)


@pytest.mark.parametrize(
    ("distances", "heights", "fragment"),
    [
        ([0.0], [0.0], "at least 2 points"),
        ([0.0, 1.0, 1.0], [0.0, 1.0, 2.0], "increase strictly"),
        ([0.0, 2.0, 1.0], [0.0, 1.0, 2.0], "increase strictly"),
        ([0.0, 1.0], [0.0, float("nan")], "finite"),
        ([0.0, float("inf")], [0.0, 1.0], "finite"),
        ([0.0, 1.0, 2.0], [0.0, 1.0], "as many heights"),
        ("0,1", [0.0, 1.0], "lists of numbers"),
        ([0.0, "a"], [0.0, 1.0], "lists of numbers"),
    ],
)
def test_polyline_refuses_bad_cross_sections(distances: object, heights: object, fragment: str) -> None:
    with pytest.raises(PileProfileError, match=fragment):
        PolylinePile(distances, heights)  # type: ignore[arg-type]


def test_pile_frame_for_both_facings() -> None:
    assert pile_frame_coordinates(6.0, 1.5, toe_x_m=4.0, toe_z_m=0.5, facing=1) == (2.0, 1.0)
    assert pile_frame_coordinates(1.0, 1.5, toe_x_m=4.0, toe_z_m=0.5, facing=-1) == (3.0, 1.0)
    with pytest.raises(PileProfileError):
        pile_frame_coordinates(1.0, 1.0, 0.0, 0.0, facing=0)


# --- fill area ---------------------------------------------------------------------------------------


def test_fill_area_under_a_straight_face_is_a_triangle() -> None:
    s = math.tan(math.radians(35.0))
    pile = StraightPile(slope_rad=math.radians(35.0))
    # Along the ground from the toe to 2 m: triangle s * 2^2 / 2.
    assert fill_area_m2(pile, [0.0, 2.0], [0.0, 0.0]) == pytest.approx(s * 2.0, rel=1e-12)
    # In 2 m, then straight up to the surface: the vertical leg adds nothing.
    assert fill_area_m2(pile, [0.0, 2.0, 2.0], [0.0, 0.0, 2.0 * s]) == pytest.approx(s * 2.0, rel=1e-12)
    # A path at 0.5 m height enters the pile at x0 = 0.5 / s: triangle s (3 - x0)^2 / 2.
    x0 = 0.5 / s
    assert fill_area_m2(pile, [0.0, 3.0], [0.5, 0.5]) == pytest.approx(s * (3.0 - x0) ** 2 / 2.0, rel=1e-12)
    # Backing out the same way gives the material back.
    assert fill_area_m2(pile, [0.0, 2.0, 0.0], [0.0, 0.0, 0.0]) == pytest.approx(0.0, abs=1e-12)


def test_fill_area_under_a_flat_crest_is_a_rectangle() -> None:
    pile = PolylinePile((0.0, 10.0), (1.8, 1.8))
    assert fill_area_m2(pile, [1.0, 3.0], [0.0, 0.0]) == pytest.approx(2.0 * 1.8, rel=1e-12)
    # A rising straight cut from (1, 0) to (3, 1): trapezoid with depths 1.8 and 0.8.
    assert fill_area_m2(pile, [1.0, 3.0], [0.0, 1.0]) == pytest.approx(2.0 * (1.8 + 0.8) / 2.0, rel=1e-12)
    # The crest of a straight face with a flat top: triangle then rectangle.
    s = math.tan(math.radians(40.0))
    crested = StraightPile(slope_rad=math.radians(40.0), crest_height_m=2.0)
    x_crest = 2.0 / s
    assert fill_area_m2(crested, [0.0, x_crest + 1.0], [0.0, 0.0]) == pytest.approx(2.0 * x_crest / 2.0 + 2.0)


def test_fill_area_under_the_parabola() -> None:
    # Integral of h (x/L)(2 - x/L) over [0, 2L] = 4 h L / 3; over [0, L] = 2 h L / 3.
    pile = ParabolaPile(peak_height_m=3.0, peak_distance_m=4.0)
    assert fill_area_m2(pile, [0.0, 8.0], [0.0, 0.0]) == pytest.approx(16.0, rel=1e-6)
    assert fill_area_m2(pile, [0.0, 4.0], [0.0, 0.0]) == pytest.approx(8.0, rel=1e-6)


def test_fill_area_rate_integrates_to_the_fill_area() -> None:
    # dA/dt of the state equation, integrated along a straight dig at constant speed, equals the area helper.
    pile = report_parabola()
    x, y, v = ca.SX.sym("x"), ca.SX.sym("y"), ca.SX.sym("v")
    rate = ca.Function("rate", [x, y, v], [pile.fill_area_rate_m2_s(x, y, v)])
    t = np.linspace(0.0, 1.0, 20001)
    xs, ys = 0.5 + 2.5 * t, 0.2 + 1.0 * t  # 1 s from (0.5, 0.2) to (3.0, 1.2)
    rates = np.array(rate(xs, ys, 2.5)).ravel()
    integral = float(np.sum(0.5 * (rates[1:] + rates[:-1]) * np.diff(t)))
    assert integral == pytest.approx(fill_area_m2(pile, [0.5, 3.0], [0.2, 1.2]), rel=1e-6)
    assert pile.fill_area_rate_m2_s(2.0, 5.0, 1.0) == 0.0  # above the pile nothing is cut


def test_depth_and_surface_residual() -> None:
    pile = StraightPile(slope_rad=math.pi / 4)
    assert pile.depth_m(2.0, 0.5) == pytest.approx(1.5)
    assert pile.depth_m(2.0, 3.0) == 0.0
    assert pile.surface_residual_m(2.0, 2.0) == pytest.approx(0.0)
    x = ca.SX.sym("x")
    assert float(ca.Function("d", [x], [pile.depth_m(x, 0.5)])(2.0)) == pytest.approx(1.5)


def test_fill_area_refuses_a_bad_path() -> None:
    with pytest.raises(PileProfileError):
        fill_area_m2(report_parabola(), [0.0], [0.0])
    with pytest.raises(PileProfileError):
        fill_area_m2(report_parabola(), [0.0, float("nan")], [0.0, 1.0])


# --- specs ----------------------------------------------------------------------------------------


@pytest.mark.parametrize("profile", PROFILES, ids=lambda p: p.kind)
def test_spec_round_trip(profile: PileProfile) -> None:
    assert pile_profile_from_spec(profile.to_spec()) == profile


def test_specs_build_each_kind() -> None:
    assert (
        pile_profile_from_spec({"profile": "parabola", "peak_height_m": 3, "peak_distance_m": 4}) == report_parabola()
    )
    assert isinstance(pile_profile_from_spec({"profile": "straight", "slope_rad": 0.6}), StraightPile)
    curve = pile_profile_from_spec({"profile": "curve", "toe_slope_rad": 0.8, "max_height_m": 2.0})
    assert isinstance(curve, CurvedPile)
    polyline = pile_profile_from_spec({"profile": "polyline", "distances_m": [0, 1], "heights_m": [0, 1]})
    assert isinstance(polyline, PolylinePile)


@pytest.mark.parametrize(
    ("spec", "fragment"),
    [
        ({"profile": "cone"}, "unknown pile profile 'cone'; known profiles are parabola, straight, curve, polyline"),
        ({"peak_height_m": 3.0}, "unknown pile profile None"),
        ({"profile": "parabola", "peak_height_m": 3.0}, "'peak_distance_m' is missing"),
        ({"profile": "parabola", "peak_height_m": 3.0, "peak_distance_m": 4.0, "width_m": 2}, "'width_m' is not a"),
        (
            {"profile": "parabola", "peak_height_m": -3.0, "peak_distance_m": 4.0},
            "parabola pile: peak_height_m = -3 must be a positive",
        ),
        ({"profile": "parabola", "peak_height_m": True, "peak_distance_m": 4.0}, "must be a finite number"),
        (
            {"profile": "straight", "slope_rad": 2.0},
            "straight pile: slope_rad = 2 rad must lie strictly between 0 and pi/2",
        ),
        ({"profile": "straight", "slope_rad": float("inf")}, "must be a finite number"),
        (
            {"profile": "curve", "toe_slope_rad": 0.5, "max_height_m": 0.0},
            "curve pile: max_height_m = 0 must be a positive",
        ),
        ({"profile": "polyline", "distances_m": [0, 1], "heights_m": 5}, "must be a list of numbers"),
        ({"profile": "polyline", "distances_m": [0, 0], "heights_m": [0, 1]}, "increase strictly"),
    ],
)
def test_bad_specs_are_refused(spec: dict, fragment: str) -> None:
    with pytest.raises(PileProfileError) as info:
        pile_profile_from_spec(spec)
    assert fragment in str(info.value)
    assert isinstance(info.value, WorksiteInputError)


@pytest.mark.parametrize("profile", PROFILES, ids=lambda p: p.structure_key())
def test_the_parametric_form_is_the_profile_at_its_own_values(profile: PileProfile) -> None:
    # One formula over a parameter vector: with symbols for the values, substituted afterwards, it gives the
    # numeric profile (np.interp for the polyline) everywhere, the toe and beyond the last point included.
    values = ca.SX.sym("v", len(profile.parameter_values()))
    x = ca.SX.sym("x")
    f = ca.Function("h", [x, values], [profile.parametric_height_ca(x, ca.vertsplit(values))])
    symbolic = np.array([float(f(v, profile.parameter_values())) for v in XS])
    assert np.allclose(symbolic, profile.height_m(XS), rtol=0.0, atol=1e-12)
    assert len(profile.parameter_names()) == len(profile.parameter_values())


def test_polylines_of_one_point_count_share_a_structure_and_differ_in_values() -> None:
    a = PolylinePile((0.0, 1.0, 2.0), (0.0, 1.0, 2.0))  # one straight slope: no kink to skip
    b = PolylinePile((0.0, 0.5, 3.0), (0.0, 2.0, 1.5))
    assert a.structure_key() == b.structure_key() == "polyline/3"
    assert a.parameter_values() != b.parameter_values()
    assert PolylinePile((0.0, 1.0), (0.0, 1.0)).structure_key() != a.structure_key()
    assert StraightPile(math.radians(30.0)).structure_key() != StraightPile(math.radians(30.0), 2.0).structure_key()
