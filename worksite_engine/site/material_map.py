"""Material (soil) maps of a site, and what they say about it.

A :class:`MaterialMap` is either a grid of soil-class codes (index into
:data:`~worksite_engine.site.soil_classes.SOIL_CLASS_IDS`, row 0 north, as
terrain grids) or, per soil class, the (multi)polygon it covers, in site
metres. :func:`summarize_material` gives the area and share of each class,
optionally only within a terrain's extent; :func:`check_material_extent`
refuses a map that does not fit the terrain it is uploaded for.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any

import numpy as np
import shapely
from shapely.geometry import box
from shapely.geometry.base import BaseGeometry

from worksite_engine.site.errors import ExtentMismatchError
from worksite_engine.site.soil_classes import SOIL_CLASS_IDS
from worksite_engine.site.terrain_surface import TerrainSummary

Extent = tuple[float, float, float, float]  # (min_x_m, min_y_m, max_x_m, max_y_m)

# A material grid may differ from the terrain's extent by one of its cells or 1 % of the extent, whichever is more:
# grids exported from different tools round their edges differently.
EXTENT_TOLERANCE_FRACTION = 0.01


@dataclass(frozen=True, eq=False)
class MaterialMap:
    """Where each soil class lies on the site, in site metres.

    Parameters
    ----------
    source_format
        ``material_grid_csv``, ``material_grid_npy`` or ``geojson``.
    class_codes, cell_size_m, x0_m, y0_m
        Grid form: int8 codes (index into ``SOIL_CLASS_IDS``, row 0 north), square cell size in m,
        lower-left corner in m.
    regions_m
        Polygon form: soil-class id -> (Multi)Polygon it covers, in site metres (only classes present).
    crs
        The CRS its polygons were transformed from (``OGC:CRS84 (WGS 84 (CRS84))``), None for site coordinates.
    notes
        What was converted, assumed or skipped.
    """

    source_format: str
    class_codes: np.ndarray | None = None
    cell_size_m: float | None = None
    x0_m: float = 0.0
    y0_m: float = 0.0
    regions_m: Mapping[str, BaseGeometry] | None = None
    crs: str | None = None
    notes: tuple[str, ...] = field(default_factory=tuple)

    def __post_init__(self) -> None:
        if (self.class_codes is None) == (self.regions_m is None):
            raise ValueError("a MaterialMap is either a grid (class_codes) or polygons (regions_m)")
        if self.class_codes is not None:
            codes = np.array(self.class_codes, dtype=np.int8, copy=True)
            if codes.ndim != 2 or codes.size == 0 or codes.min() < 0 or codes.max() >= len(SOIL_CLASS_IDS):
                raise ValueError("class_codes must be a non-empty 2D array of indexes into SOIL_CLASS_IDS")
            if self.cell_size_m is None or not self.cell_size_m > 0.0:
                raise ValueError("a material grid needs a positive cell_size_m")
            codes.setflags(write=False)
            object.__setattr__(self, "class_codes", codes)
        else:
            assert self.regions_m is not None
            unknown = set(self.regions_m) - set(SOIL_CLASS_IDS)
            if unknown or not self.regions_m:
                raise ValueError(f"regions_m must map soil-class ids to geometries, got {sorted(self.regions_m)}")
            object.__setattr__(self, "regions_m", MappingProxyType(dict(self.regions_m)))
        object.__setattr__(self, "notes", tuple(self.notes))

    @property
    def kind(self) -> str:
        """``"grid"`` or ``"polygons"``."""
        return "grid" if self.class_codes is not None else "polygons"

    @property
    def extent_m(self) -> Extent:
        """``(min_x_m, min_y_m, max_x_m, max_y_m)`` of the grid, or of all polygons."""
        if self.class_codes is not None:
            assert self.cell_size_m is not None
            nrows, ncols = self.class_codes.shape
            return (self.x0_m, self.y0_m, self.x0_m + ncols * self.cell_size_m, self.y0_m + nrows * self.cell_size_m)
        assert self.regions_m is not None
        bounds = shapely.union_all(list(self.regions_m.values())).bounds
        return (float(bounds[0]), float(bounds[1]), float(bounds[2]), float(bounds[3]))


@dataclass(frozen=True)
class MaterialSummary:
    """Area (m^2) and share of each soil class; shares sum to 1 over the mapped area.

    ``area_by_class_m2`` and ``share_by_class`` list every id of ``SOIL_CLASS_IDS`` (0 when absent).
    With a terrain extent given, only the part of the map inside it counts, and ``extent_coverage`` is the
    fraction of that extent the map covers; the extent fields then describe the counted part.
    """

    area_by_class_m2: Mapping[str, float]
    share_by_class: Mapping[str, float]
    mapped_area_m2: float
    min_x_m: float
    min_y_m: float
    max_x_m: float
    max_y_m: float
    extent_coverage: float | None

    def as_dict(self) -> dict[str, Any]:
        """Plain Python values (dicts of floats, floats, None), ready for JSON."""
        return {
            "area_by_class_m2": dict(self.area_by_class_m2),
            "share_by_class": dict(self.share_by_class),
            "mapped_area_m2": self.mapped_area_m2,
            "min_x_m": self.min_x_m,
            "min_y_m": self.min_y_m,
            "max_x_m": self.max_x_m,
            "max_y_m": self.max_y_m,
            "extent_coverage": self.extent_coverage,
        }


def summarize_material(material: MaterialMap, within: TerrainSummary | Extent | None = None) -> MaterialSummary:
    """Area and share of each soil class, over the whole map or within an extent.

    Parameters
    ----------
    material
        The material map.
    within
        A terrain summary (its extent is used) or an extent ``(min_x_m, min_y_m, max_x_m, max_y_m)``;
        None for the whole map.

    Returns
    -------
    MaterialSummary
        Areas in m^2, shares as fractions of the mapped (and counted) area.
    """
    extent = within.extent_m if isinstance(within, TerrainSummary) else within
    if material.class_codes is not None:
        areas, counted = _grid_areas_m2(material, extent)
    else:
        assert material.regions_m is not None
        areas, counted = _polygon_areas_m2(material.regions_m, extent)
    total_m2 = float(sum(areas.values()))
    shares = {class_id: (area / total_m2 if total_m2 > 0.0 else 0.0) for class_id, area in areas.items()}
    coverage = None
    if extent is not None:
        extent_area_m2 = (extent[2] - extent[0]) * (extent[3] - extent[1])
        coverage = total_m2 / extent_area_m2 if extent_area_m2 > 0.0 else 0.0
    return MaterialSummary(
        area_by_class_m2=MappingProxyType(areas),
        share_by_class=MappingProxyType(shares),
        mapped_area_m2=total_m2,
        min_x_m=counted[0],
        min_y_m=counted[1],
        max_x_m=counted[2],
        max_y_m=counted[3],
        extent_coverage=coverage,
    )


def _grid_areas_m2(material: MaterialMap, extent: Extent | None) -> tuple[dict[str, float], Extent]:
    assert material.class_codes is not None and material.cell_size_m is not None
    codes, cell_m = material.class_codes, material.cell_size_m
    nrows, ncols = codes.shape
    west_m = material.x0_m + cell_m * np.arange(ncols)
    south_m = material.y0_m + cell_m * (nrows - 1 - np.arange(nrows))  # row 0 is north
    map_extent = material.extent_m
    overlap_m2: np.ndarray  # one area per cell, m²
    if extent is None:
        overlap_m2 = np.full(codes.shape, cell_m * cell_m)
        counted = map_extent
    else:
        # A cell's overlap with a rectangle is the product of its overlaps along x and along y.
        overlap_x_m = np.clip(np.minimum(west_m + cell_m, extent[2]) - np.maximum(west_m, extent[0]), 0.0, None)
        overlap_y_m = np.clip(np.minimum(south_m + cell_m, extent[3]) - np.maximum(south_m, extent[1]), 0.0, None)
        overlap_m2 = np.outer(overlap_y_m, overlap_x_m)
        counted = _intersection(map_extent, extent)
    sums = np.bincount(codes.ravel(), weights=overlap_m2.ravel(), minlength=len(SOIL_CLASS_IDS))
    return {class_id: float(sums[code]) for code, class_id in enumerate(SOIL_CLASS_IDS)}, counted


def _polygon_areas_m2(regions_m: Mapping[str, BaseGeometry], extent: Extent | None) -> tuple[dict[str, float], Extent]:
    clip = box(*extent) if extent is not None else None
    areas = {class_id: 0.0 for class_id in SOIL_CLASS_IDS}
    parts = []
    for class_id, region in regions_m.items():
        part = region if clip is None else region.intersection(clip)
        areas[class_id] = float(part.area)
        parts.append(part)
    union = shapely.union_all(parts)
    if union.is_empty:
        nowhere = extent if extent is not None else (0.0, 0.0, 0.0, 0.0)
        return areas, (nowhere[0], nowhere[1], nowhere[0], nowhere[1])
    bounds = union.bounds
    return areas, (float(bounds[0]), float(bounds[1]), float(bounds[2]), float(bounds[3]))


def _intersection(a: Extent, b: Extent) -> Extent:
    low_x, low_y = max(a[0], b[0]), max(a[1], b[1])
    return (low_x, low_y, max(low_x, min(a[2], b[2])), max(low_y, min(a[3], b[3])))


def _describe(extent: Extent) -> str:
    return f"x {extent[0]:,.2f} to {extent[2]:,.2f} m, y {extent[1]:,.2f} to {extent[3]:,.2f} m"


def check_material_extent(material: MaterialMap, terrain: TerrainSummary) -> None:
    """Refuse a material map that does not fit the terrain.

    A grid must cover the terrain's extent: each edge may differ by one grid
    cell or 1 % of the terrain's size along that axis, whichever is more.
    Polygons need only overlap the terrain (they may extend past it; cells of
    the site they miss have no material).

    Raises
    ------
    ExtentMismatchError
        Naming both extents.
    """
    map_extent, terrain_extent = material.extent_m, terrain.extent_m
    if material.class_codes is not None:
        assert material.cell_size_m is not None
        tolerance_x_m = max(material.cell_size_m, EXTENT_TOLERANCE_FRACTION * terrain.width_m)
        tolerance_y_m = max(material.cell_size_m, EXTENT_TOLERANCE_FRACTION * terrain.length_m)
        tolerances = (tolerance_x_m, tolerance_y_m, tolerance_x_m, tolerance_y_m)
        if all(abs(m - t) <= tol for m, t, tol in zip(map_extent, terrain_extent, tolerances, strict=True)):
            return
        raise ExtentMismatchError(
            f"The material grid covers {_describe(map_extent)}, but the terrain covers {_describe(terrain_extent)}; "
            f"their edges must agree within {tolerance_x_m:,.2f} m in x and {tolerance_y_m:,.2f} m in y "
            "(one cell or 1 %). Check the grid's cell size and origin.",
            map_extent_m=map_extent,
            terrain_extent_m=terrain_extent,
        )
    assert material.regions_m is not None
    site = box(*terrain_extent)
    if not any(region.intersects(site) for region in material.regions_m.values()):
        raise ExtentMismatchError(
            f"The material polygons lie at {_describe(map_extent)}, but the terrain covers "
            f"{_describe(terrain_extent)}; they do not overlap at all. Check that both use the same site coordinates.",
            map_extent_m=map_extent,
            terrain_extent_m=terrain_extent,
        )
