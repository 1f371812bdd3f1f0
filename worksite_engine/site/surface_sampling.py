"""Elevations of a terrain surface sampled on a regular grid of cell centres.

Cut/fill compares two surfaces that rarely share a layout (a surveyed TIN against a design grid,
or two TINs from different tools), so both are sampled on the same cells. A TIN is interpolated
linearly inside each triangle (the surface a TIN *is*); a grid bilinearly between its cell centres
(its values are the elevations at those centres), clamped to the nearest centre in the outer half
cell. Cells no triangle covers, or where a grid has nodata, are NaN.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from worksite_engine.site.terrain_surface import TerrainSurface
from worksite_engine.site.tin_geometry import FloatArray

# Triangle-cell pairs tested at once when rasterizing a TIN: bounds the memory to ~100 MB.
_PAIRS_PER_CHUNK = 2_000_000
# A cell centre on a triangle's edge belongs to it: barycentric coordinates may be this far below zero.
_EDGE_TOLERANCE = 1e-9


@dataclass(frozen=True)
class CellGrid:
    """A regular grid of square cells in site metres; row 0 is north, as the terrain grids store it."""

    x0_m: float  # west edge
    y0_m: float  # south edge
    cell_size_m: float
    row_count: int
    column_count: int

    def centres_x_m(self) -> FloatArray:
        return np.asarray(self.x0_m + (np.arange(self.column_count) + 0.5) * self.cell_size_m, dtype=np.float64)

    def centres_y_m(self) -> FloatArray:
        """Northings of the rows' centres, north row first."""
        rows = np.arange(self.row_count)
        return np.asarray(self.y0_m + (self.row_count - 0.5 - rows) * self.cell_size_m, dtype=np.float64)

    @property
    def cell_area_m2(self) -> float:
        return self.cell_size_m * self.cell_size_m

    def header(self) -> dict[str, float | int | str]:
        """The grid's placement as the JSON grids (heatmap, site rasters) carry it."""
        return {
            "x0_m": self.x0_m,
            "y0_m": self.y0_m,
            "cell_size_m": self.cell_size_m,
            "row_count": self.row_count,
            "column_count": self.column_count,
            "row_order": "north_first",
        }

    @property
    def extent_m(self) -> tuple[float, float, float, float]:
        return (
            self.x0_m,
            self.y0_m,
            self.x0_m + self.column_count * self.cell_size_m,
            self.y0_m + self.row_count * self.cell_size_m,
        )


def surface_extent_m(surface: TerrainSurface) -> tuple[float, float, float, float]:
    """(min_x, min_y, max_x, max_y) the surface covers: its used vertices (TIN) or its cells (grid)."""
    if surface.kind == "tin":
        assert surface.vertices_m is not None and surface.faces is not None
        used = surface.vertices_m[np.unique(surface.faces)]
        return (float(used[:, 0].min()), float(used[:, 1].min()), float(used[:, 0].max()), float(used[:, 1].max()))
    assert surface.elevation_m is not None and surface.cell_size_m is not None
    rows, cols = surface.elevation_m.shape
    size = surface.cell_size_m
    return (surface.x0_m, surface.y0_m, surface.x0_m + cols * size, surface.y0_m + rows * size)


def grid_over(extent_m: tuple[float, float, float, float], cell_size_m: float) -> CellGrid:
    """Cells of ``cell_size_m`` covering ``extent_m``, their edges on whole multiples of the cell size.

    Snapping to multiples keeps the cells of two runs (or two sites' exports) aligned.
    """
    min_x, min_y, max_x, max_y = extent_m
    x0 = np.floor(min_x / cell_size_m) * cell_size_m
    y0 = np.floor(min_y / cell_size_m) * cell_size_m
    columns = max(int(np.ceil((max_x - x0) / cell_size_m - 1e-9)), 1)
    rows = max(int(np.ceil((max_y - y0) / cell_size_m - 1e-9)), 1)
    return CellGrid(float(x0), float(y0), cell_size_m, rows, columns)


def sample_surface(surface: TerrainSurface, grid: CellGrid) -> FloatArray:
    """The surface's elevation (m) at every cell centre of ``grid``, shape (rows, columns); NaN where not covered."""
    if surface.kind == "tin":
        assert surface.vertices_m is not None and surface.faces is not None
        return _sample_tin(surface.vertices_m, surface.faces, grid)
    assert surface.elevation_m is not None and surface.cell_size_m is not None
    return _sample_grid(surface.elevation_m, surface.cell_size_m, surface.x0_m, surface.y0_m, grid)


def _sample_grid(elevation_m: FloatArray, cell_m: float, x0_m: float, y0_m: float, grid: CellGrid) -> FloatArray:
    rows, cols = elevation_m.shape
    # Fractional column and row (from the north) of each target centre among the source's centres.
    col_f = (grid.centres_x_m() - x0_m) / cell_m - 0.5
    row_f = (y0_m + rows * cell_m - grid.centres_y_m()) / cell_m - 0.5
    inside_x = (col_f >= -0.5 - 1e-9) & (col_f <= cols - 0.5 + 1e-9)
    inside_y = (row_f >= -0.5 - 1e-9) & (row_f <= rows - 0.5 + 1e-9)
    col_f = np.clip(col_f, 0.0, cols - 1.0)
    row_f = np.clip(row_f, 0.0, rows - 1.0)
    c0 = np.minimum(np.floor(col_f).astype(int), max(cols - 2, 0))
    r0 = np.minimum(np.floor(row_f).astype(int), max(rows - 2, 0))
    c1, r1 = np.minimum(c0 + 1, cols - 1), np.minimum(r0 + 1, rows - 1)
    tc, tr = col_f - c0, row_f - r0
    z = elevation_m
    top = z[np.ix_(r0, c0)] * (1 - tc) + z[np.ix_(r0, c1)] * tc
    bottom = z[np.ix_(r1, c0)] * (1 - tc) + z[np.ix_(r1, c1)] * tc
    out = top * (1 - tr)[:, None] + bottom * tr[:, None]
    out[~inside_y, :] = np.nan
    out[:, ~inside_x] = np.nan
    return np.asarray(out, dtype=np.float64)


def _sample_tin(vertices_m: FloatArray, faces: np.ndarray, grid: CellGrid) -> FloatArray:
    out = np.full((grid.row_count, grid.column_count), np.nan)
    corners = vertices_m[faces]  # (M, 3 corners, xyz)
    size = grid.cell_size_m
    top_y = grid.y0_m + grid.row_count * size
    # Each triangle's range of candidate cells (columns from the west, rows from the north).
    col_lo = np.ceil((corners[:, :, 0].min(axis=1) - grid.x0_m) / size - 0.5).astype(np.int64)
    col_hi = np.floor((corners[:, :, 0].max(axis=1) - grid.x0_m) / size - 0.5).astype(np.int64)
    row_lo = np.ceil((top_y - corners[:, :, 1].max(axis=1)) / size - 0.5).astype(np.int64)
    row_hi = np.floor((top_y - corners[:, :, 1].min(axis=1)) / size - 0.5).astype(np.int64)
    col_lo, row_lo = np.maximum(col_lo, 0), np.maximum(row_lo, 0)
    col_hi, row_hi = np.minimum(col_hi, grid.column_count - 1), np.minimum(row_hi, grid.row_count - 1)
    widths = np.maximum(col_hi - col_lo + 1, 0)
    counts = widths * np.maximum(row_hi - row_lo + 1, 0)
    (candidates,) = np.nonzero(counts)
    start = 0
    while start < len(candidates):
        running = np.cumsum(counts[candidates[start:]])
        stop = start + max(int(np.searchsorted(running, _PAIRS_PER_CHUNK)), 1)
        chunk = candidates[start:stop]
        _rasterize(corners[chunk], col_lo[chunk], row_lo[chunk], widths[chunk], counts[chunk], grid, out)
        start = stop
    return out


def _rasterize(
    corners: FloatArray,
    col_lo: np.ndarray,
    row_lo: np.ndarray,
    widths: np.ndarray,
    counts: np.ndarray,
    grid: CellGrid,
    out: FloatArray,
) -> None:
    """Write into ``out`` the linear interpolation of each triangle at the cell centres it covers."""
    triangle = np.repeat(np.arange(len(counts)), counts)
    offset = np.arange(int(counts.sum())) - np.repeat(np.cumsum(counts) - counts, counts)
    col = col_lo[triangle] + offset % widths[triangle]
    row = row_lo[triangle] + offset // widths[triangle]
    x = grid.x0_m + (col + 0.5) * grid.cell_size_m
    y = grid.y0_m + (grid.row_count - 0.5 - row) * grid.cell_size_m
    a, b, c = corners[triangle, 0], corners[triangle, 1], corners[triangle, 2]
    det = (b[:, 1] - c[:, 1]) * (a[:, 0] - c[:, 0]) + (c[:, 0] - b[:, 0]) * (a[:, 1] - c[:, 1])
    usable = np.abs(det) > 1e-12  # vertical (zero plan area) triangles carry no elevation of their own
    det = np.where(usable, det, 1.0)
    wa = ((b[:, 1] - c[:, 1]) * (x - c[:, 0]) + (c[:, 0] - b[:, 0]) * (y - c[:, 1])) / det
    wb = ((c[:, 1] - a[:, 1]) * (x - c[:, 0]) + (a[:, 0] - c[:, 0]) * (y - c[:, 1])) / det
    wc = 1.0 - wa - wb
    inside = usable & (wa >= -_EDGE_TOLERANCE) & (wb >= -_EDGE_TOLERANCE) & (wc >= -_EDGE_TOLERANCE)
    z = wa * a[:, 2] + wb * b[:, 2] + wc * c[:, 2]
    out[row[inside], col[inside]] = z[inside]


def interpolate_cells(grid: CellGrid, values: FloatArray, x_m: FloatArray, y_m: FloatArray) -> FloatArray:
    """``values`` (one per cell of ``grid``, row 0 north) at points (x_m, y_m), bilinear between cell centres.

    Points outside the centres' hull, or next to a NaN cell, give NaN.
    """
    col = (np.asarray(x_m, dtype=float) - grid.x0_m) / grid.cell_size_m - 0.5
    row = (grid.y0_m + grid.row_count * grid.cell_size_m - np.asarray(y_m, dtype=float)) / grid.cell_size_m - 0.5
    inside = (col >= 0) & (col <= grid.column_count - 1) & (row >= 0) & (row <= grid.row_count - 1)
    c0 = np.clip(np.floor(col).astype(int), 0, max(grid.column_count - 2, 0))
    r0 = np.clip(np.floor(row).astype(int), 0, max(grid.row_count - 2, 0))
    c1, r1 = np.minimum(c0 + 1, grid.column_count - 1), np.minimum(r0 + 1, grid.row_count - 1)
    tc, tr = np.clip(col - c0, 0, 1), np.clip(row - r0, 0, 1)
    top = values[r0, c0] * (1 - tc) + values[r0, c1] * tc
    bottom = values[r1, c0] * (1 - tc) + values[r1, c1] * tc
    return np.asarray(np.where(inside, top * (1 - tr) + bottom * tr, np.nan), dtype=np.float64)
