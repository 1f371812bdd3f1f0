"""A plan holds together in time and money, on a held-out site of 5 loaders, 3 faces and 3 truck stands.

The checks are independent of the code under test: a row's time is read again from its candidate's
advance table at the face's advance recounted from the rows themselves; blocks are cut from the
shift's clock; trajectory files are read as a consumer would; the simulation and the cost-limit
diagnosis are compared with the plan's own figures. Cycle figures come from a closed-form stand-in
for the optimizer (``closed_form_cycles.py``), steep along the face's advance, so each plan is cheap.
"""

from __future__ import annotations

import re

import numpy as np
import pytest

from api_schemas.plan_document import PlanDocument
from api_schemas.plan_request import PlanRequest
from tests.scheduling.closed_form_cycles import HELD_OUT_SITE, SHIFT_H, closed_form_group, held_out_request
from worksite_engine.scheduling.cycle_costs import MemoryCycleCostStore
from worksite_engine.scheduling.plan_exports import vehicle_trajectory
from worksite_engine.scheduling.shift_plan import plan_shift
from worksite_engine.scheduling.shift_simulation import PLAN, PLAN_EARLY_START

GOALS_T = (1350.0, 1250.0, 1050.0)  # about 90 % of what the three faces allow in the 4 h shift
# Like for like, the plan's money and its replay on the plan's clock at the default variation:
# cycle times vary (CV 0.1) and trucks come and go, so a vehicle's release moves by a cycle or two.
MONEY_TOLERANCE = 0.02


@pytest.fixture(scope="module")
def store() -> MemoryCycleCostStore:
    return MemoryCycleCostStore()


def plan(request: PlanRequest, store: MemoryCycleCostStore) -> PlanDocument:
    return plan_shift(request, HELD_OUT_SITE.terrain(), HELD_OUT_SITE.design(), None, store, closed_form_group)


@pytest.fixture(scope="module")
def planned(store) -> PlanDocument:
    document = plan(held_out_request(GOALS_T), store)
    assert document.status == "planned", document.message
    return document


def test_the_plan_uses_the_held_out_site_and_its_faces_advance(planned) -> None:
    assert len(planned.faces) == 3 and len(planned.dumps) == 3
    assert {c.machine_model for c in planned.candidates} == {"reference-midsize", "large-30t"}
    times = [c.cycle_time_s for c in planned.cycles]
    assert max(times) - min(times) > 15.0  # the advance moves cycle times by more than the 17.6 s gap


def test_a_rows_duration_is_its_cycle_time_at_its_faces_advance(planned) -> None:
    tables = {c.candidate_id: c for c in planned.candidates}
    tonnes_at = {f.face_id: sum(c.tonnes for c in planned.cycles if c.face_id == f.face_id) for f in planned.faces}
    m3_per_t = {f.face_id: f.planned_bank_m3 / tonnes_at[f.face_id] for f in planned.faces if tonnes_at[f.face_id]}
    dug = dict.fromkeys(tonnes_at, 0.0)
    for row in sorted(planned.cycles, key=lambda c: c.start_s):
        assert row.end_s - row.start_s == pytest.approx(row.cycle_time_s, abs=1e-9)
        assert row.removed_bank_m3 == pytest.approx(dug[row.face_id], abs=1e-6)
        table = tables[row.candidate_id]
        assert row.cycle_time_s == pytest.approx(np.interp(dug[row.face_id], table.removed_bank_m3, table.cycle_time_s))
        assert row.fuel_g == pytest.approx(np.interp(dug[row.face_id], table.removed_bank_m3, table.fuel_g))
        dug[row.face_id] += row.tonnes * m3_per_t[row.face_id]


def test_a_vehicles_timeline_is_its_rows_and_its_cycles_fit_their_blocks(planned) -> None:
    block_s = planned.allocation["block_length_h"] * 3600.0
    for vehicle in planned.vehicles:
        rows = [c for c in planned.cycles if c.vehicle_id == vehicle.vehicle_id]
        events = [e for e in vehicle.events if e.kind == "cycle"]
        assert [(e.start_s, e.end_s) for e in events] == [(c.start_s, c.end_s) for c in rows]
        work = [e for e in vehicle.events if e.kind != "wait"]
        for event in work:
            block = int(event.start_s // block_s + 1e-9)
            assert event.end_s <= (block + 1) * block_s + 1e-6, (vehicle.vehicle_id, block, event)
        for before, after in zip(vehicle.events, vehicle.events[1:], strict=False):
            assert after.start_s >= before.end_s - 1e-9
        assert all(e.end_s <= SHIFT_H * 3600.0 + 1e-6 for e in vehicle.events)


def test_trajectory_files_run_forward_in_time(planned, store) -> None:
    solutions = {c.trajectory_key: store.get(c.trajectory_key).solution for c in planned.cycles}
    for vehicle in planned.vehicles:
        columns = vehicle_trajectory(planned, vehicle.vehicle_id, solutions)
        times = np.array(columns["t_s"])
        if vehicle.cycle_count == 0:
            assert times.size == 0
            continue
        assert np.all(np.diff(times) > 0.0), vehicle.vehicle_id
        rows = [c for c in planned.cycles if c.vehicle_id == vehicle.vehicle_id]
        cycle_of = np.array(columns["cycle"])
        for row in rows:
            mine = times[cycle_of == row.order]
            assert mine[0] >= row.start_s - 1e-9 and mine[-1] <= row.end_s + 1e-9


def test_the_simulation_replays_the_plan_on_its_clock_within_3_percent_of_each_goal(planned) -> None:
    policies = {p.policy: p for p in planned.simulation}
    assert {PLAN, PLAN_EARLY_START, "nearest_face", "shortest_queue", "fixed_assignment"} <= set(policies)
    replay = policies[PLAN]
    for goal in planned.goals:
        assert goal.tonnes_simulated == pytest.approx(replay.tonnes_by_goal[goal.goal_id])
        assert replay.tonnes_by_goal[goal.goal_id] >= 0.97 * goal.tonnes_asked
        assert replay.tonnes_by_goal[goal.goal_id] == pytest.approx(goal.tonnes_planned, rel=0.03)


def test_the_plans_money_matches_the_simulations_like_for_like(planned) -> None:
    totals = planned.totals
    assert totals is not None and totals.wait_cost is not None and totals.paid_hours is not None
    assert totals.cost == pytest.approx(totals.cycle_cost + totals.move_cost + totals.wait_cost)
    assert totals.cost == pytest.approx(sum(v.cost for v in planned.vehicles))
    for vehicle in planned.vehicles:
        release_h = vehicle.events[-1].end_s / 3600.0 if vehicle.events else 0.0
        assert vehicle.paid_hours == pytest.approx(release_h)
        assert vehicle.wait_hours == pytest.approx(release_h - vehicle.cycle_hours - vehicle.move_hours)
    replay = next(p for p in planned.simulation if p.policy == PLAN)
    assert replay.planned_cost == pytest.approx(totals.cost, rel=1e-9)  # one rule, two clocks
    assert replay.cost == pytest.approx(totals.cost, rel=MONEY_TOLERANCE)
    assert replay.paid_hours == pytest.approx(totals.paid_hours, rel=MONEY_TOLERANCE)
    assert replay.hours_cost + replay.fuel_cost == pytest.approx(replay.cost)


def test_the_cost_limit_sentence_prices_the_final_allocation(planned, store) -> None:
    final_cost = planned.allocation["cost"]
    refused = plan(held_out_request(GOALS_T, max_cost=0.98 * final_cost), store)
    assert refused.status == "infeasible" and refused.infeasibility is not None
    assert refused.infeasibility.kind == "cost"
    least = 0.98 * final_cost + refused.infeasibility.shortfall
    # The unlimited plan is within HiGHS's 1 % of the cheapest; the diagnosis's bound within 0.01 %.
    assert final_cost * (1.0 - 0.0101) <= least <= final_cost * (1.0 + 1e-6)
    assert f"cost at least {least:,.0f} EUR" in refused.infeasibility.sentence
    allowed = plan(held_out_request(GOALS_T, max_cost=1.01 * final_cost), store)
    assert allowed.status == "planned", allowed.message
    assert allowed.allocation["cost"] <= 1.01 * final_cost + 1e-6


def shared_stand_request() -> PlanRequest:
    """Every goal to T1, whose trucks haul far too little: the relaxation may give one goal no haul at all."""
    request = held_out_request(GOALS_T, haul_rate_t_per_h=150.0)
    return request.model_copy(update={"goals": [g.model_copy(update={"dump_ids": ["T1"]}) for g in request.goals]})


@pytest.mark.parametrize(
    ("case", "kind"),
    [
        ("shared truck stand", "truck_haul"),
        ("shift too short", "hours"),
        ("cost limit", "cost"),
    ],
)
def test_an_infeasible_plans_sentence_is_finite_and_said_once(case: str, kind: str, store) -> None:
    requests = {
        "shared truck stand": shared_stand_request,
        "shift too short": lambda: held_out_request(tuple(2.0 * t for t in GOALS_T)),
        "cost limit": lambda: held_out_request(GOALS_T, max_cost=100.0),
    }
    document = plan(requests[case](), store)
    assert document.status == "infeasible" and document.infeasibility is not None
    assert document.infeasibility.kind == kind
    sentence = document.infeasibility.sentence
    assert not re.search(r"\b(inf|nan)\b", sentence, re.IGNORECASE), sentence
    assert sentence not in document.message and document.message
    assert not re.search(r"\b(inf|nan)\b", document.message, re.IGNORECASE)
    # The sentence is said once: no clause of it is repeated.
    clauses = [c.strip() for c in re.split(r"[;:]", sentence) if c.strip()]
    assert len(clauses) == len(set(clauses)), sentence
