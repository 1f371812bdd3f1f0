"""``/api/v1/sites/{site_id}/scenarios`` and ``/api/v1/scenarios/{id}``: scenario documents.

The body is the same JSON as a CLI scenario file. It is checked as far as it can be without
solving (fields, machine model, payload, poses within the bounds) before it is stored. On a site
with a terrain, its poses must lie on the terrain's extent (422 with the pose and the extent); a
site with no terrain yet takes any pose.
"""

from __future__ import annotations

from fastapi import APIRouter, status
from sqlalchemy import select

from api_schemas.scenario import Scenario as ScenarioDocument
from api_schemas.scenario_resource import ScenarioPublic, ScenariosPublic
from backend.access import visible_scenario, visible_site
from backend.dependencies import CallerDep, RowId, SessionDep, require_write
from backend.errors import COMMON_ERRORS, WRITE_ERRORS
from backend.orm import Scenario
from backend.paging import LIST_RESPONSES, PageDep, paged
from backend.site_surfaces import latest_file
from worksite_engine import api

router = APIRouter(tags=["scenarios"])


def scenario_public(row: Scenario) -> ScenarioPublic:
    return ScenarioPublic(
        id=row.id, site_id=row.site_id, name=row.name, kind=row.kind, document=row.document, created_at=row.created_at
    )


@router.post(
    "/sites/{site_id}/scenarios",
    response_model=ScenarioPublic,
    status_code=status.HTTP_201_CREATED,
    operation_id="create_scenario",
    responses=WRITE_ERRORS,
)
def create_scenario(site_id: RowId, body: ScenarioDocument, session: SessionDep, caller: CallerDep) -> ScenarioPublic:
    site = visible_site(session, caller, site_id)
    require_write(caller)
    document = body.model_dump(mode="json")
    scenario = api.validate_scenario(document, source="the scenario")
    terrain_row = latest_file(session, site.id, "terrain")
    api.check_scenario_on_terrain(scenario, terrain_row.summary if terrain_row is not None else None)
    row = Scenario(site_id=site.id, name=scenario.name, kind=scenario.kind, document=document)
    session.add(row)
    session.commit()
    return scenario_public(row)


@router.get(
    "/sites/{site_id}/scenarios",
    response_model=ScenariosPublic,
    operation_id="list_site_scenarios",
    responses=LIST_RESPONSES,
)
def list_scenarios(site_id: RowId, session: SessionDep, caller: CallerDep, page: PageDep) -> ScenariosPublic:
    site = visible_site(session, caller, site_id)
    scenarios = paged(session, select(Scenario).where(Scenario.site_id == site.id), Scenario.id, page)
    return ScenariosPublic(**scenarios.fields([scenario_public(row) for row in scenarios.rows]))


@router.get(
    "/scenarios/{scenario_id}", response_model=ScenarioPublic, operation_id="get_scenario", responses=COMMON_ERRORS
)
def get_scenario(scenario_id: RowId, session: SessionDep, caller: CallerDep) -> ScenarioPublic:
    return scenario_public(visible_scenario(session, caller, scenario_id))
