"""The terrain of a site in site metres, and its summary.

A :class:`TerrainSurface` is either a TIN (triangles between surveyed points)
or a regular grid of elevations; every parser returns one, already in metres,
whatever unit and layout the upload used. :func:`summarize` gives the figures
a site manager checks after an upload (extent, areas, elevations, volume).

Conventions
-----------
- x = easting, y = northing, z = elevation, all in metres.
- A grid's ``elevation_m[0]`` is its **north** row (as ESRI grids, GeoTIFFs
  and the CSV uploads store it) and ``elevation_m[:, 0]`` its west column;
  ``x0_m``/``y0_m`` is the lower-left (south-west) **corner** of the grid,
  so cell (i, j) covers x in x0 + [j, j + 1] * cell and
  y in y0 + [nrows - 1 - i, nrows - i] * cell. NaN marks nodata.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from worksite_engine.site.tin_geometry import (
    FloatArray,
    IndexArray,
    area_weighted_mean_elevation_m,
    plan_areas_m2,
    surface_areas_m2,
    volume_above_datum_m3,
)


def _frozen_copy(values: Any, dtype: type) -> Any:
    array: np.ndarray = np.array(values, dtype=dtype, copy=True)
    array.setflags(write=False)
    return array


@dataclass(frozen=True, eq=False)
class TerrainSurface:
    """A terrain surface in site metres: a TIN or a regular grid, with where it came from.

    Parameters
    ----------
    source_format
        Parser that read it: ``landxml``, ``esri_ascii_grid``, ``geotiff``,
        ``stl``/``obj``/``ply``/``glb``, ``height_grid_csv`` or ``height_grid_npy``.
    source_linear_unit
        Unit the file's numbers were in before conversion (``meter``, ``foot``, ``USSurveyFoot`` ...).
    vertices_m, faces
        TIN only: (N, 3) float64 points (x = easting, y = northing, z = elevation, m) and (M, 3)
        int64 indexes into them.
    elevation_m, cell_size_m, x0_m, y0_m
        Grid only: 2D elevations in m (row 0 north, NaN = nodata), square cell size in m and the
        lower-left corner of the grid in m.
    surface_name
        Name of the surface in the file (LandXML), if any.
    crs
        From a parser: the CRS the file declares, as written (``EPSG:3857``, WKT), if any. Once placed on
        the site (:func:`~worksite_engine.site.site_placement.place_terrain`): the CRS it was transformed
        from, as ``EPSG:3857 (WGS 84 / Pseudo-Mercator)``, or None when it was in site coordinates.
    notes
        What was converted, assumed or skipped, one sentence each, to show after the upload.
    unit_notes
        The sentences of ``notes`` that say how the file's own unit was read for x, y and elevations. Placement
        replaces them when a CRS's axis unit governs x and y instead (decision #816).
    elevation_linear_unit
        Unit of the file's elevations where it differs from ``source_linear_unit`` (LandXML's elevationUnit).
    skipped_invisible_face_count
        LandXML faces marked invisible (``<F i="1">``) and left out.
    """

    source_format: str
    source_linear_unit: str
    vertices_m: FloatArray | None = None
    faces: IndexArray | None = None
    elevation_m: FloatArray | None = None
    cell_size_m: float | None = None
    x0_m: float = 0.0
    y0_m: float = 0.0
    surface_name: str | None = None
    crs: str | None = None
    notes: tuple[str, ...] = field(default_factory=tuple)
    skipped_invisible_face_count: int = 0
    unit_notes: tuple[str, ...] = ()
    elevation_linear_unit: str | None = None

    def __post_init__(self) -> None:
        is_tin = self.vertices_m is not None or self.faces is not None
        is_grid = self.elevation_m is not None
        if is_tin == is_grid:
            raise ValueError("a TerrainSurface is either a TIN (vertices_m, faces) or a grid (elevation_m)")
        if is_tin:
            if self.vertices_m is None or self.faces is None:
                raise ValueError("a TIN needs both vertices_m and faces")
            vertices = _frozen_copy(self.vertices_m, np.float64)
            faces = _frozen_copy(self.faces, np.int64)
            if vertices.ndim != 2 or vertices.shape[1] != 3 or faces.ndim != 2 or faces.shape[1] != 3:
                raise ValueError(f"TIN arrays must be (N, 3) and (M, 3), got {vertices.shape} and {faces.shape}")
            if faces.size and (faces.min() < 0 or faces.max() >= len(vertices)):
                raise ValueError("TIN faces refer to vertices that do not exist")
            object.__setattr__(self, "vertices_m", vertices)
            object.__setattr__(self, "faces", faces)
        else:
            elevation = _frozen_copy(self.elevation_m, np.float64)
            if elevation.ndim != 2:
                raise ValueError(f"a grid's elevation_m must be 2D, got shape {elevation.shape}")
            if self.cell_size_m is None or not self.cell_size_m > 0.0:
                raise ValueError("a grid needs a positive cell_size_m")
            object.__setattr__(self, "elevation_m", elevation)
        object.__setattr__(self, "notes", tuple(self.notes))

    @property
    def kind(self) -> str:
        """``"tin"`` or ``"grid"``."""
        return "grid" if self.elevation_m is not None else "tin"


@dataclass(frozen=True)
class TerrainSummary:
    """Figures describing a terrain surface; all lengths in m, areas in m^2, volumes in m^3.

    The extent is that of the points used by faces (TIN) or of the whole grid,
    nodata cells included (grid). ``surface_area_3d_m2`` is None for grids.
    ``elevation_mean_m`` is area-weighted: integral of z dA / plan area (for a
    grid, the mean over valid cells). ``volume_above_datum_m3`` is the
    integral of max(z - datum_m, 0) over the plan area.
    """

    kind: str
    min_x_m: float
    max_x_m: float
    min_y_m: float
    max_y_m: float
    width_m: float
    length_m: float
    planimetric_area_m2: float
    surface_area_3d_m2: float | None
    elevation_min_m: float
    elevation_max_m: float
    elevation_mean_m: float
    datum_m: float
    volume_above_datum_m3: float
    point_count: int
    face_count: int
    skipped_invisible_face_count: int
    valid_cell_count: int
    nodata_cell_count: int

    @property
    def extent_m(self) -> tuple[float, float, float, float]:
        """``(min_x_m, min_y_m, max_x_m, max_y_m)``."""
        return (self.min_x_m, self.min_y_m, self.max_x_m, self.max_y_m)

    def as_dict(self) -> dict[str, str | float | int | None]:
        """The summary as plain Python values (str, float, int, None), ready for JSON."""
        return asdict(self)


def summarize(surface: TerrainSurface, datum_m: float | None = None) -> TerrainSummary:
    """Summarise a terrain surface.

    Parameters
    ----------
    surface
        The terrain, in site metres.
    datum_m
        Elevation (m) above which ``volume_above_datum_m3`` is measured;
        default the surface's lowest elevation.

    Returns
    -------
    TerrainSummary
        Extent, areas (m^2), elevations (m), volume above the datum (m^3) and counts.
    """
    if surface.kind == "tin":
        assert surface.vertices_m is not None and surface.faces is not None
        return _summarize_tin(surface, surface.vertices_m, surface.faces, datum_m)
    assert surface.elevation_m is not None and surface.cell_size_m is not None
    return _summarize_grid(surface.elevation_m, surface.cell_size_m, surface.x0_m, surface.y0_m, datum_m)


def _summarize_tin(
    surface: TerrainSurface, vertices_m: FloatArray, faces: IndexArray, datum_m: float | None
) -> TerrainSummary:
    used = vertices_m[np.unique(faces)]
    z_min_m = float(used[:, 2].min())
    datum = z_min_m if datum_m is None else float(datum_m)
    min_x, min_y = used[:, 0].min(), used[:, 1].min()
    max_x, max_y = used[:, 0].max(), used[:, 1].max()
    return TerrainSummary(
        kind="tin",
        min_x_m=float(min_x),
        max_x_m=float(max_x),
        min_y_m=float(min_y),
        max_y_m=float(max_y),
        width_m=float(max_x - min_x),
        length_m=float(max_y - min_y),
        planimetric_area_m2=float(plan_areas_m2(vertices_m, faces).sum()),
        surface_area_3d_m2=float(surface_areas_m2(vertices_m, faces).sum()),
        elevation_min_m=z_min_m,
        elevation_max_m=float(used[:, 2].max()),
        elevation_mean_m=area_weighted_mean_elevation_m(vertices_m, faces),
        datum_m=datum,
        volume_above_datum_m3=volume_above_datum_m3(vertices_m, faces, datum),
        point_count=len(vertices_m),
        face_count=len(faces),
        skipped_invisible_face_count=surface.skipped_invisible_face_count,
        valid_cell_count=0,
        nodata_cell_count=0,
    )


def _summarize_grid(
    elevation_m: FloatArray, cell_size_m: float, x0_m: float, y0_m: float, datum_m: float | None
) -> TerrainSummary:
    valid = elevation_m[np.isfinite(elevation_m)]
    z_min_m = float(valid.min())
    datum = z_min_m if datum_m is None else float(datum_m)
    cell_area_m2 = cell_size_m * cell_size_m
    nrows, ncols = elevation_m.shape
    width_m, length_m = ncols * cell_size_m, nrows * cell_size_m
    return TerrainSummary(
        kind="grid",
        min_x_m=float(x0_m),
        max_x_m=float(x0_m + width_m),
        min_y_m=float(y0_m),
        max_y_m=float(y0_m + length_m),
        width_m=float(width_m),
        length_m=float(length_m),
        planimetric_area_m2=float(valid.size * cell_area_m2),
        surface_area_3d_m2=None,
        elevation_min_m=z_min_m,
        elevation_max_m=float(valid.max()),
        elevation_mean_m=float(valid.mean()),
        datum_m=datum,
        volume_above_datum_m3=float(np.maximum(valid - datum, 0.0).sum() * cell_area_m2),
        point_count=0,
        face_count=0,
        skipped_invisible_face_count=0,
        valid_cell_count=int(valid.size),
        nodata_cell_count=int(elevation_m.size - valid.size),
    )
