"""Cut and fill: the current terrain minus the design surface, on a common grid of cells.

The surfaces are compared where both have ground: the intersection of their footprints
(:mod:`~worksite_engine.site.surface_footprint`). A cell counts the share of its area inside that
overlap, so the compared area is the overlap's area exactly, whatever the cell size and however
ragged the surveys' no-data edges. Both surfaces are sampled (:mod:`~worksite_engine.site.surface_sampling`)
at a wholly covered cell's centre and at the centroid of a partly covered cell's piece. Depth > 0 is
cut (ground above design), < 0 is fill. Volumes are the midpoint rule over the cells' covered areas,
which is exact for planes and converges with the square of the cell size elsewhere. Volumes here are
*bank* (in place) for cut and *compacted* (as designed) for fill;
:mod:`~worksite_engine.site.earthwork_volumes` turns them into loose volumes and tonnes.

Regions are what a planner digs from and fills into: the connected components (8-neighbour) of
cells cut or filled by more than the tolerance, or the cells inside polygons the site manager gives.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
import shapely
from scipy import ndimage
from shapely.geometry.base import BaseGeometry

from worksite_engine.site.errors import SiteFileError
from worksite_engine.site.grid_pair_coverage import grid_pair_coverage
from worksite_engine.site.surface_footprint import coverage_on, surface_footprint, surveyed_area_m2
from worksite_engine.site.surface_sampling import CellGrid, grid_over, sample_points, sample_surface, surface_extent_m
from worksite_engine.site.terrain_surface import TerrainSurface
from worksite_engine.site.tin_geometry import FloatArray

DEFAULT_CELL_SIZE_M = 1.0
# Depths within +-5 cm count as on grade: a finished-grade tolerance for bulk earthworks (highway
# specifications allow +-15 to +-30 mm on subgrade; 50 mm is looser, for rough grading by loaders).
DEFAULT_TOLERANCE_M = 0.05
# A design must share at least this fraction of the terrain's cells: less is almost surely a design
# in another coordinate system or for another site, not a partial design.
MIN_OVERLAP_FRACTION = 0.01
# The finest cells allowed: 10 cm. Finer grids cost memory (a 1 km site at 10 cm is 1e8 cells).
MIN_CELL_SIZE_M = 0.1
MAX_CELL_COUNT = 25_000_000
# A design covering less of the terrain survey than this share is named in the cut/fill's notes: 0.5 %, the
# accuracy cut/fill promises, so a note appears wherever the uncompared part could matter.
PARTIAL_DESIGN_FRACTION = 0.995


class DesignSurfaceError(SiteFileError):
    """A design surface cannot be compared with the site's terrain (no overlap, bad cell size)."""


@dataclass(frozen=True, eq=False)
class CutFillGrid:
    """Current minus design elevation (m) per cell: > 0 cut, < 0 fill, NaN where either surface is missing.

    ``current_m`` and ``design_m`` are the two surfaces sampled on the same cells (NaN where not covered).
    ``covered_fraction`` is the share of each cell's area both surfaces cover (0 where ``depth_m`` is NaN);
    the two surveyed areas are each surface's own ground, m^2.
    """

    grid: CellGrid
    depth_m: FloatArray
    tolerance_m: float
    current_m: FloatArray
    design_m: FloatArray
    covered_fraction: FloatArray
    surfaces: tuple[TerrainSurface, TerrainSurface]  # the terrain and the design, as compared
    overlap: BaseGeometry | None  # their common ground as a polygon (None for two grids: their valid cells say)
    terrain_surveyed_area_m2: float
    design_surveyed_area_m2: float

    @property
    def compared(self) -> np.ndarray:
        return np.isfinite(self.depth_m)

    @property
    def cell_areas_m2(self) -> FloatArray:
        """The compared area of each cell, m^2: its covered share of the cell."""
        return np.asarray(self.covered_fraction * self.grid.cell_area_m2, dtype=np.float64)

    def surveyed(self, x_m: float, y_m: float) -> bool:
        """Whether both surfaces cover the point (x_m, y_m): it lies on compared ground."""
        if self.overlap is not None:
            return bool(shapely.intersects_xy(self.overlap, x_m, y_m))
        x, y = np.array([x_m]), np.array([y_m])
        return all(bool(np.isfinite(sample_points(s, x, y))[0]) for s in self.surfaces)

    def notes(self) -> list[str]:
        """A sentence when the design leaves part of the terrain survey uncompared (a design beyond it is usual)."""
        compared, surveyed = float(self.cell_areas_m2.sum()), self.terrain_surveyed_area_m2
        if compared >= PARTIAL_DESIGN_FRACTION * surveyed:
            return []
        return [
            f"The design covers {compared:,.0f} m2 of the terrain survey's {surveyed:,.0f} m2 "
            f"({100.0 * compared / surveyed:.1f} %): cut and fill are compared on that overlap only."
        ]

    def cut_mask(self) -> np.ndarray:
        return np.nan_to_num(self.depth_m, nan=0.0) > self.tolerance_m

    def fill_mask(self) -> np.ndarray:
        return np.nan_to_num(self.depth_m, nan=0.0) < -self.tolerance_m


@dataclass(frozen=True)
class CutFillVolumes:
    """Volumes over the compared cells, m^3 (cut bank, fill compacted), and the areas they lie on, m^2."""

    cut_bank_m3: float
    fill_m3: float
    net_m3: float  # cut minus fill: > 0 leaves material to haul off site
    cut_area_m2: float
    fill_area_m2: float
    compared_area_m2: float
    terrain_surveyed_area_m2: float  # the terrain's own ground (its valid cells or triangles)
    design_surveyed_area_m2: float  # the design's
    cell_size_m: float

    def as_dict(self) -> dict[str, float]:
        return dict(self.__dict__)


@dataclass(frozen=True, eq=False)
class EarthworkRegion:
    """A cut or fill region: where it lies, how big it is, and which cells it holds."""

    region_id: str
    kind: str  # "cut" or "fill"
    cells: np.ndarray  # bool mask over the grid
    area_m2: float
    volume_m3: float  # bank for cut, compacted for fill
    max_depth_m: float  # deepest cut or fill, positive
    centroid_m: tuple[float, float]
    extent_m: tuple[float, float, float, float]

    def as_dict(self) -> dict[str, Any]:
        return {
            "region_id": self.region_id,
            "kind": self.kind,
            "area_m2": self.area_m2,
            "volume_m3": self.volume_m3,
            "max_depth_m": self.max_depth_m,
            "centroid_m": list(self.centroid_m),
            "extent_m": list(self.extent_m),
            "cell_count": int(self.cells.sum()),
        }


def compute_cut_fill(
    current: TerrainSurface,
    design: TerrainSurface,
    *,
    cell_size_m: float = DEFAULT_CELL_SIZE_M,
    tolerance_m: float = DEFAULT_TOLERANCE_M,
) -> CutFillGrid:
    """Sample both surfaces on cells of ``cell_size_m`` over their common extent and subtract."""
    if not (cell_size_m >= MIN_CELL_SIZE_M and np.isfinite(cell_size_m)):
        raise DesignSurfaceError(
            f"cell_size_m is {cell_size_m}: choose cells of at least {MIN_CELL_SIZE_M} m", field="cell_size_m"
        )
    if not (tolerance_m >= 0.0 and np.isfinite(tolerance_m)):
        raise DesignSurfaceError(f"tolerance_m is {tolerance_m}: give zero or more metres", field="tolerance_m")
    a, b = surface_extent_m(current), surface_extent_m(design)
    common = (max(a[0], b[0]), max(a[1], b[1]), min(a[2], b[2]), min(a[3], b[3]))
    if common[0] >= common[2] or common[1] >= common[3]:
        raise DesignSurfaceError(
            f"the design surface ({_describe(b)}) does not overlap the terrain ({_describe(a)}): check that both "
            "are in the site's coordinate system"
        )
    two_grids = current.kind == "grid" and design.kind == "grid"
    terrain_area_m2, design_area_m2 = surveyed_area_m2(current), surveyed_area_m2(design)
    overlap = None if two_grids else shapely.intersection(surface_footprint(current), surface_footprint(design))
    grid = grid_over(common, cell_size_m)
    if grid.row_count * grid.column_count > MAX_CELL_COUNT:
        raise DesignSurfaceError(
            f"{grid.row_count} x {grid.column_count} cells of {cell_size_m} m are too many to compare; "
            "choose a larger cell_size_m",
            field="cell_size_m",
        )
    coverage = grid_pair_coverage(grid, current, design) if overlap is None else coverage_on(grid, overlap)
    current_m = sample_surface(current, grid)
    design_m = sample_surface(design, grid)
    # A partly covered cell is sampled on its pieces (its centre may lie off either survey), area-weighted.
    partial = coverage.partial
    shape = (grid.row_count, grid.column_count)
    x, y, piece_area = coverage.piece_x_m, coverage.piece_y_m, coverage.piece_area_m2
    z_current, z_design = sample_points(current, x, y), sample_points(design, x, y)
    sampled = np.isfinite(z_current) & np.isfinite(z_design)
    cells = (coverage.piece_row[sampled], coverage.piece_col[sampled])
    weight = np.zeros(shape)
    np.add.at(weight, cells, piece_area[sampled])
    for surface_m, z in ((current_m, z_current), (design_m, z_design)):
        total = np.zeros(shape)
        np.add.at(total, cells, z[sampled] * piece_area[sampled])
        with np.errstate(invalid="ignore", divide="ignore"):
            surface_m[partial] = total[partial] / weight[partial]
    fraction = np.where(partial, weight / grid.cell_area_m2, coverage.fraction)
    compared_m2 = float(fraction.sum() * grid.cell_area_m2)
    if terrain_area_m2 <= 0.0 or compared_m2 < MIN_OVERLAP_FRACTION * terrain_area_m2:
        raise DesignSurfaceError(
            f"the design surface covers {compared_m2:,.0f} m2 of the terrain's {terrain_area_m2:,.0f} m2 in "
            f"their common extent ({_describe(common)}): check that both are in the site's coordinate system"
        )
    depth = np.where(fraction > 0.0, current_m - design_m, np.nan)
    fraction = np.where(np.isfinite(depth), fraction, 0.0)
    return CutFillGrid(
        grid=grid,
        depth_m=depth,
        tolerance_m=tolerance_m,
        current_m=current_m,
        design_m=design_m,
        covered_fraction=fraction,
        surfaces=(current, design),
        overlap=overlap,
        terrain_surveyed_area_m2=terrain_area_m2,
        design_surveyed_area_m2=design_area_m2,
    )


def volumes(cut_fill: CutFillGrid) -> CutFillVolumes:
    """Bank cut, compacted fill and net volume over the compared ground (all of it, the tolerance aside)."""
    depth = np.nan_to_num(cut_fill.depth_m, nan=0.0)
    area = cut_fill.cell_areas_m2
    cut = float((np.maximum(depth, 0.0) * area).sum())
    fill = float((np.maximum(-depth, 0.0) * area).sum())
    return CutFillVolumes(
        cut_bank_m3=cut,
        fill_m3=fill,
        net_m3=cut - fill,
        cut_area_m2=float(area[cut_fill.cut_mask()].sum()),
        fill_area_m2=float(area[cut_fill.fill_mask()].sum()),
        compared_area_m2=float(area.sum()),
        terrain_surveyed_area_m2=cut_fill.terrain_surveyed_area_m2,
        design_surveyed_area_m2=cut_fill.design_surveyed_area_m2,
        cell_size_m=cut_fill.grid.cell_size_m,
    )


def connected_regions(cut_fill: CutFillGrid, *, min_area_m2: float = 0.0) -> tuple[EarthworkRegion, ...]:
    """Cut regions C1, C2, ... and fill regions F1, F2, ..., largest volume first, each at least ``min_area_m2``."""
    regions: list[EarthworkRegion] = []
    eight_neighbours = np.ones((3, 3), dtype=bool)
    for kind, prefix, mask in (("cut", "C", cut_fill.cut_mask()), ("fill", "F", cut_fill.fill_mask())):
        labels, count = ndimage.label(mask, structure=eight_neighbours)
        found = [_region(cut_fill, "", kind, labels == label) for label in range(1, count + 1)]
        found = sorted((r for r in found if r.area_m2 >= min_area_m2), key=lambda r: -r.volume_m3)
        regions += [_renamed(r, f"{prefix}{i + 1}") for i, r in enumerate(found)]
    return tuple(regions)


def polygon_regions(cut_fill: CutFillGrid, polygons_m: Mapping[str, BaseGeometry]) -> tuple[EarthworkRegion, ...]:
    """Regions the site manager drew: the cells whose centres lie inside each polygon (site metres).

    A polygon's kind is where its volume lies: cut if the cells inside cut more than they fill.
    """
    xs, ys = np.meshgrid(cut_fill.grid.centres_x_m(), cut_fill.grid.centres_y_m())
    regions = []
    for region_id, polygon in polygons_m.items():
        inside = shapely.contains_xy(polygon, xs, ys) & cut_fill.compared
        if not inside.any():
            raise DesignSurfaceError(
                f"region {region_id} holds no compared cell: draw it over the part of the site both surfaces cover",
                field="regions",
            )
        depth = cut_fill.depth_m[inside]
        kind = "cut" if np.maximum(depth, 0).sum() >= np.maximum(-depth, 0).sum() else "fill"
        regions.append(_region(cut_fill, region_id, kind, inside))
    return tuple(regions)


def _region(cut_fill: CutFillGrid, region_id: str, kind: str, cells: np.ndarray) -> EarthworkRegion:
    grid = cut_fill.grid
    sign = 1.0 if kind == "cut" else -1.0
    depth = np.maximum(sign * np.nan_to_num(cut_fill.depth_m, nan=0.0), 0.0) * cells
    rows, cols = np.nonzero(cells)
    xs = grid.x0_m + (cols + 0.5) * grid.cell_size_m
    ys = grid.y0_m + (grid.row_count - 0.5 - rows) * grid.cell_size_m
    area = cut_fill.cell_areas_m2[rows, cols]
    weight = depth[rows, cols]
    volume = weight * area
    total = float(volume.sum())
    centroid = (
        (float(np.average(xs, weights=volume)), float(np.average(ys, weights=volume)))
        if total > 0
        else (
            float(xs.mean()),
            float(ys.mean()),
        )
    )
    half = grid.cell_size_m / 2
    return EarthworkRegion(
        region_id=region_id,
        kind=kind,
        cells=cells,
        area_m2=float(area.sum()),
        volume_m3=total,
        max_depth_m=float(weight.max()) if weight.size else 0.0,
        centroid_m=centroid,
        extent_m=(float(xs.min() - half), float(ys.min() - half), float(xs.max() + half), float(ys.max() + half)),
    )


def _renamed(region: EarthworkRegion, region_id: str) -> EarthworkRegion:
    return EarthworkRegion(
        region_id,
        region.kind,
        region.cells,
        region.area_m2,
        region.volume_m3,
        region.max_depth_m,
        region.centroid_m,
        region.extent_m,
    )


def heatmap_document(cut_fill: CutFillGrid) -> dict[str, Any]:
    """The grid as JSON for a heatmap: rows north first, null where not compared, and a symmetric colour range.

    The range is the 98th percentile of |depth| (a few spikes at survey breaklines would otherwise wash
    the map out), at least the tolerance, so a diverging scale centres on grade.
    """
    depth = cut_fill.depth_m
    finite = np.abs(depth[np.isfinite(depth)])
    limit = max(float(np.percentile(finite, 98)) if finite.size else 0.0, cut_fill.tolerance_m, 1e-3)
    return {
        **cut_fill.grid.header(),
        "tolerance_m": cut_fill.tolerance_m,
        "colour_range_m": [-limit, limit],
        "depth_m": [[None if not np.isfinite(v) else round(float(v), 4) for v in row] for row in depth],
    }


def _describe(extent: tuple[float, float, float, float]) -> str:
    return f"x {extent[0]:.1f} to {extent[2]:.1f} m, y {extent[1]:.1f} to {extent[3]:.1f} m"
