"""ESRI ASCII grid DEMs (``.asc``, the Arc/Info ASCII grid).

A header of ``key value`` lines (``ncols``, ``nrows``, ``xllcorner`` or
``xllcenter``, ``yllcorner`` or ``yllcenter``, ``cellsize`` and optionally
``NODATA_value``; keys in any case and order), then ``nrows`` x ``ncols``
elevations, north row first, separated by any blanks and wrapped across
lines in any way. The format states no unit: coordinates, cell size and
elevations are read in ``linear_unit`` (metres unless told otherwise).
"""

from __future__ import annotations

import numpy as np

from worksite_engine.site.decoded_size import UNBOUNDED, DecodedSizeLimits
from worksite_engine.site.errors import TerrainFileError
from worksite_engine.site.linear_units import conversion_notes, metres_per_unit
from worksite_engine.site.terrain_checks import check_grid
from worksite_engine.site.terrain_surface import TerrainSurface

_HEADER_KEYS = ("ncols", "nrows", "xllcorner", "xllcenter", "yllcorner", "yllcenter", "cellsize", "nodata_value")
_GDAL_CELL_KEYS = ("dx", "dy")  # GDAL writes these instead of cellsize for non-square cells


def parse_esri_ascii_grid(
    data: bytes,
    *,
    nodata: float | None = None,
    linear_unit: str | None = None,
    limits: DecodedSizeLimits = UNBOUNDED,
) -> TerrainSurface:
    """Read an ESRI ASCII grid into a terrain grid in metres.

    Parameters
    ----------
    data
        The file's bytes.
    nodata
        A further value meaning "no data" besides the header's ``NODATA_value``.
    linear_unit
        Unit of coordinates, cell size and elevations; default metre.
    limits
        The most cells the grid may hold: the header's ncols x nrows is checked before any value is read.

    Returns
    -------
    TerrainSurface
        A grid: row 0 north, NaN where a cell holds the nodata value.

    Raises
    ------
    TerrainFileError
        A missing or bad header, a non-numeric, NaN or infinite value (with its
        line), more or fewer values than the header declares, or no valid cell.
    DecodedSizeError
        The header declares more cells than ``limits`` allow.
    """
    lines = data.decode("latin-1").splitlines()
    header, first_data_line = _header(lines)
    ncols = _count(header, "ncols")
    nrows = _count(header, "nrows")
    limits.check_cells(nrows, ncols, "The ESRI ASCII grid's header")
    cell_size = _cell_size(header)
    unit = linear_unit or "meter"
    factor = metres_per_unit(unit)
    values = _values(lines, first_data_line, ncols * nrows, ncols, nrows)
    elevation = values.reshape(nrows, ncols)
    notes = []
    nodata_values = [value for value in (header.get("nodata_value"), nodata) if value is not None]
    for nodata_value in nodata_values:
        elevation[elevation == nodata_value] = np.nan
    if not nodata_values:
        notes.append("The header has no NODATA_value, so every cell was read as an elevation.")
    x0 = header["xllcorner"] if "xllcorner" in header else header["xllcenter"] - 0.5 * cell_size
    y0 = header["yllcorner"] if "yllcorner" in header else header["yllcenter"] - 0.5 * cell_size
    if linear_unit is None:
        unit_notes = ["ESRI ASCII grids do not state a unit; coordinates and elevations were read as metres."]
    else:
        unit_notes = conversion_notes(unit, unit)
    notes.extend(unit_notes)
    elevation_m = elevation * factor
    check_grid(elevation_m, cell_size * factor, "The ESRI ASCII grid")
    return TerrainSurface(
        source_format="esri_ascii_grid",
        source_linear_unit=unit,
        unit_notes=tuple(unit_notes),
        elevation_m=elevation_m,
        cell_size_m=cell_size * factor,
        x0_m=x0 * factor,
        y0_m=y0 * factor,
        notes=tuple(notes),
    )


def _header(lines: list[str]) -> tuple[dict[str, float], int]:
    """Header values by lower-case key, and the index of the first data line."""
    header: dict[str, float] = {}
    index = 0
    for index, line in enumerate(lines):
        words = line.split()
        if not words:
            continue
        key = words[0].lower()
        if not key[0].isalpha() or key in ("nan", "inf", "infinity", "-nan"):
            break
        if key not in _HEADER_KEYS + _GDAL_CELL_KEYS or len(words) != 2:
            raise TerrainFileError(
                f"ESRI ASCII grid line {index + 1}: {line.strip()[:60]!r} is not a header line "
                f"('key value' with key one of {', '.join(_HEADER_KEYS)}).",
                line=index + 1,
            )
        if key in header:
            raise TerrainFileError(f"ESRI ASCII grid line {index + 1}: {words[0]} is given twice.", line=index + 1)
        try:
            header[key] = float(words[1])
        except ValueError:
            raise TerrainFileError(
                f"ESRI ASCII grid line {index + 1}: {words[0]} is {words[1]!r}, which is not a number.",
                line=index + 1,
                field=words[0],
            ) from None
        if not np.isfinite(header[key]):
            raise TerrainFileError(
                f"ESRI ASCII grid line {index + 1}: {words[0]} must be a finite number, not {words[1]!r}.",
                line=index + 1,
                field=words[0],
            )
    else:
        index = len(lines)
    missing = [
        name
        for name, keys in (
            ("ncols", ("ncols",)),
            ("nrows", ("nrows",)),
            ("xllcorner or xllcenter", ("xllcorner", "xllcenter")),
            ("yllcorner or yllcenter", ("yllcorner", "yllcenter")),
            ("cellsize", ("cellsize", "dx")),
        )
        if not any(key in header for key in keys)
    ]
    if missing:
        raise TerrainFileError(
            f"The file is not a complete ESRI ASCII grid: its header lacks {', '.join(missing)}.", line=index + 1
        )
    for a, b in (("xllcorner", "xllcenter"), ("yllcorner", "yllcenter")):
        if a in header and b in header:
            raise TerrainFileError(f"The ESRI ASCII grid header gives both {a} and {b}; keep one.")
    return header, index


def _count(header: dict[str, float], key: str) -> int:
    value = header[key]
    if value != int(value) or value < 1:
        raise TerrainFileError(f"The ESRI ASCII grid header says {key} {value:g}; it must be a whole number >= 1.")
    return int(value)


def _cell_size(header: dict[str, float]) -> float:
    if "cellsize" in header:
        size = header["cellsize"]
    else:
        size = header["dx"]
        if header.get("dy", size) != size:
            raise TerrainFileError(
                f"The ESRI ASCII grid has non-square cells (dx {size:g}, dy {header['dy']:g}); "
                "resample it to square cells."
            )
    if size <= 0.0:
        raise TerrainFileError(f"The ESRI ASCII grid header says cellsize {size:g}; it must be positive.")
    return size


def _values(lines: list[str], first: int, expected: int, ncols: int, nrows: int) -> np.ndarray:
    """All values after the header as float64, checked for count and finiteness."""
    tokens = " ".join(lines[first:]).split()
    try:
        values = np.array(tokens, dtype=np.float64)
    except ValueError:
        line, token = _first_bad_token(lines, first)
        raise TerrainFileError(
            f"ESRI ASCII grid line {line}: {token[:30]!r} is not a number; every value after the header must be one.",
            line=line,
        ) from None
    if values.size != expected:
        hint = "the file looks truncated" if values.size < expected else "the header's ncols or nrows is wrong"
        raise TerrainFileError(
            f"The ESRI ASCII grid header declares {ncols} columns x {nrows} rows = {expected:,} values, "
            f"but the file holds {values.size:,}; {hint}."
        )
    bad = np.flatnonzero(~np.isfinite(values))
    if bad.size:
        line = _line_of_value(lines, first, int(bad[0]))
        raise TerrainFileError(
            f"ESRI ASCII grid line {line}: the value {tokens[int(bad[0])]!r} is not a finite number; "
            "write missing cells as the NODATA_value.",
            line=line,
        )
    return values


def _first_bad_token(lines: list[str], first: int) -> tuple[int, str]:
    for index in range(first, len(lines)):
        for token in lines[index].split():
            try:
                float(token)
            except ValueError:
                return index + 1, token
    raise AssertionError("a token failed to convert as a whole but not alone")


def _line_of_value(lines: list[str], first: int, value_index: int) -> int:
    seen = 0
    for index in range(first, len(lines)):
        seen += len(lines[index].split())
        if seen > value_index:
            return index + 1
    return len(lines)
