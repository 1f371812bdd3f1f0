"""``/api/v1/sites`` and their uploaded files (terrain, material maps)."""

from __future__ import annotations

from datetime import datetime
from typing import Any, Literal

from pydantic import BaseModel, Field

from api_schemas.common import NO_NUL_PATTERN, FiniteFloat, StrictModel, WireInt
from api_schemas.page import PageFields


class SiteCrsSpec(StrictModel):
    """A site's coordinate reference system: a projected EPSG CRS, or a local grid on one.

    With only ``epsg``, site x, y are that CRS's easting and northing in metres. With an origin or a
    rotation, they are metres from the origin (on the EPSG CRS, in metres), with site +y turned
    ``rotation_deg`` clockwise from its grid north. The engine checks the code against PROJ's EPSG
    database (``worksite_engine.api.site_crs``).
    """

    epsg: WireInt = Field(ge=1, le=2_147_483_647, description="EPSG code of a projected CRS, e.g. 32632 (UTM 32N)")
    origin_easting_m: FiniteFloat = 0.0
    origin_northing_m: FiniteFloat = 0.0
    rotation_deg: FiniteFloat = Field(0.0, ge=-360.0, le=360.0)


class SiteCreate(StrictModel):
    name: str = Field(min_length=1, max_length=200, pattern=NO_NUL_PATTERN)
    # The site frame's origin in the survey's own coordinates (m); scenarios use site coordinates.
    origin_x_m: FiniteFloat = 0.0
    origin_y_m: FiniteFloat = 0.0
    origin_elevation_m: FiniteFloat = 0.0
    notes: str = Field(default="", max_length=10_000, pattern=NO_NUL_PATTERN)
    # null: an unreferenced local grid; uploads that declare a geodetic CRS are then refused.
    crs: SiteCrsSpec | None = None


class SitePublic(BaseModel):
    id: int
    name: str
    origin_x_m: float
    origin_y_m: float
    origin_elevation_m: float
    notes: str
    crs: SiteCrsSpec | None
    # What the site's x and y are, in a sentence ("EPSG:32632 (WGS 84 / UTM zone 32N), in metres").
    crs_description: str
    created_at: datetime
    terrain_file_id: int | None
    material_file_id: int | None
    design_file_id: int | None = None


class SitesPublic(PageFields):
    data: list[SitePublic]


class SiteFilePublic(BaseModel):
    id: int
    site_id: int
    kind: Literal["terrain", "materials", "design"]
    filename: str
    size_bytes: int
    sha256: str
    # What parsing found: extent, area, elevations, volume above a datum, or soil-class shares.
    summary: dict[str, Any]
    created_at: datetime


class SiteFilesPublic(PageFields):
    data: list[SiteFilePublic]
