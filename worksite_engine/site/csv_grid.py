"""Reading an uploaded CSV as a rectangular table of cells, for height grids and material grids.

Row 1 of the file is the grid's north row. Cells are separated by commas
(or semicolons or tabs, whichever the first line uses); blank lines at the
end are ignored, blank lines inside the grid and rows of unequal length are
refused, naming the line.
"""

from __future__ import annotations

import csv
import io

from worksite_engine.site.decoded_size import UNBOUNDED, DecodedSizeLimits
from worksite_engine.site.errors import ErrorType

_DELIMITERS = (",", ";", "\t")


def _declared_shape(data: bytes) -> tuple[int, int]:
    """Rows (lines, trailing blank ones too) and the first line's cells, counted on the bytes before decoding."""
    lines = data.count(b"\n") + (0 if data.endswith(b"\n") else 1)
    first_line = data.split(b"\n", 1)[0]
    delimiter = next((d.encode() for d in _DELIMITERS if d.encode() in first_line), b",")
    return lines, first_line.count(delimiter) + 1


def read_csv_cells(
    data: bytes, label: str, error: ErrorType, limits: DecodedSizeLimits = UNBOUNDED
) -> tuple[list[list[str]], list[int]]:
    """The cells of a rectangular CSV (stripped strings) and the file line of each row.

    Parameters
    ----------
    data
        The file's bytes (UTF-8, a byte-order mark allowed).
    label
        What the file is, for messages ("The height grid CSV").
    error
        Error class to raise (a :class:`SiteFileError` subclass).
    limits
        The most cells the grid may hold: its lines times its first line's cells are checked before
        the cells are read.
    """
    lines_count, width_guess = _declared_shape(data)
    limits.check_cells(lines_count, width_guess, label)
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError as problem:
        raise error(f"{label} is not UTF-8 text (byte {problem.start}); save it as a plain CSV file.") from None
    first_line = text.split("\n", 1)[0]
    delimiter = next((d for d in _DELIMITERS if d in first_line), ",")
    reader = csv.reader(io.StringIO(text), delimiter=delimiter)
    rows: list[list[str]] = []
    lines: list[int] = []
    blank_line: int | None = None
    for row in reader:
        if not any(cell.strip() for cell in row):
            blank_line = blank_line or reader.line_num
            continue
        if blank_line is not None:
            raise error(f"{label} line {blank_line} is blank inside the grid; remove it.", line=blank_line)
        rows.append([cell.strip() for cell in row])
        lines.append(reader.line_num)
    if not rows:
        raise error(f"{label} is empty.")
    width = len(rows[0])
    for row, line in zip(rows, lines, strict=True):
        if len(row) != width:
            raise error(
                f"{label} line {line} has {len(row)} cells but line {lines[0]} has {width}; "
                "every row of the grid must have the same number of cells.",
                line=line,
            )
    return rows, lines
