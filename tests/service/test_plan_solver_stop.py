"""A plan job whose solves the optimizer's wall-clock safety net stops (issue 25, item 1), on SQLite and
PostgreSQL: the job fails with the solver's reason, never as bad input, and nothing of it is stored.

The safety net is set tiny through the service's settings (``WORKSITE_SOLVE_SAFETY_WALL_TIME_S``)
rather than by loading the machine: the thing under test is how the stop is stored and reported.
"""

from __future__ import annotations

from pathlib import Path

from fastapi.testclient import TestClient
from sqlalchemy import func, select

from api_schemas.common import Solver
from backend.app import create_app
from backend.orm import CycleCostRow
from tests.service.conftest import Service, make_settings
from tests.service.test_plans import plan_body, site_with_surfaces
from worksite_engine.optimal_control.problem import SAFETY_WALL_TIME_S


def test_a_plan_job_the_safety_net_stops_fails_with_the_solvers_reason_and_stores_nothing(
    tmp_path: Path, database_url: str
) -> None:
    keys: list[str] = []
    settings = make_settings(
        tmp_path / "data", database_url, workers=1, job_poll_interval_s=0.05, solve_safety_wall_time_s=0.001
    )
    with TestClient(create_app(settings, announce=keys.append)) as client:
        service = Service(client, keys[0], settings)
        site_id = site_with_surfaces(service)
        created = service.post(f"/api/v1/sites/{site_id}/plans", json=plan_body())
        assert created.status_code == 202, created.text
        job = service.wait_for_job(f"/api/v1/jobs/{created.json()['job_id']}", timeout_s=240)
        assert job["status"] == "failed", job
        message = job["message"]
        assert message.startswith("the optimizer failed: the optimizer was stopped by its wall-clock safety limit")
        assert "too busy" in message and "cannot be made" not in message and "add candidates" not in message
        assert service.get(f"/api/v1/plans/{job['plan_id']}").json()["summary"] is None
        with client.app.state.sessions() as session:  # type: ignore[attr-defined]
            assert session.scalar(select(func.count()).select_from(CycleCostRow)) == 0


def test_the_safety_nets_default_is_the_same_in_the_settings_the_wire_and_the_engine(tmp_path: Path) -> None:
    assert make_settings(tmp_path, "").solve_safety_wall_time_s == SAFETY_WALL_TIME_S == Solver().max_wall_time_s
