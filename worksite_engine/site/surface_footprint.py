"""Where a surface has ground, as a polygon, and how much of each cell of a grid that polygon covers.

A survey with holes (a masked watershed, a clipped DEM, a TIN of a ragged area) has a footprint:
the union of its valid cells (grid) or of its triangles (TIN), in site metres. Cut/fill compares two
surfaces over the intersection of their footprints; a sampling cell the outline crosses counts
only the part of its area inside, so the compared area is the overlap's area exactly, whatever the
cell size (decision #722).

Two grids take :mod:`~worksite_engine.site.grid_pair_coverage` instead, with no polygon at all. For a
TIN, cells the outline does not cross are wholly in or wholly out. The outline, cut into segments no
longer than a cell, can only cross the 3 x 3 cells around each segment's end; those cells are
clipped exactly, and each connected stretch of the others is in or out as one of its centres is.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import shapely
from scipy import ndimage
from shapely.geometry.base import BaseGeometry

from worksite_engine.site.surface_sampling import CellGrid
from worksite_engine.site.terrain_surface import TerrainSurface
from worksite_engine.site.tin_geometry import FloatArray

# A piece of a cell smaller than this share of it is a sliver of round-off along a shared edge.
_SLIVER_FRACTION = 1e-9


@dataclass(frozen=True, eq=False)
class CellCoverage:
    """The share (0..1) of each cell's area on the covered ground, and the pieces of the partly covered cells.

    A piece is a part of a partly covered cell that lies wholly on the ground: its cell (row, column),
    a point on it where the surfaces are sampled (its centroid, or a point on it where the centroid is
    off it) and its area, m^2. A cell's pieces add up to its covered share.
    """

    fraction: FloatArray
    piece_row: np.ndarray
    piece_col: np.ndarray
    piece_x_m: FloatArray
    piece_y_m: FloatArray
    piece_area_m2: FloatArray

    @property
    def partial(self) -> np.ndarray:
        return (self.fraction > 0.0) & (self.fraction < 1.0)


def surface_footprint(surface: TerrainSurface) -> BaseGeometry:
    """The ground a surface covers in plan, site metres: its valid cells (grid) or its triangles (TIN)."""
    if surface.kind == "tin":
        assert surface.vertices_m is not None and surface.faces is not None
        corners = surface.vertices_m[surface.faces][:, :, :2]
        x, y = corners[:, :, 0], corners[:, :, 1]
        doubled_area = (x[:, 1] - x[:, 0]) * (y[:, 2] - y[:, 0]) - (x[:, 2] - x[:, 0]) * (y[:, 1] - y[:, 0])
        corners = corners[np.abs(doubled_area) > 1e-12]  # a vertical triangle has no plan area
        triangles = shapely.polygons(np.concatenate([corners, corners[:, :1]], axis=1))
        try:  # a TIN's triangles meet edge to edge: the coverage union is fast and exact
            union = shapely.coverage_union_all(triangles)
        except shapely.errors.GEOSException:  # overlapping or badly noded triangles (some mesh exports)
            union = shapely.union_all(triangles)
        return shapely.make_valid(union) if not shapely.is_valid(union) else union
    assert surface.elevation_m is not None and surface.cell_size_m is not None
    return _grid_footprint(np.isfinite(surface.elevation_m), surface.cell_size_m, surface.x0_m, surface.y0_m)


def surveyed_area_m2(surface: TerrainSurface) -> float:
    """A surface's own ground in plan, m^2: its valid cells x cell area (grid), its footprint's area (TIN)."""
    if surface.kind == "grid":
        assert surface.elevation_m is not None and surface.cell_size_m is not None
        return float(np.isfinite(surface.elevation_m).sum() * surface.cell_size_m**2)
    return float(surface_footprint(surface).area)


def _grid_footprint(valid: np.ndarray, cell_m: float, x0_m: float, y0_m: float) -> BaseGeometry:
    """The valid cells' union: one rectangle per run of valid cells in a row, then their union."""
    rows = valid.shape[0]
    padded = np.zeros((rows, valid.shape[1] + 2), dtype=np.int8)
    padded[:, 1:-1] = valid
    step = np.diff(padded, axis=1)
    start_row, start_col = np.nonzero(step == 1)
    _end_row, end_col = np.nonzero(step == -1)  # nonzero scans row by row, so runs pair up in order
    north = y0_m + (rows - start_row) * cell_m
    boxes = shapely.box(x0_m + start_col * cell_m, north - cell_m, x0_m + end_col * cell_m, north)
    return shapely.union_all(boxes)


def coverage_on(grid: CellGrid, footprint: BaseGeometry) -> CellCoverage:
    """How much of each cell of ``grid`` ``footprint`` covers, exactly (up to floating point); one piece per
    partly covered cell."""
    shape = (grid.row_count, grid.column_count)
    fraction = np.zeros(shape)
    point_x, point_y = np.full(shape, np.nan), np.full(shape, np.nan)
    if not footprint.is_empty:
        crossed = _cells_near_outline(grid, footprint)
        # The cells the outline cannot cross: each connected stretch is in or out as a whole.
        labels, count = ndimage.label(~crossed)
        if count:
            rows, cols = np.nonzero(labels)
            first = np.unique(labels[rows, cols], return_index=True)[1]
            xs, ys = grid.centres_x_m()[cols[first]], grid.centres_y_m()[rows[first]]
            inside = np.concatenate([[False], shapely.contains_xy(footprint, xs, ys)])
            fraction[inside[labels]] = 1.0
        _clip_crossed_cells(grid, footprint, crossed, fraction, point_x, point_y)
    row, col = np.nonzero((fraction > 0.0) & (fraction < 1.0))
    area = fraction[row, col] * grid.cell_area_m2
    return CellCoverage(fraction, row, col, point_x[row, col], point_y[row, col], area)


def _cells_near_outline(grid: CellGrid, footprint: BaseGeometry) -> np.ndarray:
    """The cells within one cell of the outline's points taken at most a cell apart (all the outline may cross)."""
    size = grid.cell_size_m
    outline = shapely.segmentize(footprint.boundary, size)
    xy = shapely.get_coordinates(outline)
    col = np.floor((xy[:, 0] - grid.x0_m) / size).astype(np.int64)
    row = grid.row_count - 1 - np.floor((xy[:, 1] - grid.y0_m) / size).astype(np.int64)
    near = np.zeros((grid.row_count + 2, grid.column_count + 2), dtype=bool)
    near[np.clip(row, -1, grid.row_count) + 1, np.clip(col, -1, grid.column_count) + 1] = True
    near = ndimage.binary_dilation(near, structure=np.ones((3, 3), dtype=bool))
    return near[1:-1, 1:-1]


def _clip_crossed_cells(
    grid: CellGrid,
    footprint: BaseGeometry,
    crossed: np.ndarray,
    fraction: FloatArray,
    point_x: FloatArray,
    point_y: FloatArray,
) -> None:
    """Clip the footprint to each crossed cell, a row strip at a time (a strip holds a small part of a big outline)."""
    size = grid.cell_size_m
    west, east = grid.x0_m, grid.x0_m + grid.column_count * size
    for row in np.flatnonzero(crossed.any(axis=1)):
        south = grid.y0_m + (grid.row_count - 1 - row) * size
        strip = shapely.clip_by_rect(footprint, west, south, east, south + size)
        cols = np.flatnonzero(crossed[row])
        if strip.is_empty:
            continue
        left = grid.x0_m + cols * size
        pieces = shapely.intersection(strip, shapely.box(left, south, left + size, south + size))
        share = shapely.area(pieces) / grid.cell_area_m2
        share = np.where(share < _SLIVER_FRACTION, 0.0, np.where(share > 1.0 - _SLIVER_FRACTION, 1.0, share))
        fraction[row, cols] = share
        kept = (share > 0.0) & (share < 1.0)
        if kept.any():
            centroid = shapely.centroid(pieces[kept])
            outside = ~shapely.intersects(pieces[kept], centroid)
            centroid[outside] = shapely.point_on_surface(pieces[kept][outside])
            xy = shapely.get_coordinates(centroid)
            point_x[row, cols[kept]], point_y[row, cols[kept]] = xy[:, 0], xy[:, 1]
