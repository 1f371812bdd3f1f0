"""A loader that loads faster than its trucks haul: the plan waits for trucks, and pays for it.

The probe's case on the held-out site's first mound: 1 face, 1 truck stand, 1 loader, a 1.5 h shift
in 0.5 h blocks, a 120 t goal. With 2 trucks hauling 150 or 300 t/h the stand, not the loader, sets
the pace; with 8 trucks at 2000 t/h the loader does. In every case the plan's money is its replay
on the plan's clock within the stated 2 %, each goal within 3 %, and, with no variation at all,
the replay waits for trucks exactly as long as the plan does (one set of truck rules, two clocks).
Cycle figures come from the closed-form stand-in for the optimizer (``closed_form_cycles.py``).
"""

from __future__ import annotations

import math

import pytest

from api_schemas.plan_document import PlanDocument
from api_schemas.plan_request import PlanRequest
from benchmarks.planning_site import mound_regions
from tests.scheduling.closed_form_cycles import HELD_OUT_SITE, closed_form_group
from worksite_engine.scheduling.cycle_costs import MemoryCycleCostStore
from worksite_engine.scheduling.instance import TRUCK_PAYLOAD_KG, DumpPoint, Pose
from worksite_engine.scheduling.shift_plan import plan_shift
from worksite_engine.scheduling.shift_simulation import PLAN
from worksite_engine.scheduling.truck_pacing import TruckPacer

SHIFT_H = 1.5
GOAL_T = 120.0
MONEY_TOLERANCE = 0.02  # test_plan_time.py's: cycle times vary (CV 0.1), so a release moves by a cycle or two
GOAL_TOLERANCE = 0.03


def one_loader_request(truck_count: int, haul_rate_t_per_h: float, goal_t: float = GOAL_T) -> PlanRequest:
    mound = HELD_OUT_SITE.mounds[0]
    toe_x = mound.centre_x_m - mound.base_half_width_m
    return PlanRequest.model_validate(
        {
            "name": "one loader, one truck stand",
            "faces": [{"face_id": "F1", "x_m": toe_x, "y_m": mound.centre_y_m, "heading_rad": 0.0}],
            "dumps": [
                {
                    "dump_id": "T1",
                    "kind": "truck",
                    "x_m": toe_x - 14.0,
                    "y_m": mound.centre_y_m + 3.0,
                    "heading_rad": -math.pi / 2,
                    "truck_count": truck_count,
                    "haul_rate_t_per_h": haul_rate_t_per_h,
                }
            ],
            "goals": [
                {"goal_id": "G1", "region_id": mound_regions(HELD_OUT_SITE)[0], "dump_ids": ["T1"], "tonnes": goal_t}
            ],
            "fleet": [
                {"machine_model": "reference-midsize", "count": 1, "machine_rate_per_h": 95, "operator_rate_per_h": 45}
            ],
            "shift": {"shift_length_h": SHIFT_H, "block_length_h": 0.5},
            "options": {"advance_points": 3},
        }
    )


@pytest.fixture(scope="module")
def store() -> MemoryCycleCostStore:
    return MemoryCycleCostStore()


def plan(request: PlanRequest, store: MemoryCycleCostStore) -> PlanDocument:
    return plan_shift(request, HELD_OUT_SITE.terrain(), HELD_OUT_SITE.design(), None, store, closed_form_group)


def loading_rate_t_per_h(document: PlanDocument) -> float:
    return sum(c.tonnes for c in document.cycles) / (sum(c.cycle_time_s for c in document.cycles) / 3600.0)


@pytest.mark.parametrize(("truck_count", "haul_rate_t_per_h"), [(2, 150.0), (2, 300.0), (8, 2000.0)])
def test_the_plans_money_is_its_plan_clock_replay_whether_trucks_or_the_loader_set_the_pace(
    truck_count: int, haul_rate_t_per_h: float, store
) -> None:
    document = plan(one_loader_request(truck_count, haul_rate_t_per_h), store)
    assert document.status == "planned", document.message
    truck_bound = haul_rate_t_per_h < loading_rate_t_per_h(document)
    assert truck_bound == (haul_rate_t_per_h <= 300.0)  # the case is what it says
    totals = document.totals
    assert totals is not None and totals.paid_hours is not None
    replay = next(p for p in document.simulation if p.policy == PLAN)
    assert replay.cost == pytest.approx(totals.cost, rel=MONEY_TOLERANCE)
    assert replay.paid_hours == pytest.approx(totals.paid_hours, rel=MONEY_TOLERANCE)
    for goal in document.goals:
        assert replay.tonnes_by_goal[goal.goal_id] == pytest.approx(goal.tonnes_planned, rel=GOAL_TOLERANCE)
        assert replay.tonnes_by_goal[goal.goal_id] >= (1.0 - GOAL_TOLERANCE) * goal.tonnes_asked
    (vehicle,) = document.vehicles
    if truck_bound:  # the plan holds the loader for trucks, and pays those hours
        assert vehicle.wait_hours > 0.0
        assert totals.wait_cost is not None and totals.wait_cost > 0.0


def test_with_no_variation_the_replay_waits_for_trucks_exactly_as_the_plan_does(store) -> None:
    request = one_loader_request(2, 150.0)
    request = request.model_copy(update={"options": request.options.model_copy(update={"cycle_time_cv": 0.0})})
    document = plan(request, store)
    assert document.status == "planned", document.message
    (vehicle,) = document.vehicles
    replay = next(p for p in document.simulation if p.policy == PLAN)
    # Trip times still vary in the replay (TRUCK_TRIP_CV): within 2 % all the same, and never a wait the
    # plan does not pay beyond that.
    assert replay.paid_hours == pytest.approx(vehicle.paid_hours, rel=MONEY_TOLERANCE)
    assert replay.cost == pytest.approx(document.totals.cost, rel=MONEY_TOLERANCE)


def test_the_pacer_hauls_at_the_stands_rate_and_no_faster() -> None:
    """Buckets offered without pause: over many rounds the trucks take count x payload per round."""
    dump = DumpPoint("T1", Pose(0.0, 0.0, 0.0), "truck", truck_count=2, haul_rate_t_per_h=300.0)
    pacer = TruckPacer(dump, TRUCK_PAYLOAD_KG)
    bucket_kg, cycle_s = 7_000.0, 30.0  # 4 buckets fill a truck; the loader alone would do 840 t/h
    now_s, loaded_kg = 0.0, 0.0
    while now_s < 10.0 * 3600.0:
        into_s = pacer.dump_s(now_s + cycle_s, bucket_kg)
        assert into_s is not None and into_s >= now_s + cycle_s
        now_s, loaded_kg = into_s, loaded_kg + bucket_kg
    assert loaded_kg / 1000.0 / (now_s / 3600.0) == pytest.approx(300.0, rel=0.01)


def test_a_goal_neither_trucks_nor_the_loader_could_move_names_the_loaders_limit_too(store) -> None:
    """The probe's second case: trucks short, and the one loader could not load the goal in the shift either."""
    document = plan(one_loader_request(2, 300.0, goal_t=2000.0), store)
    assert document.status == "infeasible" and document.infeasibility is not None
    assert document.infeasibility.kind == "truck_haul"
    # Independent bound: the loader at its quickest priced cycle, without a pause, for the whole shift.
    quickest_t_per_h = max(
        c.payload_kg / 1000.0 / (min(c.cycle_time_s) / 3600.0) for c in document.candidates if c.status == "priced"
    )
    loader_t = SHIFT_H * quickest_t_per_h
    assert loader_t < 2000.0
    sentence = document.infeasibility.sentence
    assert "add trucks (about" in sentence
    assert f"the loaders could load at most about {loader_t:,.0f} t in the {SHIFT_H:g} h shift" in sentence
    # It is a bound: with trucks enough, a feasible plan moves no more.
    ample = plan(one_loader_request(8, 2000.0, goal_t=0.85 * loader_t), store)
    assert ample.status == "planned", ample.message
    assert sum(c.tonnes for c in ample.cycles) <= loader_t + 1e-6
