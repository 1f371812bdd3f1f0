"""The cut/fill grid as files: a CSV of cell centres and a GeoTIFF in the site's CRS.

The GeoTIFF is float32, NaN where the surfaces were not compared, with the GeoTIFF 1.1 tags a GIS
reads: ModelPixelScale, a ModelTiepoint at the north-west corner, and a GeoKey directory naming the
projected CRS by its EPSG code (or "user-defined" for a local engineering grid), pixels as areas.
"""

from __future__ import annotations

import io

import numpy as np
import tifffile

from worksite_engine.site.cut_fill import CutFillGrid
from worksite_engine.trajectory_files import table_csv

# GeoTIFF 1.1 (OGC 19-008r4) tags and keys.
MODEL_PIXEL_SCALE_TAG, MODEL_TIEPOINT_TAG, GEO_KEY_DIRECTORY_TAG = 33550, 33922, 34735
GT_MODEL_TYPE, GT_RASTER_TYPE, PROJECTED_CRS, PROJ_LINEAR_UNITS = 1024, 1025, 3072, 3076
MODEL_TYPE_PROJECTED, RASTER_PIXEL_IS_AREA, USER_DEFINED, LINEAR_METER = 1, 1, 32767, 9001


def cut_fill_csv(cut_fill: CutFillGrid) -> str:
    """One row per compared cell: its centre (site m), current and design elevation, the depth (cut > 0) and
    the cell's compared area (m^2; less than a whole cell on the surveys' edges): cut_m x area_m2 sums to the volume."""
    grid = cut_fill.grid
    xs, ys = np.meshgrid(grid.centres_x_m(), grid.centres_y_m())
    keep = cut_fill.compared
    columns = (xs, ys, cut_fill.current_m, cut_fill.design_m, cut_fill.depth_m, cut_fill.cell_areas_m2)
    rows = zip(*(column[keep] for column in columns), strict=True)
    return table_csv(("x_m", "y_m", "current_m", "design_m", "cut_m", "area_m2"), rows, number_format=".4f")


def cut_fill_geotiff(cut_fill: CutFillGrid, epsg_code: int | None) -> bytes:
    """The depth grid (m, cut > 0) as a GeoTIFF; ``epsg_code`` is the site's projected CRS, None for a local grid."""
    grid = cut_fill.grid
    top_y = grid.y0_m + grid.row_count * grid.cell_size_m
    keys = [1, 1, 0, 4]  # directory header: version 1.1.0, 4 keys
    keys += [GT_MODEL_TYPE, 0, 1, MODEL_TYPE_PROJECTED]
    keys += [GT_RASTER_TYPE, 0, 1, RASTER_PIXEL_IS_AREA]
    keys += [PROJECTED_CRS, 0, 1, epsg_code if epsg_code is not None else USER_DEFINED]
    keys += [PROJ_LINEAR_UNITS, 0, 1, LINEAR_METER]
    buffer = io.BytesIO()
    tifffile.imwrite(
        buffer,
        cut_fill.depth_m.astype(np.float32),
        extratags=[
            (MODEL_PIXEL_SCALE_TAG, "d", 3, (grid.cell_size_m, grid.cell_size_m, 0.0), True),
            (MODEL_TIEPOINT_TAG, "d", 6, (0.0, 0.0, 0.0, grid.x0_m, top_y, 0.0), True),
            (GEO_KEY_DIRECTORY_TAG, "H", len(keys), tuple(keys), True),
        ],
        metadata=None,
    )
    return buffer.getvalue()
