"""``/api/v1/sites/{site_id}/terrain``, ``.../materials`` and ``.../files``: uploads and their summaries.

Each upload is parsed completely before anything is stored; a file that fails is refused with
the engine's sentence (and its line or field) and leaves nothing behind. The routes are plain
functions, so FastAPI runs them in its thread pool: parsing a large file (seconds of CPU) and the
database work stay off the event loop that serves every other request.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass
from typing import Annotated, Any

from fastapi import APIRouter, File, UploadFile, status
from fastapi.responses import FileResponse
from sqlalchemy import select
from sqlalchemy.orm import Session

from api_schemas.http_errors import ErrorPublic
from api_schemas.site_resource import SiteFilePublic, SiteFilesPublic
from backend.access import visible_site
from backend.dependencies import CallerDep, RowId, SessionDep, SettingsDep, require_write
from backend.downloads import content_disposition
from backend.errors import COMMON_ERRORS, WRITE_ERRORS, ServiceError, not_found
from backend.file_names import normalized_filename
from backend.file_store import FileStore
from backend.optional_fields import optional_form
from backend.orm import SiteFile
from backend.paging import LIST_RESPONSES, PageDep, paged
from backend.settings import Settings
from worksite_engine import api

router = APIRouter(prefix="/sites/{site_id}", tags=["site files"])
CRS_DESCRIPTION = (
    "where the file declares no CRS: its CRS (EPSG:32632, ...), or 'site' if it is in site coordinates; "
    "it is transformed into the site's CRS"
)
UPLOAD_ERRORS: dict[int | str, dict[str, Any]] = {
    **WRITE_ERRORS,
    413: {
        "model": ErrorPublic,
        "description": "the file, as sent or once decoded (cells, points, faces), is larger than the service's limit",
    },
}


def file_public(row: SiteFile) -> SiteFilePublic:
    return SiteFilePublic(
        id=row.id,
        site_id=row.site_id,
        kind=row.kind,  # type: ignore[arg-type]
        filename=row.filename,
        size_bytes=row.size_bytes,
        sha256=row.sha256,
        summary=row.summary,
        created_at=row.created_at,
    )


def decoded_limits(settings: Settings) -> api.DecodedSizeLimits:
    """The most cells, points and faces one upload may decode to (WORKSITE_MAX_UPLOAD_CELLS, ...)."""
    return api.DecodedSizeLimits(
        max_cells=settings.max_upload_cells,
        max_points=settings.max_upload_points,
        max_faces=settings.max_upload_faces,
    )


@dataclass(frozen=True)
class Upload:
    """An uploaded file: its normalized name, its bytes, and whether the name lost control characters."""

    filename: str
    data: bytes
    renamed: bool

    def noted(self, summary: dict[str, Any]) -> dict[str, Any]:
        """``summary`` with a note when the name was normalized, so the change is not silent."""
        if self.renamed:
            note = "Control characters were removed from the file's name (decision #611)."
            summary["notes"] = [*summary.get("notes", []), note]
        return summary


def read_upload(upload: UploadFile) -> Upload:
    """The upload's normalized name and its bytes; refuses a NUL in the name (400), no name or no bytes (422)."""
    filename, renamed = normalized_filename(upload.filename or "")
    data = upload.file.read()
    if not data:
        raise ServiceError(422, f"{filename} is empty", field="file")
    return Upload(filename, data, renamed)


def _store(
    session: Session, store: FileStore, site_id: int, kind: str, filename: str, data: bytes, summary: dict[str, Any]
) -> SiteFile:
    stored_name = store.new_name(site_id, filename)
    staged = store.stage(stored_name, data)
    try:
        row = SiteFile(
            site_id=site_id,
            kind=kind,
            filename=filename[:255],
            stored_name=stored_name,
            size_bytes=len(data),
            sha256=hashlib.sha256(data).hexdigest(),
            summary=summary,
        )
        session.add(row)
        session.commit()
    except BaseException:
        session.rollback()
        store.discard(staged)
        raise
    store.publish(staged, stored_name)
    return row


def _latest_terrain_summary(session: Session, site_id: int) -> dict[str, Any] | None:
    row = session.scalar(
        select(SiteFile)
        .where(SiteFile.site_id == site_id, SiteFile.kind == "terrain")
        .order_by(SiteFile.id.desc())
        .limit(1)
    )
    return row.summary if row is not None else None


@router.post(
    "/terrain",
    response_model=SiteFilePublic,
    status_code=status.HTTP_201_CREATED,
    operation_id="upload_terrain",
    responses=UPLOAD_ERRORS,
)
def upload_terrain(
    site_id: RowId,
    session: SessionDep,
    caller: CallerDep,
    settings: SettingsDep,
    file: Annotated[UploadFile, File(description="STL/OBJ/PLY/GLB mesh, LandXML, .asc, GeoTIFF, or .csv/.npy grid")],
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
    datum_m: Annotated[
        float | None, optional_form(allow_inf_nan=False, description="volume datum (default: lowest)")
    ] = None,
    crs: Annotated[str | None, optional_form(description=CRS_DESCRIPTION)] = None,
) -> SiteFilePublic:
    site = visible_site(session, caller, site_id)
    require_write(caller)
    upload = read_upload(file)
    summary = api.summarize_terrain_upload(
        upload.filename,
        upload.data,
        surface_name=surface_name,
        cell_size_m=cell_size_m,
        nodata=nodata,
        linear_unit=linear_unit,
        datum_m=datum_m,
        crs=crs,
        site_crs=api.site_crs(site.crs),
        limits=decoded_limits(settings),
    )
    given = {
        "surface_name": surface_name,
        "cell_size_m": cell_size_m,
        "nodata": nodata,
        "linear_unit": linear_unit,
        "crs": crs,
    }
    summary["upload_options"] = {key: value for key, value in given.items() if value is not None}
    store = FileStore(settings.upload_dir)
    return file_public(_store(session, store, site.id, "terrain", upload.filename, upload.data, upload.noted(summary)))


@router.post(
    "/materials",
    response_model=SiteFilePublic,
    status_code=status.HTTP_201_CREATED,
    operation_id="upload_material_map",
    responses=UPLOAD_ERRORS,
)
def upload_material_map(
    site_id: RowId,
    session: SessionDep,
    caller: CallerDep,
    settings: SettingsDep,
    file: Annotated[UploadFile, File(description="a soil-class grid (.csv/.npy) or GeoJSON polygons")],
    cell_size_m: Annotated[
        float | None, optional_form(gt=0, allow_inf_nan=False, description="grids: cell size")
    ] = None,
    origin_x_m: Annotated[float | None, optional_form(allow_inf_nan=False, description="grids: lower-left x")] = None,
    origin_y_m: Annotated[float | None, optional_form(allow_inf_nan=False, description="grids: lower-left y")] = None,
    class_property: Annotated[
        str | None, optional_form(description="GeoJSON: the property naming the soil class (default soil_class)")
    ] = None,
    class_mapping: Annotated[
        str | None,
        optional_form(description='GeoJSON: JSON object from file values to soil classes, e.g. {"t": "silty_sand"}'),
    ] = None,
    crs: Annotated[str | None, optional_form(description=CRS_DESCRIPTION)] = None,
) -> SiteFilePublic:
    site = visible_site(session, caller, site_id)
    require_write(caller)
    upload = read_upload(file)
    mapping: dict[str, str | None] | None = None
    if class_mapping:
        try:
            mapping = json.loads(class_mapping)
        except json.JSONDecodeError as exc:
            raise ServiceError(
                422, f"class_mapping is not valid JSON: {exc.msg} at column {exc.colno}", field="class_mapping"
            ) from exc
        if not isinstance(mapping, dict) or not all(v is None or isinstance(v, str) for v in mapping.values()):
            raise ServiceError(
                422,
                "class_mapping must be a JSON object from file values to soil-class names (null leaves a value out)",
                field="class_mapping",
            )
    summary = api.summarize_material_upload(
        upload.filename,
        upload.data,
        cell_size_m=cell_size_m,
        origin_x_m=origin_x_m,
        origin_y_m=origin_y_m,
        class_property=class_property,
        class_mapping=mapping,
        terrain_summary=_latest_terrain_summary(session, site.id),
        crs=crs,
        site_crs=api.site_crs(site.crs),
        limits=decoded_limits(settings),
    )
    given = {
        "cell_size_m": cell_size_m,
        "x0_m": origin_x_m,
        "y0_m": origin_y_m,
        "class_property": class_property,
        "class_mapping": mapping,
        "crs": crs,
    }
    summary["upload_options"] = {key: value for key, value in given.items() if value is not None}
    store = FileStore(settings.upload_dir)
    row = _store(session, store, site.id, "materials", upload.filename, upload.data, upload.noted(summary))
    return file_public(row)


@router.get("/files", response_model=SiteFilesPublic, operation_id="list_site_files", responses=LIST_RESPONSES)
def list_site_files(site_id: RowId, session: SessionDep, caller: CallerDep, page: PageDep) -> SiteFilesPublic:
    site = visible_site(session, caller, site_id)
    files = paged(session, select(SiteFile).where(SiteFile.site_id == site.id), SiteFile.id, page)
    return SiteFilesPublic(**files.fields([file_public(row) for row in files.rows]))


def _visible_file(session: Session, site_id: int, file_id: int) -> SiteFile:
    row = session.get(SiteFile, file_id)
    if row is None or row.site_id != site_id:
        raise not_found(f"file {file_id} of site {site_id}")
    return row


@router.get("/files/{file_id}", response_model=SiteFilePublic, operation_id="get_site_file", responses=COMMON_ERRORS)
def get_site_file(site_id: RowId, file_id: RowId, session: SessionDep, caller: CallerDep) -> SiteFilePublic:
    site = visible_site(session, caller, site_id)
    return file_public(_visible_file(session, site.id, file_id))


@router.get(
    "/files/{file_id}/content",
    operation_id="download_site_file",
    response_class=FileResponse,
    responses={
        **COMMON_ERRORS,
        200: {
            "description": "the file exactly as uploaded",
            "content": {"application/octet-stream": {"schema": {"type": "string", "format": "binary"}}},
        },
    },
)
def download_site_file(
    site_id: RowId, file_id: RowId, session: SessionDep, caller: CallerDep, settings: SettingsDep
) -> FileResponse:
    site = visible_site(session, caller, site_id)
    row = _visible_file(session, site.id, file_id)
    path = FileStore(settings.upload_dir).path(row.stored_name)
    headers = {"Content-Disposition": content_disposition(row.filename)}  # never the uploaded path as sent
    return FileResponse(path, media_type="application/octet-stream", headers=headers)
