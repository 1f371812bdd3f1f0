"""``/api/v1/me``: the calling key's role and sites (the dashboard hides what the key cannot do)."""

from __future__ import annotations

from fastapi import APIRouter

from api_schemas.caller_resource import CallerPublic
from backend.dependencies import CallerDep
from backend.errors import COMMON_ERRORS

router = APIRouter(tags=["access"])


@router.get("/me", response_model=CallerPublic, operation_id="get_me", responses=COMMON_ERRORS)
def get_me(caller: CallerDep) -> CallerPublic:
    site_ids = sorted(caller.site_ids) if caller.site_ids is not None else None
    return CallerPublic(key_id=caller.key_id, role=caller.role, can_write=caller.can_write, site_ids=site_ids)
