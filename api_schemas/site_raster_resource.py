"""``/api/v1/sites/{id}/rasters``: the site map's elevation and soil-class grids."""

from __future__ import annotations

from typing import Literal

from pydantic import BaseModel


class SiteRastersPublic(BaseModel):
    site_id: int
    terrain_file_id: int
    material_file_id: int | None
    # The grid: its south-west corner and square cells, in site metres.
    x0_m: float
    y0_m: float
    cell_size_m: float
    row_count: int
    column_count: int
    row_order: Literal["north_first"]
    # Lowest and highest elevation on the grid; null when no cell has one.
    elevation_range_m: list[float] | None
    # Elevation (m) at each cell centre; null where the terrain does not cover the cell.
    elevation_m: list[list[float | None]]
    # The soil classes present, and each cell's index into that list (-1: the material map is silent there).
    soil_classes: list[str]
    soil_class_index: list[list[int]]
