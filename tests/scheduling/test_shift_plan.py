"""A whole shift plan on a generated site with real cycle solves: links, sums, infeasibility, refusals."""

from __future__ import annotations

import numpy as np
import pytest

from api_schemas.plan_request import PlanRequest
from tests.scheduling.plan_factories import MOUND_SITE, plan_request_document
from worksite_engine import api
from worksite_engine.scheduling.cycle_costs import MemoryCycleCostStore
from worksite_engine.scheduling.instance import PlanInputError
from worksite_engine.scheduling.plan_exports import vehicle_trajectory

SITE = MOUND_SITE


def request(tonnes: float = 150.0, shift_h: float = 1.0) -> PlanRequest:
    return PlanRequest.model_validate(plan_request_document(tonnes, shift_h))


@pytest.fixture(scope="module")
def store() -> MemoryCycleCostStore:
    return MemoryCycleCostStore()


@pytest.fixture(scope="module")
def planned(store):
    return api.plan(request(), SITE.terrain(), SITE.design(), None, store)


def test_every_cycle_links_to_a_verified_optimized_trajectory(planned, store) -> None:
    assert planned.status == "planned", planned.message
    assert planned.cycles, "the plan runs cycles"
    for cycle in planned.cycles:
        cost = store.get(cycle.trajectory_key)
        assert cost is not None and cost.ok and cost.solution is not None
        assert cost.solution["verification"]["passed"]
        assert cost.solution["trajectory"]["x_m"], "the linked solution carries its trajectory"


def test_the_plans_money_and_tonnes_are_the_sums_of_its_rows(planned) -> None:
    totals = planned.totals
    assert totals is not None
    assert totals.tonnes == pytest.approx(sum(c.tonnes for c in planned.cycles))
    assert totals.cycle_cost == pytest.approx(sum(c.cost for c in planned.cycles))
    assert totals.cost == pytest.approx(sum(v.cost for v in planned.vehicles))
    assert totals.tonnes >= 150.0
    assert planned.goals[0].tonnes_planned >= 150.0
    assert "control" in planned.fuel_model and planned.fuel_note


def test_rows_last_their_cycle_time_and_the_trajectory_file_runs_forward(planned, store) -> None:
    for row in planned.cycles:
        assert row.end_s - row.start_s == pytest.approx(row.cycle_time_s, abs=1e-9)
    solutions = {c.trajectory_key: store.get(c.trajectory_key).solution for c in planned.cycles}
    times = np.array(vehicle_trajectory(planned, planned.vehicles[0].vehicle_id, solutions)["t_s"])
    assert times.size > 0 and np.all(np.diff(times) > 0.0)  # real solves: six stages joined end to end
    assert times[-1] == pytest.approx(planned.cycles[-1].end_s)


def test_the_face_advances_and_the_interpolation_is_checked_against_a_direct_solve(planned) -> None:
    first, last = planned.cycles[0], planned.cycles[-1]
    assert last.dig_pose.x_m > first.dig_pose.x_m  # the toe moved into the mound as it was dug
    check = planned.interpolation_check
    assert check["points"], "a held-out advance point was solved directly"
    assert check["max_time_error"] <= 0.03 and check["max_fuel_error"] <= 0.03


def test_the_simulation_plays_the_plan_and_three_baselines(planned) -> None:
    policies = {p.policy for p in planned.simulation}
    assert {"plan", "nearest_face", "shortest_queue", "fixed_assignment"} <= policies
    simulated = next(p for p in planned.simulation if p.policy == "plan")
    assert simulated.tonnes >= 0.9 * planned.totals.tonnes


def test_a_shift_too_short_is_an_infeasible_plan_with_its_reason(store) -> None:
    document = api.plan(request(tonnes=600.0, shift_h=0.25), SITE.terrain(), SITE.design(), None, store)
    assert document.status == "infeasible"
    assert document.infeasibility is not None
    assert "shift" in document.infeasibility.sentence or "loader" in document.infeasibility.sentence
    assert document.cycles == [] and document.totals is None


def test_a_goal_larger_than_its_region_is_refused_before_any_solve() -> None:
    with pytest.raises(PlanInputError, match="cut region C1 holds"):
        api.check_plan_request(request(tonnes=50_000.0), SITE.terrain(), SITE.design(), None)


def test_an_unknown_machine_is_refused_naming_the_known_ones() -> None:
    bad = PlanRequest.model_validate(
        {**request().model_dump(), "fleet": [{"machine_model": "tonka", "count": 1, "machine_rate_per_h": 1}]}
    )
    with pytest.raises(api.WorksiteInputError, match="tonka"):
        api.check_plan_request(bad, SITE.terrain(), SITE.design(), None)
