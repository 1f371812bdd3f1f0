"""A plan's figures depend on its inputs alone (issue 25): the same plan beside two busy processes, and
with its solves spread over two worker processes, gives the same cycles and cost as a quiet serial run."""

from __future__ import annotations

from concurrent.futures import ProcessPoolExecutor

from api_schemas.plan_request import PlanRequest
from tests.optimal_control.test_solve_determinism import busy_processes
from tests.scheduling.plan_factories import MOUND_SITE, plan_request_document
from worksite_engine import api
from worksite_engine.scheduling.cycle_costs import MemoryCycleCostStore


def _plan(executor: ProcessPoolExecutor | None = None) -> dict:
    request = PlanRequest.model_validate(plan_request_document(150.0, 1.0))
    document = api.plan(
        request, MOUND_SITE.terrain(), MOUND_SITE.design(), None, MemoryCycleCostStore(), executor=executor
    )
    assert document.status == "planned", document.message
    return document.model_dump(mode="json")


def _figures(document: dict) -> dict:
    """What a site manager and a vehicle get: every cycle row, the candidates' figures, goals and totals."""
    return {name: document[name] for name in ("cycles", "candidates", "goals", "totals", "simulation")}


def test_a_plan_solved_beside_two_busy_processes_and_on_two_workers_is_the_quiet_serial_plan() -> None:
    quiet = _figures(_plan())
    with busy_processes(2) as spinners, ProcessPoolExecutor(max_workers=2) as executor:
        loaded = _figures(_plan(executor))
        assert all(spinner.poll() is None for spinner in spinners), "the load was there throughout"
    assert loaded == quiet
