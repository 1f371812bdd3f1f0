"""Height grids: a table of elevations as CSV or a NumPy ``.npy`` array, with a given cell size.

Convention: the first row (CSV line 1, array row 0) is the **north** edge
and the first column the west edge, as a map is read; ``x0_m``/``y0_m`` is
the grid's lower-left (south-west) corner. Cell size and origin are in
metres (their names say so); the elevations are in ``linear_unit``
(metres by default).

An empty cell, text, NaN or infinity is refused naming its row and column:
missing ground must be said on purpose, by a declared ``nodata`` value
(``nodata=nan`` declares NaN cells as nodata).
"""

from __future__ import annotations

import math

import numpy as np

from worksite_engine.site.csv_grid import read_csv_cells
from worksite_engine.site.decoded_size import UNBOUNDED, DecodedSizeLimits
from worksite_engine.site.errors import TerrainFileError
from worksite_engine.site.file_type import file_type_of
from worksite_engine.site.grid_upload import check_grid_placement, load_npy_grid
from worksite_engine.site.linear_units import metres_per_unit
from worksite_engine.site.terrain_checks import check_grid
from worksite_engine.site.terrain_surface import TerrainSurface

HEIGHT_GRID_FILE_TYPES = ("csv", "npy")


def parse_height_grid(
    data: bytes,
    filename_or_type: str,
    *,
    cell_size_m: float | None,
    x0_m: float = 0.0,
    y0_m: float = 0.0,
    nodata: float | None = None,
    linear_unit: str | None = None,
    limits: DecodedSizeLimits = UNBOUNDED,
) -> TerrainSurface:
    """Read a CSV or .npy height grid into a terrain grid in metres.

    Parameters
    ----------
    data
        The file's bytes.
    filename_or_type
        The upload's file name or its type, ``csv`` or ``npy``.
    cell_size_m
        Side of a (square) cell in m; required.
    x0_m, y0_m
        Lower-left corner of the grid in site metres.
    nodata
        Value that marks a cell without data (NaN allowed); other non-finite cells are refused.
    linear_unit
        Unit of the elevations; default metre.
    limits
        The most cells the grid may hold, checked before its cells are read.

    Returns
    -------
    TerrainSurface
        A grid, row 0 north, NaN for nodata.

    Raises
    ------
    TerrainFileError
        No or bad cell size, a malformed table, an empty, non-numeric or non-finite cell
        (with row and column), or no valid cell.
    """
    file_type = file_type_of(filename_or_type, HEIGHT_GRID_FILE_TYPES, "height grid file", TerrainFileError)
    cell_size_m = check_grid_placement(cell_size_m, x0_m, y0_m, "height grid", TerrainFileError)
    label = f"The height grid {file_type.upper()}"
    values = _csv_values(data, label, limits) if file_type == "csv" else _npy_values(data, label, limits)
    nodata_is_nan = nodata is not None and math.isnan(nodata)
    bad = ~np.isfinite(values)
    if nodata_is_nan:
        bad &= ~np.isnan(values)
    if bad.any():
        row, column = (int(index) for index in np.argwhere(bad)[0])
        raise TerrainFileError(
            f"{label} row {row + 1}, column {column + 1} holds {values[row, column]}; "
            f"{int(bad.sum())} cell(s) are not finite numbers. Fill them, or declare the value that marks "
            "missing cells as nodata.",
            line=row + 1,
            column=column + 1,
        )
    if nodata is not None and not nodata_is_nan:
        values[values == nodata] = np.nan
    unit = linear_unit or "meter"
    factor = metres_per_unit(unit)
    notes = ["Row 1 of the grid was taken as its north edge."]
    if linear_unit is None:
        notes.append("Height grids do not state a unit; elevations were read as metres.")
    elif factor != 1.0:
        notes.append(f"Converted elevations from {unit} to metres (1 {unit} = {factor!r} m).")
    elevation_m = values * factor
    check_grid(elevation_m, cell_size_m, label)
    return TerrainSurface(
        source_format=f"height_grid_{file_type}",
        source_linear_unit=unit,
        elevation_m=elevation_m,
        cell_size_m=cell_size_m,
        x0_m=float(x0_m),
        y0_m=float(y0_m),
        notes=tuple(notes),
    )


def _csv_values(data: bytes, label: str, limits: DecodedSizeLimits) -> np.ndarray:
    rows, lines = read_csv_cells(data, label, TerrainFileError, limits)
    values = np.empty((len(rows), len(rows[0])), dtype=np.float64)
    for index, (row, line) in enumerate(zip(rows, lines, strict=True)):
        for column, cell in enumerate(row):
            if not cell:
                raise TerrainFileError(
                    f"{label} row {index + 1}, column {column + 1} is empty; every cell needs an elevation "
                    "(or the declared nodata value).",
                    line=line,
                    column=column + 1,
                )
            try:
                values[index, column] = float(cell)
            except ValueError:
                hint = " (remove the header row: the grid holds only numbers)" if index == 0 else ""
                raise TerrainFileError(
                    f"{label} row {index + 1}, column {column + 1} is {cell[:30]!r}, not a number{hint}.",
                    line=line,
                    column=column + 1,
                ) from None
    return values


def _npy_values(data: bytes, label: str, limits: DecodedSizeLimits) -> np.ndarray:
    array = load_npy_grid(data, label, "iuf", "a height grid is a 2D array of numbers", TerrainFileError, limits)
    return array.astype(np.float64)
