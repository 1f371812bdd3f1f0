"""The site map's background grids: the terrain's elevation and the soil class on one coarse grid of cells.

A browser draws these as images, so the grid is capped at ``MAX_CELLS_PER_SIDE`` cells along the
terrain's longer side (a 28 ha survey at 256 cells is about 8 m cells, finer than a loader's length):
the picture stays a few hundred kB of JSON whatever the survey's resolution. Cut/fill has its own,
finer grid (``cut_fill.heatmap_document``), since its volumes depend on the cell size.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from worksite_engine.site.earthwork_volumes import soil_class_codes_on
from worksite_engine.site.material_map import MaterialMap
from worksite_engine.site.soil_classes import SOIL_CLASS_IDS
from worksite_engine.site.surface_sampling import grid_over, sample_surface, surface_extent_m
from worksite_engine.site.terrain_surface import TerrainSurface

MAX_CELLS_PER_SIDE = 256


def site_rasters(
    terrain: TerrainSurface, materials: MaterialMap | None, max_cells_per_side: int = MAX_CELLS_PER_SIDE
) -> dict[str, Any]:
    """Elevation (m, NaN as null) and soil-class indexes (-1: unmapped) on one grid, rows north first."""
    extent = surface_extent_m(terrain)
    longer_side_m = max(extent[2] - extent[0], extent[3] - extent[1])
    # A round cell size (to 1 cm) keeps the grid's edges on whole multiples of it, as grid_over snaps them.
    cell_size_m = max(math.ceil(100.0 * longer_side_m / max_cells_per_side) / 100.0, 0.01)
    grid = grid_over(extent, cell_size_m)
    elevation_m = sample_surface(terrain, grid)
    codes = soil_class_codes_on(grid, materials)
    present = sorted({int(code) for code in np.unique(codes) if code >= 0})
    # Indexes into the classes present, so a legend lists only those.
    remap = np.full(len(SOIL_CLASS_IDS) + 1, -1, dtype=np.int16)
    for position, code in enumerate(present):
        remap[code] = position
    soil_index = np.where(codes >= 0, remap[np.clip(codes, 0, None)], -1)
    finite = elevation_m[np.isfinite(elevation_m)]
    rounded = np.round(elevation_m, 3)
    return {
        **grid.header(),
        "elevation_range_m": [float(finite.min()), float(finite.max())] if finite.size else None,
        "elevation_m": [[None if math.isnan(v) else float(v) for v in row] for row in rounded],
        "soil_classes": [SOIL_CLASS_IDS[code] for code in present],
        "soil_class_index": soil_index.astype(int).tolist(),
    }
