"""What height grids and material grids check alike: the cell size and origin, and the .npy array.

Each takes the error class to raise, so a height grid refuses with a
:class:`TerrainFileError` and a material grid with a :class:`MaterialMapError`,
and ``noun`` ("height grid", "material grid") names the upload in the message.
"""

from __future__ import annotations

import io
import math

import numpy as np

from worksite_engine.site.errors import ErrorType


def check_grid_placement(cell_size_m: float | None, x0_m: float, y0_m: float, noun: str, error: ErrorType) -> float:
    """The cell size, once it is a finite positive number and the origin finite; refuses otherwise."""
    if cell_size_m is None or not (math.isfinite(cell_size_m) and cell_size_m > 0.0):
        raise error(
            f"A {noun} does not state its cell size; give the cell size in metres (> 0), not {cell_size_m}.",
            field="cell_size_m",
        )
    if not (math.isfinite(x0_m) and math.isfinite(y0_m)):
        raise error(f"The {noun} origin must be finite numbers of metres.", field="origin")
    return float(cell_size_m)


def load_npy_grid(data: bytes, label: str, dtype_kinds: str, expected: str, error: ErrorType) -> np.ndarray:
    """A 2-D, non-empty ``.npy`` array of a dtype kind in ``dtype_kinds``; ``expected`` says what it should hold."""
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
