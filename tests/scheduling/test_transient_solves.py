"""Only what the inputs decide is stored (issue 25, item 1): a solve the safety net stopped is not.

The safety net is made tiny through the candidate's solver settings, not by loading the machine: the
thing under test is what is stored and what is reported. The store is the CLI's, on real files.
"""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from tests.scheduling.plan_factories import MOUND_SITE, TOE_X_M, TOE_Y_M
from worksite_engine.api import solve_cost_group
from worksite_engine.errors import SolverTimeoutError, WorksiteInputError
from worksite_engine.scheduling import cycle_costs
from worksite_engine.scheduling.candidate_scenarios import CandidateSpec, cycle_scenario
from worksite_engine.scheduling.cycle_costs import (
    CycleCost,
    DirectoryCycleCostStore,
    cycle_key,
    solve_cycle_costs,
)
from worksite_engine.scheduling.dig_faces import place_face
from worksite_engine.scheduling.instance import DumpPoint, Pose
from worksite_engine.scheduling.shift_plan import check_no_safety_stop
from worksite_engine.site.cut_fill import compute_cut_fill, connected_regions

TINY_SAFETY_S = 1e-3  # far below one IPOPT iteration of the cycle


@pytest.fixture(scope="module")
def spec() -> CandidateSpec:
    cut_fill = compute_cut_fill(MOUND_SITE.terrain(), MOUND_SITE.design())
    (region,) = connected_regions(cut_fill)
    face = place_face(cut_fill, region, "W", TOE_X_M, TOE_Y_M, 0.0)
    truck = Pose(face.toe.x_m - 14.0, face.toe.y_m + 4.0, -math.pi / 2)
    dump = DumpPoint("T", truck, "truck", truck_count=2, haul_rate_t_per_h=200.0)
    return CandidateSpec(face, dump, "reference-midsize", "gravel", "moist", 40.0)


def test_the_safety_net_is_no_part_of_a_cycles_key_and_the_key_carries_the_model_version(spec, monkeypatch) -> None:
    plain, tiny = cycle_scenario(spec), cycle_scenario(spec, safety_wall_time_s=TINY_SAFETY_S)
    today = cycle_key(plain)
    # Version 1's stores hold wall-clock stops as if they were verdicts: none of their keys is asked again.
    monkeypatch.setattr(cycle_costs, "COST_MODEL_VERSION", "cycle-costs-1")
    assert cycle_key(plain) != today
    monkeypatch.undo()
    monkeypatch.setitem(cycle_costs.LADDER_BUDGETS, "warm_max_iterations", 10)
    assert cycle_key(plain) != today  # the ladder's budgets decide results too
    monkeypatch.undo()
    assert tiny.solver.max_wall_time_s == TINY_SAFETY_S != plain.solver.max_wall_time_s
    assert cycle_key(tiny) == cycle_key(plain)
    budget = cycle_scenario(spec).model_copy(update={"solver": plain.solver.model_copy(update={"max_iterations": 400})})
    assert cycle_key(budget) != cycle_key(plain)  # an iteration budget decides the result: it is keyed


def test_a_solve_the_safety_net_stops_is_not_stored_and_the_next_run_solves_it(spec, tmp_path: Path) -> None:
    store = DirectoryCycleCostStore(tmp_path / "cycle_costs")
    stopped_scenario = cycle_scenario(spec, safety_wall_time_s=TINY_SAFETY_S)
    key = cycle_key(stopped_scenario)
    (stopped,) = solve_cycle_costs([stopped_scenario], store, solve_cost_group).values()
    assert stopped.transient and not stopped.ok and stopped.solution is None
    assert "safety limit" in stopped.message, stopped.message
    assert store.get(key) is None and not list(store.directory.iterdir()), "nothing of the stop is stored"
    with pytest.raises(SolverTimeoutError, match="stopped by its wall-clock safety limit on 1 of 1") as raised:
        check_no_safety_stop([spec], [stopped])
    assert not isinstance(raised.value, WorksiteInputError)  # the solver's failure, never the input's
    assert "add candidates" not in str(raised.value)

    (solved,) = solve_cycle_costs([cycle_scenario(spec)], store, solve_cost_group).values()
    assert solved.ok and not solved.transient, solved.message
    assert store.get(key) == solved  # stored under the same key, and read back whole from its file


def test_a_structural_verdict_is_stored_and_read_back(tmp_path: Path) -> None:
    store = DirectoryCycleCostStore(tmp_path)
    verdict = CycleCost(
        "k", "failed", "the optimizer did not converge within its iteration budget", None, None, 9.0, None
    )
    store.put(verdict)
    assert store.get("k") == verdict and not verdict.transient
    old = {name: value for name, value in verdict.as_dict().items() if name != "transient"}
    assert CycleCost.from_dict(old) == verdict  # a document written before the field existed still reads
