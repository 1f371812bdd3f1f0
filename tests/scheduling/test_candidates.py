"""Dig faces on a generated site, their cycle scenarios, and cycle costs from real solves kept by key."""

from __future__ import annotations

import math

import numpy as np
import pytest

from worksite_engine.api import solve_cost_group
from worksite_engine.scheduling.candidate_scenarios import CandidateSpec, cycle_scenario
from worksite_engine.scheduling.cycle_costs import MemoryCycleCostStore, cycle_key, solve_cycle_costs
from worksite_engine.scheduling.dig_faces import place_face, propose_face
from worksite_engine.scheduling.instance import DumpPoint, PlanInputError, Pose
from worksite_engine.site.cut_fill import compute_cut_fill, connected_regions, volumes
from worksite_engine.site.synthetic_site import Mound, SyntheticSite
from worksite_engine.site.terrain_surface import TerrainSurface


@pytest.fixture(scope="module")
def site():
    return SyntheticSite(80.0, 60.0, (Mound(40.0, 30.0, 6.0, 3.0),))


@pytest.fixture(scope="module")
def cut_fill(site):
    return compute_cut_fill(site.terrain(), site.design())


def test_the_mound_is_one_cut_region_holding_its_frustum(site, cut_fill) -> None:
    (region,) = connected_regions(cut_fill)
    assert region.kind == "cut"
    assert region.volume_m3 == pytest.approx(site.mounds[0].volume_m3, rel=0.01)
    assert volumes(cut_fill).fill_m3 == pytest.approx(0.0, abs=1e-9)


def test_a_face_on_the_west_side_faces_east_up_the_slope_and_retreats_with_the_volume(cut_fill) -> None:
    (region,) = connected_regions(cut_fill)
    mound_west_toe_x = 40.0 - (6.0 + 3.0 * 1.5)
    face = place_face(cut_fill, region, "W", mound_west_toe_x, 30.0, None)
    assert face.toe.heading_rad == pytest.approx(0.0, abs=0.05)  # uphill is east
    # The section rises at the heap's 1 : 1.5 slope to its 3 m crest.
    assert face.section_heights_m[4] == pytest.approx(2.0 / 1.5, abs=0.1)
    assert max(face.section_heights_m) == pytest.approx(3.0, abs=0.05)
    removed = 0.5 * face.width_m * face.height_m
    assert face.toe_after(removed).x_m == pytest.approx(face.toe.x_m + 0.5)
    assert face.advance_for(1e9) == face.max_advance_m


def test_a_face_on_flat_ground_is_refused_with_what_to_do(cut_fill) -> None:
    (region,) = connected_regions(cut_fill)
    with pytest.raises(PlanInputError, match="place the face where the cut is deeper"):
        place_face(cut_fill, region, "flat", 5.0, 5.0, math.pi)


def test_candidate_costs_come_from_verified_solves_and_are_not_solved_twice(cut_fill) -> None:
    (region,) = connected_regions(cut_fill)
    dump = DumpPoint("T1", Pose(0.0, 0.0, 0.0), "truck", truck_count=2, haul_rate_t_per_h=200.0)
    face = propose_face(cut_fill, region, "F1", [dump])
    heading = face.toe.heading_rad
    # The loader dumps 12 m back from the toe and 4 m aside, facing across its way out.
    truck = Pose(
        face.toe.x_m - 12 * math.cos(heading) + 4 * math.sin(heading),
        face.toe.y_m - 12 * math.sin(heading) - 4 * math.cos(heading),
        heading - math.pi / 2,
    )
    dump = DumpPoint("T1", truck, "truck", truck_count=2, haul_rate_t_per_h=200.0)
    specs = [CandidateSpec(face, dump, "reference-midsize", "gravel", "moist", removed) for removed in (0.0, 80.0)]
    scenarios = [cycle_scenario(spec) for spec in specs]
    assert scenarios[0].pile.profile == "polyline" and scenarios[0].payload_kg == 5000.0
    store = MemoryCycleCostStore()
    seen: list[tuple[int, int]] = []
    costs = solve_cycle_costs(
        scenarios, store, solve_cost_group, progress=lambda done, total: seen.append((done, total))
    )
    assert seen[-1] == (2, 2)
    first, advanced = (costs[cycle_key(s)] for s in scenarios)
    assert first.ok and advanced.ok, (first.message, advanced.message)
    assert first.solution is not None and first.solution["verification"]["passed"]
    assert first.cycle_time_s == pytest.approx(first.solution["cycle_time_s"])
    # The face retreated, the truck did not: the advanced cycle drives further.
    assert advanced.cycle_time_s > first.cycle_time_s
    again = solve_cycle_costs(scenarios, store, lambda group: pytest.fail("solved again"))
    assert again == costs


def test_saturated_ground_rolls_heavier_and_the_cycle_burns_more(cut_fill) -> None:
    (region,) = connected_regions(cut_fill)
    face = place_face(cut_fill, region, "W", 40.0 - (6.0 + 3.0 * 1.5), 30.0, 0.0)
    truck = Pose(face.toe.x_m - 14.0, face.toe.y_m + 4.0, -math.pi / 2)
    dump = DumpPoint("T1", truck, "truck", truck_count=2, haul_rate_t_per_h=200.0)
    firm, soft = (
        cycle_scenario(CandidateSpec(face, dump, "reference-midsize", "gravel", "moist", 0.0, ground))
        for ground in ("moist", "saturated")
    )
    assert firm.rolling_resistance is None and soft.rolling_resistance == pytest.approx(0.10)
    costs = solve_cycle_costs([firm, soft], MemoryCycleCostStore(), solve_cost_group)
    on_firm, on_soft = costs[cycle_key(firm)], costs[cycle_key(soft)]
    assert on_firm.ok and on_soft.ok, (on_firm.message, on_soft.message)
    assert on_soft.fuel_g > 1.05 * on_firm.fuel_g


def test_a_face_along_a_regions_arm_cannot_advance_off_the_region() -> None:
    # Issue 25's held-out gully: a face whose heading runs along one arm of a region was given the region's
    # whole length along that heading as its advance, and its advanced toes were priced off the cut.
    # An L-shaped cut 1 m deep in a hillside rising north at 15 %: a 30 x 6 m arm east-west, a 6 x 30 m
    # arm north-south. A face at the east end of the east-west arm, facing north (uphill), leaves the
    # region after 6 m, where the region reaches 30 m north.
    x, y = np.meshgrid(np.arange(40) + 0.5, 39.5 - np.arange(40))
    terrain = 100.0 + 0.15 * y
    in_l = ((x < 30) & (y < 6)) | ((x < 6) & (y < 30))
    surfaces = [TerrainSurface("synthetic", "meter", elevation_m=e, cell_size_m=1.0) for e in (terrain, terrain - in_l)]
    cut_fill = compute_cut_fill(*surfaces)
    (region,) = connected_regions(cut_fill)
    face = place_face(cut_fill, region, "arm", 28.5, 0.5, math.pi / 2)
    assert face.max_advance_m <= 6.0
    grid = cut_fill.grid
    for removed in (0.0, 0.5 * region.volume_m3, 1e9):
        toe = face.toe_after(removed)
        col = int((toe.x_m - grid.x0_m) // grid.cell_size_m)
        row = grid.row_count - 1 - int((toe.y_m - grid.y0_m) // grid.cell_size_m)
        assert region.cells[row, col], f"the toe at {removed:g} m3 left the region"


def test_a_proposed_face_digs_into_its_region(cut_fill) -> None:
    (region,) = connected_regions(cut_fill)
    dump = DumpPoint("T1", Pose(10.0, 30.0, 0.0), "truck", truck_count=2, haul_rate_t_per_h=200.0)
    face = propose_face(cut_fill, region, "F1", [dump])
    across_m = region.extent_m[2] - region.extent_m[0]
    assert face.max_advance_m >= 0.5 * (across_m - 1.0)  # at least half the region ahead of its toe
