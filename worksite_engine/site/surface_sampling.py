"""Elevations of a terrain surface sampled on a regular grid of cell centres.

Cut/fill compares two surfaces that rarely share a layout (a surveyed TIN against a design grid,
or two TINs from different tools), so both are sampled on the same cells. A TIN is interpolated
linearly inside each triangle (the surface a TIN *is*); a grid bilinearly between its cell centres
(its values are the elevations at those centres). A grid covers exactly its valid cells: a point in
a valid cell always has a value. Where one of the four centres around it is nodata (the survey's
ragged edge, a hole) or outside the grid (its outer half cell), the point takes its own cell's value
moved along the slope to the cell's valid neighbours (one-sided differences), so a plane stays
exact up to the edge (decision #721). Points in no triangle, or in a nodata cell, are NaN.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import shapely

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


def sample_points(surface: TerrainSurface, x_m: FloatArray, y_m: FloatArray) -> FloatArray:
    """The surface's elevation (m) at points (x_m, y_m) in site metres; NaN where it does not cover them."""
    x = np.asarray(x_m, dtype=np.float64).ravel()
    y = np.asarray(y_m, dtype=np.float64).ravel()
    if surface.kind == "tin":
        assert surface.vertices_m is not None and surface.faces is not None
        return _tin_at_points(surface.vertices_m, surface.faces, x, y)
    assert surface.elevation_m is not None and surface.cell_size_m is not None
    rows = surface.elevation_m.shape[0]
    col_f = (x - surface.x0_m) / surface.cell_size_m - 0.5
    row_f = (surface.y0_m + rows * surface.cell_size_m - y) / surface.cell_size_m - 0.5
    return _grid_at(surface.elevation_m, col_f, row_f)


def _sample_grid(elevation_m: FloatArray, cell_m: float, x0_m: float, y0_m: float, grid: CellGrid) -> FloatArray:
    rows, cols = elevation_m.shape
    # Fractional column and row (from the north) of each target centre among the source's centres.
    col_f = (grid.centres_x_m() - x0_m) / cell_m - 0.5
    row_f = (y0_m + rows * cell_m - grid.centres_y_m()) / cell_m - 0.5
    # Bilinear (separable, so a large target grid costs no per-point index arrays) inside the centres' hull.
    c0 = np.clip(np.floor(col_f).astype(np.int64), 0, max(cols - 2, 0))
    r0 = np.clip(np.floor(row_f).astype(np.int64), 0, max(rows - 2, 0))
    c1, r1 = np.minimum(c0 + 1, cols - 1), np.minimum(r0 + 1, rows - 1)
    tc, tr = col_f - c0, row_f - r0
    z = elevation_m
    with np.errstate(invalid="ignore"):
        top = z[np.ix_(r0, c0)] * (1 - tc) + z[np.ix_(r0, c1)] * tc
        bottom = z[np.ix_(r1, c0)] * (1 - tc) + z[np.ix_(r1, c1)] * tc
        out = top * (1 - tr)[:, None] + bottom * tr[:, None]
    out[:, (col_f < 0) | (col_f > cols - 1)] = np.nan
    out[(row_f < 0) | (row_f > rows - 1), :] = np.nan
    # Points in a valid cell the bilinear stencil does not serve: the edge rule.
    cell_col, cell_row = _cell_index(col_f, cols), _cell_index(row_f, rows)
    in_cell = np.isfinite(z[np.ix_(np.clip(cell_row, 0, rows - 1), np.clip(cell_col, 0, cols - 1))])
    in_cell &= ((cell_row >= 0) & (cell_row < rows))[:, None] & ((cell_col >= 0) & (cell_col < cols))[None, :]
    fix_r, fix_c = np.nonzero(in_cell & ~np.isfinite(out))
    out[fix_r, fix_c] = _grid_at(z, col_f[fix_c], row_f[fix_r])
    out[~in_cell] = np.nan
    return np.asarray(out, dtype=np.float64)


def _cell_index(fraction: FloatArray, count: int) -> np.ndarray:
    """The cell holding each fractional position (centres at whole numbers); -1 or ``count`` outside."""
    index = np.floor(np.asarray(fraction) + 0.5)
    return np.where(np.isfinite(index), np.clip(index, -1, count), -1).astype(np.int64)


def _grid_at(z: FloatArray, col_f: FloatArray, row_f: FloatArray) -> FloatArray:
    """A grid at fractional (column, row) positions, point by point: bilinear where the four centres around
    hold data, else the edge rule of the module's docstring; NaN in a nodata cell or outside the grid."""
    rows, cols = z.shape
    col = _cell_index(col_f, cols)
    row = _cell_index(row_f, rows)
    out = np.full(col.shape, np.nan)
    inside = (col >= 0) & (col < cols) & (row >= 0) & (row < rows)
    inside[inside] = np.isfinite(z[row[inside], col[inside]])
    r, c, fr, fc = row[inside], col[inside], row_f[inside], col_f[inside]
    c0 = np.clip(np.floor(fc).astype(np.int64), 0, max(cols - 2, 0))
    r0 = np.clip(np.floor(fr).astype(np.int64), 0, max(rows - 2, 0))
    c1, r1 = np.minimum(c0 + 1, cols - 1), np.minimum(r0 + 1, rows - 1)
    tc, tr = fc - c0, fr - r0
    with np.errstate(invalid="ignore"):
        bilinear = (1 - tr) * ((1 - tc) * z[r0, c0] + tc * z[r0, c1]) + tr * ((1 - tc) * z[r1, c0] + tc * z[r1, c1])
    in_hull = (fc >= 0) & (fc <= cols - 1) & (fr >= 0) & (fr <= rows - 1)
    value = np.where(in_hull & np.isfinite(bilinear), bilinear, np.nan)
    edge = ~np.isfinite(value)
    if edge.any():
        re, ce = r[edge], c[edge]
        du, dv = fc[edge] - ce, fr[edge] - re
        value[edge] = z[re, ce] + _step_slope(z, re, ce, du, axis=1) * du + _step_slope(z, re, ce, dv, axis=0) * dv
    out[inside] = value
    return out


def _step_slope(z: FloatArray, row: np.ndarray, col: np.ndarray, offset: FloatArray, *, axis: int) -> FloatArray:
    """Elevation change per cell along ``axis`` at each cell: towards the point's side if that neighbour holds
    data, else from the other side, else 0 (a lone cell is flat)."""
    rows, cols = z.shape
    count = cols if axis == 1 else rows
    along = col if axis == 1 else row
    ahead = np.where(offset >= 0, 1, -1)
    slope = np.zeros(len(row))
    found = np.zeros(len(row), dtype=bool)
    for side in (ahead, -ahead):
        other = along + side
        ok = ~found & (other >= 0) & (other < count)
        neighbour = np.full(len(row), np.nan)
        neighbour[ok] = z[row[ok], other[ok]] if axis == 1 else z[other[ok], col[ok]]
        usable = ok & np.isfinite(neighbour)
        slope[usable] = (neighbour[usable] - z[row[usable], col[usable]]) * side[usable]
        found |= usable
    return slope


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
    z, inside = _barycentric_z(corners[triangle], x, y)
    out[row[inside], col[inside]] = z[inside]


def _barycentric_z(corners: FloatArray, x: FloatArray, y: FloatArray) -> tuple[FloatArray, np.ndarray]:
    """Each triangle's (K, 3 corners, xyz) linear elevation at its point (x, y), and whether the point is in it."""
    a, b, c = corners[:, 0], corners[:, 1], corners[:, 2]
    det = (b[:, 1] - c[:, 1]) * (a[:, 0] - c[:, 0]) + (c[:, 0] - b[:, 0]) * (a[:, 1] - c[:, 1])
    usable = np.abs(det) > 1e-12  # vertical (zero plan area) triangles carry no elevation of their own
    det = np.where(usable, det, 1.0)
    wa = ((b[:, 1] - c[:, 1]) * (x - c[:, 0]) + (c[:, 0] - b[:, 0]) * (y - c[:, 1])) / det
    wb = ((c[:, 1] - a[:, 1]) * (x - c[:, 0]) + (a[:, 0] - c[:, 0]) * (y - c[:, 1])) / det
    wc = 1.0 - wa - wb
    inside = usable & (wa >= -_EDGE_TOLERANCE) & (wb >= -_EDGE_TOLERANCE) & (wc >= -_EDGE_TOLERANCE)
    return wa * a[:, 2] + wb * b[:, 2] + wc * c[:, 2], inside


def _tin_at_points(vertices_m: FloatArray, faces: np.ndarray, x: FloatArray, y: FloatArray) -> FloatArray:
    """A TIN at scattered points: the triangles whose bounding boxes hold each point, then barycentric."""
    out = np.full(len(x), np.nan)
    if len(x) == 0 or len(faces) == 0:
        return out
    corners = vertices_m[faces]
    low, high = corners[:, :, :2].min(axis=1), corners[:, :, :2].max(axis=1)
    tree = shapely.STRtree(shapely.box(low[:, 0], low[:, 1], high[:, 0], high[:, 1]))
    point, triangle = tree.query(shapely.points(x, y), predicate="intersects")
    z, inside = _barycentric_z(corners[triangle], x[point], y[point])
    out[point[inside]] = z[inside]
    return out


def interpolate_cells(grid: CellGrid, values: FloatArray, x_m: FloatArray, y_m: FloatArray) -> FloatArray:
    """``values`` (one per cell of ``grid``, row 0 north) at points (x_m, y_m), bilinear between cell centres.

    Next to a NaN cell the weights of the finite centres are renormalized (so a point on a survey's
    edge keeps the heights beside it); points in the outer half cell take the edge row's or column's.
    NaN where none of the four centres around a point is finite, or outside the grid.
    """
    col = (np.asarray(x_m, dtype=float) - grid.x0_m) / grid.cell_size_m - 0.5
    row = (grid.y0_m + grid.row_count * grid.cell_size_m - np.asarray(y_m, dtype=float)) / grid.cell_size_m - 0.5
    inside = (col >= -0.5) & (col <= grid.column_count - 0.5) & (row >= -0.5) & (row <= grid.row_count - 0.5)
    col = np.clip(col, 0, grid.column_count - 1)
    row = np.clip(row, 0, grid.row_count - 1)
    c0 = np.clip(np.floor(col).astype(int), 0, max(grid.column_count - 2, 0))
    r0 = np.clip(np.floor(row).astype(int), 0, max(grid.row_count - 2, 0))
    c1, r1 = np.minimum(c0 + 1, grid.column_count - 1), np.minimum(r0 + 1, grid.row_count - 1)
    tc, tr = np.clip(col - c0, 0, 1), np.clip(row - r0, 0, 1)
    total, weights = np.zeros(np.shape(col)), np.zeros(np.shape(col))
    for r, c, w in ((r0, c0, (1 - tr) * (1 - tc)), (r0, c1, (1 - tr) * tc), (r1, c0, tr * (1 - tc)), (r1, c1, tr * tc)):
        value = values[r, c]
        finite = np.isfinite(value) & (w > 0)
        total += np.where(finite, value * w, 0.0)
        weights += np.where(finite, w, 0.0)
    with np.errstate(invalid="ignore", divide="ignore"):
        out = np.where(inside & (weights > 0), total / weights, np.nan)
    return np.asarray(out, dtype=np.float64)
