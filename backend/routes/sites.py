"""``/api/v1/sites``: create and read sites."""

from __future__ import annotations

from fastapi import APIRouter, status
from sqlalchemy import func, select
from sqlalchemy.orm import Session

from api_schemas.site_resource import SiteCreate, SiteCrsSpec, SitePublic, SitesPublic
from backend.access import visible_site
from backend.dependencies import CallerDep, RowId, SessionDep, require_write
from backend.errors import COMMON_ERRORS, WRITE_ERRORS
from backend.orm import Site, SiteFile
from backend.paging import LIST_RESPONSES, PageDep, paged
from worksite_engine import api

router = APIRouter(prefix="/sites", tags=["sites"])


def _latest_file(session: Session, site_id: int, kind: str) -> int | None:
    return session.scalar(select(func.max(SiteFile.id)).where(SiteFile.site_id == site_id, SiteFile.kind == kind))


def site_public(session: Session, site: Site) -> SitePublic:
    return SitePublic(
        id=site.id,
        name=site.name,
        origin_x_m=site.origin_x_m,
        origin_y_m=site.origin_y_m,
        origin_elevation_m=site.origin_elevation_m,
        notes=site.notes,
        crs=SiteCrsSpec.model_validate(site.crs) if site.crs is not None else None,
        crs_description=api.site_crs(site.crs).describe(),
        created_at=site.created_at,
        terrain_file_id=_latest_file(session, site.id, "terrain"),
        material_file_id=_latest_file(session, site.id, "materials"),
        design_file_id=_latest_file(session, site.id, "design"),
    )


@router.get("", response_model=SitesPublic, operation_id="list_sites", responses=LIST_RESPONSES)
def list_sites(session: SessionDep, caller: CallerDep, page: PageDep) -> SitesPublic:
    query = select(Site)
    if caller.site_ids is not None:
        query = query.where(Site.id.in_(caller.site_ids))
    sites = paged(session, query, Site.id, page)
    return SitesPublic(**sites.fields([site_public(session, site) for site in sites.rows]))


@router.post(
    "",
    response_model=SitePublic,
    status_code=status.HTTP_201_CREATED,
    operation_id="create_site",
    responses=WRITE_ERRORS,
)
def create_site(body: SiteCreate, session: SessionDep, caller: CallerDep) -> SitePublic:
    require_write(caller)
    api.site_crs(body.crs)  # refuses an unknown or unusable CRS (422) before anything is stored
    site = Site(**body.model_dump(), owner_key_id=caller.key_id)
    session.add(site)
    session.commit()
    return site_public(session, site)


@router.get("/{site_id}", response_model=SitePublic, operation_id="get_site", responses=COMMON_ERRORS)
def get_site(site_id: RowId, session: SessionDep, caller: CallerDep) -> SitePublic:
    return site_public(session, visible_site(session, caller, site_id))
