"""A raster grid in its own CRS, placed on the site's square metric grid.

A grid in the site's own base CRS (site unrotated) keeps its cells: only its unit and origin
change. Any other grid (another projection, a rotated local grid, or a geographic raster, whose
cells are not square on the ground and whose rows are not straight lines of site northing) is
resampled onto a north-up square grid in site metres:

- cell size: the smaller of the source cell's ground width and height at the raster's centre
  (measured in site metres), so no resolution is lost;
- each target cell takes the value at its centre, found by transforming the centre back into the
  source CRS (PROJ's inverse), as the **bilinear** interpolation of the four source cells around
  it where all four hold data, and the **nearest** source cell's value where one of them is
  nodata (the raster's edge, holes);
- a target cell is nodata where its centre lies in a nodata source cell or outside the raster,
  so the valid area is the source's valid area to within the cells along its outline.

Bilinear interpolation keeps every value within its neighbours' range (no overshoot at breaks
of slope, unlike cubic) and a plane exactly; its volume error on a smooth surface is second order
in the cell size.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from worksite_engine.site.decoded_size import UNBOUNDED, DecodedSizeLimits
from worksite_engine.site.errors import TerrainFileError
from worksite_engine.site.grid_upload import MIN_GRID_CELL_SIZE_M
from worksite_engine.site.site_crs import SiteTransform, crs_label

MAX_RESAMPLED_CELLS = 40_000_000  # about 1.3 GB of float64 working arrays at most; a site DEM is far smaller


@dataclass(frozen=True)
class SourceGrid:
    """A north-up raster in its own CRS's units (degrees for a geographic CRS).

    ``elevation_m`` row 0 is north, NaN = nodata; ``west``/``north`` the outer edges of the
    north-west cell; ``dx``/``dy`` the cell width and height (> 0).
    """

    elevation_m: NDArray[np.float64]
    west: float
    north: float
    dx: float
    dy: float


@dataclass(frozen=True)
class PlacedGrid:
    """A grid in site metres: the fields of a grid :class:`TerrainSurface`, and a note on how it was placed."""

    elevation_m: NDArray[np.float64]
    cell_size_m: float
    x0_m: float
    y0_m: float
    note: str | None


def place_grid(
    grid: SourceGrid,
    transform: SiteTransform | None,
    m_per_unit: float,
    label: str,
    limits: DecodedSizeLimits = UNBOUNDED,
) -> PlacedGrid:
    """Place ``grid`` on the site.

    ``transform`` None: the grid is in site coordinates, in units of ``m_per_unit`` metres. Otherwise its
    source CRS is the transform's, and ``m_per_unit`` is not used. A resampled grid is bounded by
    ``limits``' cells (and always by ``MAX_RESAMPLED_CELLS``) before it is built.
    """
    nrows = grid.elevation_m.shape[0]
    if transform is None or transform.is_similarity:
        factor = m_per_unit if transform is None else transform.source_m_per_unit
        assert factor is not None  # a similarity's source is the site's projected CRS
        if abs(grid.dx - grid.dy) <= 1.0e-9 * grid.dx:
            west_m, south_m = grid.west * factor, (grid.north - nrows * grid.dy) * factor
            if transform is not None:
                west_m, south_m = (float(v) for v in transform.site.from_base_m(np.array(west_m), np.array(south_m)))
            return PlacedGrid(grid.elevation_m, grid.dx * factor, float(west_m), float(south_m), None)
        if transform is None:
            raise TerrainFileError(
                f"{label} has non-square cells ({grid.dx:g} x {grid.dy:g}) and no CRS to resample it in; "
                "give its CRS in the upload's crs, or resample it to square cells."
            )
    return _resampled(grid, transform, label, limits)


def _resampled(grid: SourceGrid, transform: SiteTransform, label: str, limits: DecodedSizeLimits) -> PlacedGrid:
    nrows, ncols = grid.elevation_m.shape
    cell_m = _ground_cell_size_m(grid, transform)
    if not (math.isfinite(cell_m) and cell_m > 0.0):
        raise TerrainFileError(f"{label}'s cells have no size once transformed into the site's CRS; check its CRS.")
    if cell_m < MIN_GRID_CELL_SIZE_M:  # also keeps the target grid's row and column counts finite
        raise TerrainFileError(
            f"{label}'s cells are {cell_m:.3g} m once transformed into the site's CRS; the planner reads cells of "
            f"at least {MIN_GRID_CELL_SIZE_M:g} m: check the raster's pixel size and its CRS."
        )
    # The outline of the raster's cell centres, transformed, bounds the target grid.
    cols = np.arange(ncols, dtype=np.float64)
    rows = np.arange(nrows, dtype=np.float64)
    edge_col = np.concatenate([cols, cols, np.zeros(nrows), np.full(nrows, ncols - 1.0)])
    edge_row = np.concatenate([np.zeros(ncols), np.full(ncols, nrows - 1.0), rows, rows])
    x_site, y_site = transform.forward(grid.west + (edge_col + 0.5) * grid.dx, grid.north - (edge_row + 0.5) * grid.dy)
    x0_m = math.floor((float(x_site.min()) - 0.5 * cell_m) / cell_m) * cell_m
    y0_m = math.floor((float(y_site.min()) - 0.5 * cell_m) / cell_m) * cell_m
    out_cols = math.ceil((float(x_site.max()) + 0.5 * cell_m - x0_m) / cell_m)
    out_rows = math.ceil((float(y_site.max()) + 0.5 * cell_m - y0_m) / cell_m)
    if out_rows * out_cols > MAX_RESAMPLED_CELLS:
        raise TerrainFileError(
            f"{label} would need {out_rows:,} x {out_cols:,} cells of {cell_m:.3g} m in the site's CRS, more than "
            f"the planner resamples ({MAX_RESAMPLED_CELLS:,}); clip it to the site, or reproject it in a GIS."
        )
    limits.check_cells(out_rows, out_cols, f"{label}, resampled onto {cell_m:.3g} m cells in the site's CRS,")
    centre_x = x0_m + (np.arange(out_cols) + 0.5) * cell_m
    centre_y = y0_m + (out_rows - np.arange(out_rows) - 0.5) * cell_m  # row 0 north
    target_x, target_y = np.meshgrid(centre_x, centre_y)
    source_x, source_y = transform.inverse(target_x.ravel(), target_y.ravel())
    # Fractional (row, column) of each target centre, with cell centres at whole numbers.
    col_f = (source_x - grid.west) / grid.dx - 0.5
    row_f = (grid.north - source_y) / grid.dy - 0.5
    trimmed = _trimmed(_sample(grid.elevation_m, row_f, col_f).reshape(out_rows, out_cols))
    if trimmed is None:
        outside = transform.outside_area_of_use()  # the outline's transform above set where the raster lies
        if outside is not None:  # a wrong CRS, the file's or the site's: say which two were used (decision #818)
            raise TerrainFileError(
                f"{label}, read in {crs_label(transform.source)}, {outside}, so none of its cells falls on the "
                "site: check the file's CRS (the upload's crs, if the file declares none) and the site's.",
                field="crs",
            )
        raise TerrainFileError(f"{label} has no valid cell once placed on the site.")
    elevation, (top, left) = trimmed
    x0_trim = x0_m + left * cell_m
    y0_trim = y0_m + (out_rows - top - elevation.shape[0]) * cell_m
    note = (
        f"Resampled from {nrows} x {ncols} cells of {grid.dx:.6g} x {grid.dy:.6g} (source units) onto "
        f"{elevation.shape[0]} x {elevation.shape[1]} square cells of {cell_m:.4g} m in the site's frame: bilinear "
        "between the four nearest cells, the nearest cell at edges and holes (decision #86)."
    )
    return PlacedGrid(elevation, cell_m, float(x0_trim), float(y0_trim), note)


def _ground_cell_size_m(grid: SourceGrid, transform: SiteTransform) -> float:
    nrows, ncols = grid.elevation_m.shape
    x_c = grid.west + 0.5 * ncols * grid.dx
    y_c = grid.north - 0.5 * nrows * grid.dy
    x, y = transform.forward(np.array([x_c, x_c + grid.dx, x_c]), np.array([y_c, y_c, y_c + grid.dy]))
    width_m = math.hypot(x[1] - x[0], y[1] - y[0])
    height_m = math.hypot(x[2] - x[0], y[2] - y[0])
    return float(min(width_m, height_m))


def _sample(elevation: NDArray[np.float64], row_f: NDArray[np.float64], col_f: NDArray[np.float64]) -> NDArray:
    nrows, ncols = elevation.shape
    result = np.full(row_f.shape, np.nan)
    finite = np.isfinite(row_f) & np.isfinite(col_f)
    inside = finite & (row_f >= -0.5) & (row_f < nrows - 0.5) & (col_f >= -0.5) & (col_f < ncols - 0.5)
    index = np.flatnonzero(inside)
    r, c = row_f[index], col_f[index]
    nearest = elevation[
        np.clip(np.rint(r).astype(np.int64), 0, nrows - 1), np.clip(np.rint(c).astype(np.int64), 0, ncols - 1)
    ]
    r0 = np.clip(np.floor(r).astype(np.int64), 0, max(nrows - 2, 0))
    c0 = np.clip(np.floor(c).astype(np.int64), 0, max(ncols - 2, 0))
    r1, c1 = np.minimum(r0 + 1, nrows - 1), np.minimum(c0 + 1, ncols - 1)
    fr, fc = np.clip(r - r0, 0.0, 1.0), np.clip(c - c0, 0.0, 1.0)
    z00, z01, z10, z11 = elevation[r0, c0], elevation[r0, c1], elevation[r1, c0], elevation[r1, c1]
    bilinear = (1 - fr) * ((1 - fc) * z00 + fc * z01) + fr * ((1 - fc) * z10 + fc * z11)
    four_valid = np.isfinite(bilinear)
    result[index] = np.where(np.isfinite(nearest), np.where(four_valid, bilinear, nearest), np.nan)
    return result


def _trimmed(values: NDArray[np.float64]) -> tuple[NDArray[np.float64], tuple[int, int]] | None:
    """The grid without its all-nodata outer rows and columns, and the (row, column) it starts at."""
    valid = np.isfinite(values)
    if not valid.any():
        return None
    rows = np.flatnonzero(valid.any(axis=1))
    cols = np.flatnonzero(valid.any(axis=0))
    top, bottom, left, right = int(rows[0]), int(rows[-1]) + 1, int(cols[0]), int(cols[-1]) + 1
    return values[top:bottom, left:right], (top, left)
