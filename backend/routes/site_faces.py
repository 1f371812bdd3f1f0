"""``/api/v1/sites/{site_id}/faces/proposed``: the dig faces the planner would propose, for the plan form's map.

Computed from the latest terrain and design as a plan request with no faces would (decision #763);
nothing is stored.
"""

from __future__ import annotations

from fastapi import APIRouter

from api_schemas.face_proposal import FaceProposalPublic, FaceProposalsPublic
from backend.access import visible_site
from backend.dependencies import CallerDep, RowId, SessionDep, SettingsDep
from backend.errors import COMMON_ERRORS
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
    site_id: RowId, session: SessionDep, caller: CallerDep, settings: SettingsDep
) -> FaceProposalsPublic:
    site = visible_site(session, caller, site_id)
    inputs = latest_inputs(session, settings.upload_dir, site, "to have faces proposed")
    proposals = api.propose_faces(inputs.terrain, inputs.design)
    return FaceProposalsPublic(site_id=site.id, data=[FaceProposalPublic(**p) for p in proposals])
