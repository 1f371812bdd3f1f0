"""``/api/v1/sites/{site_id}/design`` and ``.../cutfill``: the design surface and the cut/fill against the terrain.

A design is compared with the site's latest terrain before it is stored: one that does not overlap
it is refused (422) with both extents, and nothing is kept. The cut/fill is computed from the
latest terrain and design on the cell size asked for, and served as JSON (volumes, the balance by
soil class, regions, a heatmap grid), CSV or GeoTIFF.
"""

from __future__ import annotations

from typing import Annotated, Any, Literal

from fastapi import APIRouter, File, Query, Response, UploadFile, status
from fastapi.responses import JSONResponse

from api_schemas.site_resource import SiteFilePublic
from backend.access import visible_site
from backend.dependencies import CallerDep, RowId, SessionDep, SettingsDep, require_write
from backend.downloads import content_disposition
from backend.errors import COMMON_ERRORS, ServiceError
from backend.file_store import FileStore
from backend.optional_fields import optional_form
from backend.routes.site_files import CRS_DESCRIPTION, UPLOAD_ERRORS, _store, decoded_limits, file_public, read_upload
from backend.site_surfaces import latest_file, latest_inputs, load_surface, projected_epsg
from worksite_engine import api
from worksite_engine.site.cut_fill_export import cut_fill_csv, cut_fill_geotiff

router = APIRouter(prefix="/sites/{site_id}", tags=["design and cut/fill"])


@router.post(
    "/design",
    response_model=SiteFilePublic,
    status_code=status.HTTP_201_CREATED,
    operation_id="upload_design",
    responses={**UPLOAD_ERRORS, 409: {"description": "the site has no terrain yet"}},
)
def upload_design(
    site_id: RowId,
    session: SessionDep,
    caller: CallerDep,
    settings: SettingsDep,
    file: Annotated[UploadFile, File(description="the design (target) surface, in a format the terrain upload takes")],
    surface_name: Annotated[
        str | None, optional_form(description="LandXML: the surface to use when there are several")
    ] = None,
    cell_size_m: Annotated[
        float | None, optional_form(gt=0, allow_inf_nan=False, description="height grids: cell size")
    ] = None,
    nodata: Annotated[float | None, optional_form(allow_inf_nan=False, description="grids: the no-data value")] = None,
    linear_unit: Annotated[
        str | None, optional_form(description="where the file does not say: meter, foot, USSurveyFoot")
    ] = None,
    crs: Annotated[str | None, optional_form(description=CRS_DESCRIPTION)] = None,
) -> SiteFilePublic:
    site = visible_site(session, caller, site_id)
    require_write(caller)
    upload = read_upload(file)
    terrain_row = latest_file(session, site.id, "terrain")
    if terrain_row is None:
        raise ServiceError(409, f"site {site.id} has no terrain yet: upload the terrain before its design")
    terrain = load_surface(settings.upload_dir, terrain_row, site)
    options: dict[str, Any] = {
        key: value
        for key, value in {
            "surface_name": surface_name,
            "cell_size_m": cell_size_m,
            "nodata": nodata,
            "linear_unit": linear_unit,
            "crs": crs,
        }.items()
        if value is not None
    }
    summary = api.summarize_design_upload(
        upload.filename,
        upload.data,
        options | {"site_crs": api.site_crs(site.crs)},
        terrain,
        limits=decoded_limits(settings),
    )
    summary["upload_options"] = options
    summary["compared_with_terrain_file_id"] = terrain_row.id
    store = FileStore(settings.upload_dir)
    return file_public(_store(session, store, site.id, "design", upload.filename, upload.data, upload.noted(summary)))


@router.get(
    "/cutfill",
    operation_id="get_cut_fill",
    responses={
        **COMMON_ERRORS,
        409: {"description": "the site has no terrain or no design yet"},
        200: {
            "description": "JSON (volumes, balance, regions, heatmap grid), or a CSV / GeoTIFF download",
            "content": {
                "application/json": {"schema": {"type": "object"}},
                "text/csv": {"schema": {"type": "string"}},
                "image/tiff": {"schema": {"type": "string", "format": "binary"}},
            },
        },
    },
)
def get_cut_fill(
    site_id: RowId,
    session: SessionDep,
    caller: CallerDep,
    settings: SettingsDep,
    cell_size_m: Annotated[float, Query(ge=0.1, le=100.0, allow_inf_nan=False)] = 1.0,
    tolerance_m: Annotated[float, Query(ge=0.0, le=10.0, allow_inf_nan=False)] = 0.05,
    format: Annotated[Literal["json", "csv", "geotiff"], Query()] = "json",
) -> Response:
    site = visible_site(session, caller, site_id)
    inputs = latest_inputs(session, settings.upload_dir, site, "to compute cut and fill")
    cut_fill, document = api.cut_fill_report(
        inputs.terrain, inputs.design, inputs.materials, cell_size_m=cell_size_m, tolerance_m=tolerance_m
    )
    name = f"site-{site.id}-cutfill"
    if format == "csv":
        return Response(
            cut_fill_csv(cut_fill),
            media_type="text/csv",
            headers={"Content-Disposition": content_disposition(f"{name}.csv")},
        )
    if format == "geotiff":
        return Response(
            cut_fill_geotiff(cut_fill, epsg_code=projected_epsg(site)),
            media_type="image/tiff",
            headers={"Content-Disposition": content_disposition(f"{name}.tif")},
        )
    document["site_id"] = site.id
    return JSONResponse(document)
