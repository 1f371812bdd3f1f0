"""A site's stored uploads read back as engine surfaces: the latest of each kind, parsed as it was uploaded."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from sqlalchemy import select
from sqlalchemy.orm import Session

from backend.errors import ServiceError
from backend.file_store import FileStore
from backend.orm import Site, SiteFile
from worksite_engine import api
from worksite_engine.site.material_map import MaterialMap
from worksite_engine.site.terrain_surface import TerrainSurface


def latest_file(session: Session, site_id: int, kind: str) -> SiteFile | None:
    return session.scalar(
        select(SiteFile).where(SiteFile.site_id == site_id, SiteFile.kind == kind).order_by(SiteFile.id.desc()).limit(1)
    )


def _bytes(upload_dir: Path, row: SiteFile) -> bytes:
    try:
        return FileStore(upload_dir).path(row.stored_name).read_bytes()
    except OSError as exc:
        raise ServiceError(
            409, f"the stored {row.kind} file {row.filename} (id {row.id}) cannot be read: upload it again"
        ) from exc


def upload_options(row: SiteFile) -> dict[str, Any]:
    """The options the file was parsed with at upload (older rows: what their summary says)."""
    options = row.summary.get("upload_options")
    if isinstance(options, dict):
        return dict(options)
    fallback: dict[str, Any] = {}
    if row.summary.get("surface_name"):
        fallback["surface_name"] = row.summary["surface_name"]
    return fallback


def load_surface(upload_dir: Path, row: SiteFile, site: Site) -> TerrainSurface:
    """The stored terrain or design, placed on the site's CRS as it was at upload."""
    options = upload_options(row) | {"site_crs": api.site_crs(site.crs)}
    return api.parse_stored_terrain(row.filename, _bytes(upload_dir, row), options)


def load_materials(upload_dir: Path, row: SiteFile, site: Site) -> MaterialMap:
    options = upload_options(row) | {"site_crs": api.site_crs(site.crs)}
    return api.parse_stored_material_map(row.filename, _bytes(upload_dir, row), options)


def projected_epsg(site: Site) -> int | None:
    """The EPSG code an export can name: the site's own CRS, unless it is a local grid turned or moved on one."""
    crs = api.site_crs(site.crs)
    local_grid = crs.origin_easting_m or crs.origin_northing_m or crs.rotation_deg
    return None if local_grid else crs.epsg
