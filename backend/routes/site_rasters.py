"""``/api/v1/sites/{site_id}/rasters``: the latest terrain's elevation and soil classes, as the site map draws them."""

from __future__ import annotations

from fastapi import APIRouter

from api_schemas.site_raster_resource import SiteRastersPublic
from backend.access import visible_site
from backend.dependencies import CallerDep, RowId, SessionDep, SettingsDep
from backend.errors import COMMON_ERRORS, ServiceError
from backend.site_surfaces import latest_file, load_materials, load_surface
from worksite_engine.site.site_rasters import site_rasters

router = APIRouter(prefix="/sites/{site_id}", tags=["site files"])


@router.get(
    "/rasters",
    response_model=SiteRastersPublic,
    operation_id="get_site_rasters",
    responses={**COMMON_ERRORS, 409: {"description": "the site has no terrain yet"}},
)
def get_site_rasters(
    site_id: RowId, session: SessionDep, caller: CallerDep, settings: SettingsDep
) -> SiteRastersPublic:
    site = visible_site(session, caller, site_id)
    terrain_row = latest_file(session, site.id, "terrain")
    if terrain_row is None:
        raise ServiceError(409, f"site {site.id} has no terrain yet: upload one to see its map")
    material_row = latest_file(session, site.id, "materials")
    terrain = load_surface(settings.upload_dir, terrain_row, site)
    materials = load_materials(settings.upload_dir, material_row, site) if material_row is not None else None
    grids = site_rasters(terrain, materials)
    return SiteRastersPublic(
        site_id=site.id,
        terrain_file_id=terrain_row.id,
        material_file_id=material_row.id if material_row is not None else None,
        **grids,
    )
