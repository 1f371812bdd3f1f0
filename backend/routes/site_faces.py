"""``/api/v1/sites/{site_id}/faces/proposed``: the dig faces the planner would propose, for the plan form's map.

Computed from the latest terrain and design as a plan request with no faces would (decision #763);
nothing is stored. ``toward_x_m`` / ``toward_y_m`` put each face at its region's edge nearest that point.
"""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter

from api_schemas.face_proposal import FaceProposalPublic, FaceProposalsPublic
from backend.access import visible_site
from backend.dependencies import CallerDep, RowId, SessionDep, SettingsDep
from backend.errors import COMMON_ERRORS, ServiceError
from backend.optional_fields import optional_query
from backend.site_surfaces import latest_inputs
from worksite_engine import api

router = APIRouter(prefix="/sites/{site_id}", tags=["plans"])


@router.get(
    "/faces/proposed",
    response_model=FaceProposalsPublic,
    operation_id="get_proposed_faces",
    responses={**COMMON_ERRORS, 409: {"description": "the site has no terrain or no design yet"}},
)
def get_proposed_faces(
    site_id: RowId,
    session: SessionDep,
    caller: CallerDep,
    settings: SettingsDep,
    toward_x_m: Annotated[float | None, optional_query(allow_inf_nan=False, description="a point to face (m)")] = None,
    toward_y_m: Annotated[float | None, optional_query(allow_inf_nan=False, description="with toward_x_m (m)")] = None,
) -> FaceProposalsPublic:
    site = visible_site(session, caller, site_id)
    if (toward_x_m is None) != (toward_y_m is None):
        raise ServiceError(422, "give both toward_x_m and toward_y_m, or neither", "toward_x_m")
    inputs = latest_inputs(session, settings.upload_dir, site, "to have faces proposed")
    toward = None if toward_x_m is None or toward_y_m is None else (toward_x_m, toward_y_m)
    proposals = api.propose_faces(inputs.terrain, inputs.design, toward=toward)
    return FaceProposalsPublic(site_id=site.id, data=[FaceProposalPublic(**p) for p in proposals])
