"""What height grids and material grids check alike: the cell size and origin, and the .npy array.

Each takes the error class to raise, so a height grid refuses with a
:class:`TerrainFileError` and a material grid with a :class:`MaterialMapError`,
and ``noun`` ("height grid", "material grid") names the upload in the message.
"""

from __future__ import annotations

import io
import math

import numpy as np

from worksite_engine.site.decoded_size import UNBOUNDED, DecodedSizeLimits
from worksite_engine.site.errors import ErrorType

# The finest grid cell read: 1 mm. No terrain or soil survey resolves finer, and far below it a cell's
# area underflows (1e-300 m cells have an area of 0, so a grid's area and volume come out as nothing).
MIN_GRID_CELL_SIZE_M = 1.0e-3
# The coarsest: 10 km, coarser than any site survey; it keeps a grid's extent and area far from overflow.
MAX_GRID_CELL_SIZE_M = 1.0e4


def check_cell_size(cell_size_m: float, label: str, error: ErrorType, *, field: str | None = None) -> float:
    """The cell size in m, once it lies within [MIN_GRID_CELL_SIZE_M, MAX_GRID_CELL_SIZE_M]; refuses otherwise."""
    if not (math.isfinite(cell_size_m) and MIN_GRID_CELL_SIZE_M <= cell_size_m <= MAX_GRID_CELL_SIZE_M):
        raise error(
            f"{label} has cells of {cell_size_m:.6g} m; the planner reads cells from {MIN_GRID_CELL_SIZE_M:g} m "
            f"to {MAX_GRID_CELL_SIZE_M:g} m: check the cell size and its unit.",
            field=field,
        )
    return float(cell_size_m)


def check_grid_placement(cell_size_m: float | None, x0_m: float, y0_m: float, noun: str, error: ErrorType) -> float:
    """The cell size, once it is a finite positive number and the origin finite; refuses otherwise."""
    if cell_size_m is None or not (math.isfinite(cell_size_m) and cell_size_m > 0.0):
        raise error(
            f"A {noun} does not state its cell size; give the cell size in metres (> 0), not {cell_size_m}.",
            field="cell_size_m",
        )
    if not (math.isfinite(x0_m) and math.isfinite(y0_m)):
        raise error(f"The {noun} origin must be finite numbers of metres.", field="origin")
    return check_cell_size(cell_size_m, f"The {noun}", error, field="cell_size_m")


def npy_shape(data: bytes) -> tuple[int, ...] | None:
    """The array shape a ``.npy`` file's header declares, read without its data; None if there is no such header."""
    stream = io.BytesIO(data)
    try:
        version = np.lib.format.read_magic(stream)
        if version == (1, 0):
            shape, _, _ = np.lib.format.read_array_header_1_0(stream)
        else:
            shape, _, _ = np.lib.format.read_array_header_2_0(stream)
    except Exception:  # not a .npy header: np.load below says so in its own words
        return None
    return tuple(int(n) for n in shape)


def load_npy_grid(
    data: bytes,
    label: str,
    dtype_kinds: str,
    expected: str,
    error: ErrorType,
    limits: DecodedSizeLimits = UNBOUNDED,
) -> np.ndarray:
    """A 2-D, non-empty ``.npy`` array of a dtype kind in ``dtype_kinds``; ``expected`` says what it should hold.

    Its header's shape is checked against ``limits`` before the array is read.
    """
    shape = npy_shape(data)
    if shape is not None and len(shape) == 2:
        limits.check_cells(shape[0], shape[1], label)
    try:
        array = np.load(io.BytesIO(data), allow_pickle=False)
    except Exception as problem:  # numpy raises ValueError/OSError/EOFError for bad files
        raise error(f"{label} could not be read as a NumPy .npy array ({problem}).") from None
    if not isinstance(array, np.ndarray) or array.ndim != 2 or array.size == 0 or array.dtype.kind not in dtype_kinds:
        raise error(
            f"{label} holds a {getattr(array, 'dtype', None)} array of shape {getattr(array, 'shape', None)}; "
            f"{expected}."
        )
    return array
