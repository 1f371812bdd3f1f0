"""A site's stored uploads read back as engine surfaces: the latest of each kind, parsed as it was uploaded."""

from __future__ import annotations

from dataclasses import dataclass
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


@dataclass(frozen=True)
class SiteInputs:
    """What cut/fill and planning read: the terrain, design and (optional) material uploads, parsed."""

    terrain_row: SiteFile
    design_row: SiteFile
    material_row: SiteFile | None
    terrain: TerrainSurface
    design: TerrainSurface
    materials: MaterialMap | None


def load_inputs(
    upload_dir: Path, site: Site, terrain_row: SiteFile, design_row: SiteFile, material_row: SiteFile | None
) -> SiteInputs:
    materials = load_materials(upload_dir, material_row, site) if material_row is not None else None
    terrain, design = load_surface(upload_dir, terrain_row, site), load_surface(upload_dir, design_row, site)
    return SiteInputs(terrain_row, design_row, material_row, terrain, design, materials)


def latest_inputs(session: Session, upload_dir: Path, site: Site, purpose: str) -> SiteInputs:
    """The site's latest uploads, parsed; 409 naming the one missing and what it is needed for."""
    terrain_row, design_row = latest_file(session, site.id, "terrain"), latest_file(session, site.id, "design")
    if terrain_row is None or design_row is None:
        missing = "terrain" if terrain_row is None else "design surface"
        raise ServiceError(409, f"site {site.id} has no {missing} yet: upload it {purpose}")
    return load_inputs(upload_dir, site, terrain_row, design_row, latest_file(session, site.id, "materials"))
