"""Material grids: one soil class per cell, as CSV or a NumPy ``.npy`` array.

A cell holds a soil-class id as text (``lean_clay``; case, blanks and
hyphens forgiven), an integer code (index into ``SOIL_CLASS_IDS``:
0 = gravel ... 5 = fat_clay), or a value that ``class_mapping`` maps to an
id. Row 1 (array row 0) is the north edge, as for height grids; ``x0_m``/
``y0_m`` is the lower-left corner. Every cell must name a class.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from worksite_engine.site.csv_grid import read_csv_cells
from worksite_engine.site.decoded_size import UNBOUNDED, DecodedSizeLimits
from worksite_engine.site.errors import MaterialMapError, UnknownSoilClassError
from worksite_engine.site.file_type import file_type_of
from worksite_engine.site.grid_upload import check_grid_placement, load_npy_grid
from worksite_engine.site.material_map import MaterialMap
from worksite_engine.site.soil_classes import SOIL_CLASS_IDS, normalise_soil_class

MATERIAL_GRID_FILE_TYPES = ("csv", "npy")
_LOCATIONS_SHOWN = 3  # cells named per unknown value: enough to find them, short enough to read


def parse_material_grid(
    data: bytes,
    filename_or_type: str,
    *,
    cell_size_m: float | None,
    x0_m: float = 0.0,
    y0_m: float = 0.0,
    class_mapping: Mapping[str, str] | None = None,
    limits: DecodedSizeLimits = UNBOUNDED,
) -> MaterialMap:
    """Read a CSV or .npy grid of soil classes.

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
    class_mapping
        File value (as text, e.g. ``"3"`` or ``"CL"``) -> soil-class id.
    limits
        The most cells the grid may hold, checked before its cells are read.

    Returns
    -------
    MaterialMap
        Grid form, codes indexing ``SOIL_CLASS_IDS``.

    Raises
    ------
    UnknownSoilClassError
        Cells whose value is no soil class, naming the values and cells.
    MaterialMapError
        No or bad cell size, unreadable file, an empty cell, or a mapping to an unknown class.
    """
    file_type = file_type_of(filename_or_type, MATERIAL_GRID_FILE_TYPES, "material grid file", MaterialMapError)
    cell_size_m = check_grid_placement(cell_size_m, x0_m, y0_m, "material grid", MaterialMapError)
    mapping = _checked_mapping(class_mapping)
    label = f"The material grid {file_type.upper()}"
    cells = _csv_cells(data, label, limits) if file_type == "csv" else _npy_cells(data, label, limits)
    values, first_cell, inverse = np.unique(cells, return_index=True, return_inverse=True)
    codes_of_values = np.empty(len(values), dtype=np.int8)
    unknown: list[int] = []
    for index, value in enumerate(values.tolist()):
        code = _code(str(value), mapping)
        if code is None:
            unknown.append(index)
        else:
            codes_of_values[index] = code
    inverse = inverse.reshape(cells.shape)
    if unknown:
        unknown.sort(key=lambda index: first_cell[index])  # in reading order, as the user will look for them
        _refuse_unknown(label, values, unknown, inverse)
    notes = ["Row 1 of the grid was taken as its north edge."]
    return MaterialMap(
        source_format=f"material_grid_{file_type}",
        class_codes=codes_of_values[inverse],
        cell_size_m=cell_size_m,
        x0_m=float(x0_m),
        y0_m=float(y0_m),
        notes=tuple(notes),
    )


def _checked_mapping(class_mapping: Mapping[str, str] | None) -> dict[str, str]:
    mapping: dict[str, str] = {}
    for key, target in (class_mapping or {}).items():
        class_id = normalise_soil_class(str(target))
        if class_id is None:
            raise MaterialMapError(
                f"The class mapping sends {key!r} to {target!r}, which is not a soil class; "
                f"use one of {', '.join(SOIL_CLASS_IDS)}.",
                field="class_mapping",
            )
        mapping[str(key)] = class_id
    return mapping


def _code(value: str, mapping: dict[str, str]) -> int | None:
    class_id = mapping.get(value) or normalise_soil_class(value)
    if class_id is not None:
        return SOIL_CLASS_IDS.index(class_id)
    if value.lstrip("-").isdigit() and 0 <= int(value) < len(SOIL_CLASS_IDS):
        return int(value)
    return None


def _refuse_unknown(label: str, values: np.ndarray, unknown: list[int], inverse: np.ndarray) -> None:
    found: list[str] = []
    locations: list[tuple[str, ...]] = []
    for index in unknown:
        cells = np.argwhere(inverse == index)
        where = tuple(f"row {row + 1}, column {column + 1}" for row, column in cells[:_LOCATIONS_SHOWN].tolist())
        more = f" and {len(cells) - _LOCATIONS_SHOWN} more" if len(cells) > _LOCATIONS_SHOWN else ""
        found.append(f"{str(values[index])!r} ({'; '.join(where)}{more})")
        locations.append(where)
    raise UnknownSoilClassError(
        f"{label} holds values that are no soil class: {', '.join(found)}. Use one of "
        f"{', '.join(SOIL_CLASS_IDS)} or their codes 0-{len(SOIL_CLASS_IDS) - 1}, or map the file's values to them.",
        values=tuple(str(values[index]) for index in unknown),
        locations=tuple(locations),
        field="class_mapping",
    )


def _csv_cells(data: bytes, label: str, limits: DecodedSizeLimits) -> np.ndarray:
    rows, lines = read_csv_cells(data, label, MaterialMapError, limits)
    for index, (row, line) in enumerate(zip(rows, lines, strict=True)):
        for column, cell in enumerate(row):
            if not cell:
                raise MaterialMapError(
                    f"{label} row {index + 1}, column {column + 1} is empty; every cell needs a soil class.",
                    line=line,
                    column=column + 1,
                )
    return np.array(rows, dtype=str)


def _npy_cells(data: bytes, label: str, limits: DecodedSizeLimits) -> np.ndarray:
    expected = "a material grid is a 2D array of integer codes or class names"
    return load_npy_grid(data, label, "iuU", expected, MaterialMapError, limits).astype(str)
