"""The ground two grids both cover, cell by cell of a third grid, exactly and without polygons.

Two grids' valid cells are axis-aligned squares, so their common ground splits along every column
and row edge of the three grids (the two surveys and the comparison grid) into elementary
rectangles, each wholly in one cell of each grid: covered where both surveys' cells there are
valid. Summing the covered rectangles' areas per comparison cell is exact, and costs array
operations on a lattice no larger than the three grids' edges put together, however ragged the
no-data mask (a lidar DEM with scattered dropouts has thousands of holes, which as polygons took
seconds to merge; decision #723). The covered rectangles of partly covered cells are their pieces.
"""

from __future__ import annotations

import numpy as np

from worksite_engine.site.surface_footprint import CellCoverage
from worksite_engine.site.surface_sampling import CellGrid
from worksite_engine.site.terrain_surface import TerrainSurface
from worksite_engine.site.tin_geometry import FloatArray

# Edges closer than this are one edge: float round-off of grids meant to line up (0.1 mm at 10^6 m).
_EDGE_MERGE_M = 1e-4
# A cell covered to within this share of its area is whole.
_WHOLE_FRACTION = 1e-9


def grid_pair_coverage(grid: CellGrid, first: TerrainSurface, second: TerrainSurface) -> CellCoverage:
    """The share of each cell of ``grid`` on ground both grid surfaces hold data for, and the partial cells' pieces."""
    x_mid, x_width = _intervals(grid.x0_m, grid.column_count, grid.cell_size_m, first, second, axis=1)
    y_mid, y_height = _intervals(grid.y0_m, grid.row_count, grid.cell_size_m, first, second, axis=0)
    covered = np.ones((len(y_mid), len(x_mid)), dtype=bool)
    for surface in (first, second):
        covered &= _valid_at(surface, x_mid, y_mid)
    area = covered * np.outer(y_height, x_width)
    grid_col = np.minimum(np.floor((x_mid - grid.x0_m) / grid.cell_size_m).astype(np.int64), grid.column_count - 1)
    grid_row = grid.row_count - 1 - np.floor((y_mid - grid.y0_m) / grid.cell_size_m).astype(np.int64)
    grid_row = np.clip(grid_row, 0, grid.row_count - 1)
    row_starts = np.flatnonzero(np.diff(grid_row, prepend=-1))
    col_starts = np.flatnonzero(np.diff(grid_col, prepend=-1))
    per_cell = np.add.reduceat(np.add.reduceat(area, row_starts, axis=0), col_starts, axis=1)
    fraction = np.zeros((grid.row_count, grid.column_count))
    fraction[np.ix_(grid_row[row_starts], grid_col[col_starts])] = per_cell / grid.cell_area_m2
    fraction = np.where(fraction > 1.0 - _WHOLE_FRACTION, 1.0, np.where(fraction < _WHOLE_FRACTION, 0.0, fraction))
    partial = (fraction > 0.0) & (fraction < 1.0)
    piece_i, piece_j = np.nonzero(covered & partial[np.ix_(grid_row, grid_col)])
    return CellCoverage(
        fraction=fraction,
        piece_row=grid_row[piece_i],
        piece_col=grid_col[piece_j],
        piece_x_m=x_mid[piece_j],
        piece_y_m=y_mid[piece_i],
        piece_area_m2=area[piece_i, piece_j],
    )


def _intervals(
    start_m: float, count: int, cell_m: float, first: TerrainSurface, second: TerrainSurface, *, axis: int
) -> tuple[FloatArray, FloatArray]:
    """Midpoints and lengths of the elementary intervals along x (axis 1) or y (axis 0) within the grid's span."""
    end_m = start_m + count * cell_m
    edges = [start_m + np.arange(count + 1) * cell_m]
    for surface in (first, second):
        assert surface.elevation_m is not None and surface.cell_size_m is not None
        origin = surface.x0_m if axis == 1 else surface.y0_m
        n = surface.elevation_m.shape[axis]
        edges.append(origin + np.arange(n + 1) * surface.cell_size_m)
    merged = np.unique(np.clip(np.concatenate(edges), start_m, end_m))
    merged = merged[np.concatenate([[True], np.diff(merged) > _EDGE_MERGE_M])]
    if merged[-1] < end_m - _EDGE_MERGE_M:
        merged = np.append(merged, end_m)
    merged[-1] = end_m
    return (merged[:-1] + merged[1:]) / 2.0, np.diff(merged)


def _valid_at(surface: TerrainSurface, x_mid: FloatArray, y_mid: FloatArray) -> np.ndarray:
    """Whether the surface's cell at each (y_mid row, x_mid column) holds data; False off the grid."""
    assert surface.elevation_m is not None and surface.cell_size_m is not None
    rows, cols = surface.elevation_m.shape
    col = np.floor((x_mid - surface.x0_m) / surface.cell_size_m).astype(np.int64)
    row = rows - 1 - np.floor((y_mid - surface.y0_m) / surface.cell_size_m).astype(np.int64)
    padded = np.zeros((rows + 2, cols + 2), dtype=bool)
    padded[1:-1, 1:-1] = np.isfinite(surface.elevation_m)
    return padded[np.ix_(np.clip(row, -1, rows) + 1, np.clip(col, -1, cols) + 1)]
