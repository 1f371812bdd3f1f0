"""Checks every terrain parser applies before building a TerrainSurface.

They turn numerically unusable uploads (no faces, NaN coordinates, a surface
that is a line or a point in plan) into a :class:`TerrainFileError` whose
message names the format, so the parsers need not repeat them.
"""

from __future__ import annotations

import numpy as np

from worksite_engine.site.errors import TerrainFileError
from worksite_engine.site.grid_upload import check_cell_size
from worksite_engine.site.tin_geometry import FloatArray, IndexArray, plan_areas_m2

# Below this a surface is a sliver, not a site; real exports are never this thin.
_MIN_EXTENT_M = 1.0e-3


def check_tin(vertices_m: FloatArray, faces: IndexArray, label: str) -> None:
    """Refuse a TIN (already in metres) with no faces, non-finite coordinates or no plan extent.

    ``label`` is the format as a site manager knows it ("LandXML surface 'EG'", "STL mesh").
    """
    if len(faces) == 0:
        raise TerrainFileError(f"{label} has no faces (triangles); export the surface as a triangulated TIN or mesh.")
    bad = ~np.isfinite(vertices_m).all(axis=1)
    if bad.any():
        first = int(np.flatnonzero(bad)[0])
        raise TerrainFileError(
            f"{label} has {int(bad.sum())} point(s) with a non-finite coordinate (NaN or infinity), "
            f"the first being point {first + 1} {vertices_m[first].tolist()}; fix or remove them before uploading."
        )
    used = vertices_m[np.unique(faces)]
    width_m = float(np.ptp(used[:, 0]))
    length_m = float(np.ptp(used[:, 1]))
    if width_m < _MIN_EXTENT_M or length_m < _MIN_EXTENT_M:
        raise TerrainFileError(
            f"{label} is {width_m:.3g} m wide and {length_m:.3g} m long in plan, so it is not a ground surface; "
            "check that the file is the terrain and that z (elevation) is its vertical axis."
        )
    if float(plan_areas_m2(vertices_m, faces).sum()) <= _MIN_EXTENT_M**2:
        raise TerrainFileError(f"{label} has no plan area (every triangle is vertical or degenerate).")


def check_grid(elevation_m: FloatArray, cell_size_m: float, label: str) -> None:
    """Refuse a grid (already in metres, NaN = nodata) that is empty, all nodata, or has a bad cell size.

    A cell size outside what :func:`~worksite_engine.site.grid_upload.check_cell_size` reads is refused too.
    """
    if elevation_m.ndim != 2 or elevation_m.size == 0:
        raise TerrainFileError(f"{label} holds no cells.")
    check_cell_size(cell_size_m, label, TerrainFileError)
    if np.isinf(elevation_m).any():
        raise TerrainFileError(f"{label} holds infinite elevations; replace them with the nodata value.")
    if np.isnan(elevation_m).all():
        raise TerrainFileError(
            f"{label} has no valid cells: all {elevation_m.size} are nodata; check the nodata value and the file."
        )
