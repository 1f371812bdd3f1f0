"""Dig faces on the cut regions: where a loader digs, which way it faces, the pile it meets, and how the face retreats.

A face is a toe pose on the edge of a cut region. Its heading is the terrain's uphill direction
there (the slope a loader drives its bucket into), and its pile cross-section is the terrain along
that heading above the toe, a ``polyline`` profile for the cycle optimizer. The site manager may
place faces; otherwise one is proposed per cut region, at the region's edge nearest the dump
points its goals name.

Face advance (docs/model-decisions.md): a face retreats parallel to itself. Digging V bank m^3 from a
face of width W and mean height H moves the toe back V / (W H) along the heading, and the pile's
cross-section keeps its shape. So every cycle of a face, at any advance, shares one pile profile,
and only the toe (the pile frame's origin) moves.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
import shapely
from scipy import ndimage

from worksite_engine.scheduling.instance import DumpPoint, PlanInputError, Pose
from worksite_engine.site.cut_fill import CutFillGrid, EarthworkRegion
from worksite_engine.site.surface_sampling import interpolate_cells

# The cross-section the cycle's pile profile is cut from: 8 m into the face in 0.5 m steps. A loader's
# bucket penetrates 1-2 m and the linkage reaches about 2 m higher than the toe; 8 m covers the crest
# the digging stages can see with room to spare.
SECTION_LENGTH_M = 8.0
SECTION_STEP_M = 0.5
# Smoothing of the terrain before its slope direction is read, in cells: survey noise on a 1 m grid
# turns a raw gradient by tens of degrees from cell to cell.
SLOPE_SMOOTHING_CELLS = 2.0
# A face lower than this cannot fill a bucket in one pass (a 3 m^3 bucket of a mid-size loader needs
# about 1 m of face; report sec. 2.2.2.5 asks for a 1 m^2 cut cross-section).
MIN_FACE_HEIGHT_M = 0.8
# Edge cells a proposal tries, nearest the dump points first: each try is a few interpolations; a region's
# edge on 1 m cells is a few hundred cells, so this bounds the work on a large region only.
MAX_FACE_TRIALS = 400
# A proposed face must be able to retreat at least this share of the region's length along its heading on the
# region's own ground: a face on the region's side facing along it digs a strip and leaves the region (the
# held-out gully of issue 25). Judgement: half keeps a face on the near end of a long region acceptable.
MIN_ADVANCE_SHARE = 0.5


@dataclass(frozen=True)
class FaceGeometry:
    """A placed face: its toe, its pile cross-section (pile frame), its width and height for the advance."""

    face_id: str
    region_id: str
    toe: Pose
    section_distances_m: tuple[float, ...]
    section_heights_m: tuple[float, ...]
    width_m: float
    height_m: float
    max_advance_m: float  # how far the toe can retreat before it leaves the cut region

    def toe_after(self, removed_bank_m3: float) -> Pose:
        """The toe once ``removed_bank_m3`` has been dug from this face (parallel retreat)."""
        advance_m = self.advance_for(removed_bank_m3)
        return Pose(
            self.toe.x_m + advance_m * math.cos(self.toe.heading_rad),
            self.toe.y_m + advance_m * math.sin(self.toe.heading_rad),
            self.toe.heading_rad,
        )

    def advance_for(self, removed_bank_m3: float) -> float:
        return min(max(removed_bank_m3, 0.0) / (self.width_m * self.height_m), self.max_advance_m)


def place_face(
    cut_fill: CutFillGrid,
    region: EarthworkRegion,
    face_id: str,
    x_m: float,
    y_m: float,
    heading_rad: float | None,
    field: str | None = None,
) -> FaceGeometry:
    """A face with its toe at (x_m, y_m); the heading is the uphill direction there unless given.

    ``field`` is the request's field for the face (``faces.0``), named in a refusal."""
    if heading_rad is None:
        heading_rad = uphill_heading_rad(cut_fill, region, x_m, y_m)
    distances = np.arange(0.0, SECTION_LENGTH_M + 1e-9, SECTION_STEP_M)
    xs = x_m + distances * math.cos(heading_rad)
    ys = y_m + distances * math.sin(heading_rad)
    ground = interpolate_cells(cut_fill.grid, cut_fill.current_m, xs, ys)
    if not (cut_fill.surveyed(x_m, y_m) and np.isfinite(ground[0])):
        remedy = "" if field is None else ": move it onto surveyed ground"
        raise PlanInputError(
            f"face {face_id}'s toe ({x_m:.1f}, {y_m:.1f}) m is off the surveyed terrain (a hole or a no-data edge "
            f"of the survey){remedy}",
            field=field,
        )
    ground = _held_past_gaps(ground)
    heights = np.maximum(ground - ground[0], 0.0)
    height_m = float(heights.max())
    if height_m < MIN_FACE_HEIGHT_M:
        raise PlanInputError(
            f"face {face_id} at ({x_m:.1f}, {y_m:.1f}) m rises only {height_m:.2f} m within {SECTION_LENGTH_M:g} m "
            f"along heading {math.degrees(heading_rad):.0f} deg; a loader needs at least {MIN_FACE_HEIGHT_M} m of "
            "face: place the face where the cut is deeper, or turn it towards the slope",
            field=field,
        )
    width_m, length_m = _region_span_m(cut_fill, region, heading_rad)
    mean_cut_m = region.volume_m3 / max(region.area_m2, 1e-9)
    return FaceGeometry(
        face_id=face_id,
        region_id=region.region_id,
        toe=Pose(x_m, y_m, heading_rad),
        section_distances_m=tuple(float(d) for d in distances),
        section_heights_m=tuple(round(float(h), 3) for h in heights),
        width_m=max(width_m, 1.0),
        height_m=max(mean_cut_m, 0.1),
        max_advance_m=max(
            _advance_on_region_m(cut_fill, region, x_m, y_m, heading_rad, length_m + SECTION_LENGTH_M) - SECTION_STEP_M,
            0.0,
        ),
    )


def propose_face(cut_fill: CutFillGrid, region: EarthworkRegion, face_id: str, dumps: list[DumpPoint]) -> FaceGeometry:
    """One face for a cut region: on its edge, at the edge cell nearest the mean of ``dumps`` (the region's
    centroid if none), facing uphill.

    The toe is a cell centre of the region on ground both surveys cover whole: a cell the survey's
    no-data edge crosses may have its centre off the survey (decision #727). A region of such cells
    only (a thin strip along the edge) takes the nearest of its cells whose centre is surveyed.
    """
    grid = cut_fill.grid
    whole = region.cells & (cut_fill.covered_fraction >= 1.0)
    edge = whole & ~ndimage.binary_erosion(whole)
    if not edge.any():
        centres_x, centres_y = np.meshgrid(grid.centres_x_m(), grid.centres_y_m())
        edge = region.cells & shapely.intersects_xy(cut_fill.overlap, centres_x, centres_y)
    if not edge.any():
        raise PlanInputError(
            f"cut region {region.region_id} has no cell centre on the surveyed ground, so the planner cannot "
            f"propose its face {face_id}: place a face by hand, or compare on smaller cells (options.cell_size_m)",
            field="faces",
        )
    rows, cols = np.nonzero(edge)
    xs = grid.x0_m + (cols + 0.5) * grid.cell_size_m
    ys = grid.y0_m + (grid.row_count - 0.5 - rows) * grid.cell_size_m
    if dumps:
        target = (float(np.mean([d.pose.x_m for d in dumps])), float(np.mean([d.pose.y_m for d in dumps])))
    else:
        target = region.centroid_m
    order = np.argsort((xs - target[0]) ** 2 + (ys - target[1]) ** 2, kind="stable")
    # The nearest edge cell whose uphill section rises on the region's own ground: where the region's edge
    # is the survey's (a watershed's rim), uphill leads off the survey, and that cell cannot be a face.
    # Of those, the nearest that digs into the region for at least MIN_ADVANCE_SHARE of its length along the
    # face's heading; failing that, the one that digs into it furthest.
    first_refusal: PlanInputError | None = None
    best: FaceGeometry | None = None
    for index in order[:MAX_FACE_TRIALS]:
        try:
            face = place_face(cut_fill, region, face_id, float(xs[index]), float(ys[index]), None)
        except PlanInputError as exc:
            first_refusal = first_refusal or exc
            continue
        if not _digs_into(cut_fill, region, face):
            continue
        length_m = _region_span_m(cut_fill, region, face.toe.heading_rad)[1]
        if face.max_advance_m >= MIN_ADVANCE_SHARE * (length_m - SECTION_STEP_M):
            return face
        if best is None or face.max_advance_m > best.max_advance_m:
            best = face
    if best is not None:
        return best
    if first_refusal is not None:
        # The toe was the planner's choice, not the request's: say so, and point at the faces list, where a
        # site manager places the face by hand (no field of the request holds the proposed toe).
        tried = min(len(order), MAX_FACE_TRIALS)
        raise PlanInputError(
            f"the planner proposed face {face_id} for cut region {region.region_id} (no face was given) but none of "
            f"the {tried} edge cells it tried holds a face; the nearest: {first_refusal}. Place a face by hand in "
            "the faces list",
            field="faces",
        ) from None
    return place_face(cut_fill, region, face_id, float(xs[order[0]]), float(ys[order[0]]), None)


def _on_region(cut_fill: CutFillGrid, region: EarthworkRegion, x_m: float, y_m: float) -> bool:
    """Whether (x_m, y_m) lies in one of the region's cells, on surveyed ground."""
    grid = cut_fill.grid
    col = int((x_m - grid.x0_m) // grid.cell_size_m)
    row = grid.row_count - 1 - int((y_m - grid.y0_m) // grid.cell_size_m)
    on_grid = 0 <= row < grid.row_count and 0 <= col < grid.column_count
    return on_grid and bool(region.cells[row, col]) and cut_fill.surveyed(x_m, y_m)


def _digs_into(cut_fill: CutFillGrid, region: EarthworkRegion, face: FaceGeometry) -> bool:
    """Whether the ground one section step ahead of the toe is the region's, on surveyed ground."""
    x_m = face.toe.x_m + SECTION_STEP_M * math.cos(face.toe.heading_rad)
    y_m = face.toe.y_m + SECTION_STEP_M * math.sin(face.toe.heading_rad)
    return _on_region(cut_fill, region, x_m, y_m)


def _advance_on_region_m(
    cut_fill: CutFillGrid, region: EarthworkRegion, x_m: float, y_m: float, heading_rad: float, span_m: float
) -> float:
    """How far the toe can retreat along ``heading_rad`` and stay on the region's surveyed ground, m: the
    line from the toe is walked in section steps, from where it first meets the region to where it leaves
    it. A face along the region's side leaves it soon, where the region's length along the heading (the old
    rule) would have walked the toe off the survey (issue 25's held-out gully: 12 of 32 candidates)."""
    entered, last = False, 0.0
    for distance in np.arange(0.0, span_m + SECTION_STEP_M, SECTION_STEP_M):
        inside = _on_region(
            cut_fill, region, x_m + distance * math.cos(heading_rad), y_m + distance * math.sin(heading_rad)
        )
        if inside:
            entered, last = True, float(distance)
        elif entered:
            break
    return last


def uphill_heading_rad(cut_fill: CutFillGrid, region: EarthworkRegion, x_m: float, y_m: float) -> float:
    """Direction of steepest ascent of the smoothed terrain at (x_m, y_m); towards the region's centroid if flat."""
    d_east, d_north = _slope_grids(cut_fill)
    east = float(interpolate_cells(cut_fill.grid, d_east, np.array([x_m]), np.array([y_m]))[0])
    north = float(interpolate_cells(cut_fill.grid, d_north, np.array([x_m]), np.array([y_m]))[0])
    if math.isfinite(east) and math.isfinite(north) and math.hypot(east, north) > 0.02:  # steeper than 2 %
        return math.atan2(north, east)
    cx, cy = region.centroid_m
    return math.atan2(cy - y_m, cx - x_m)


@lru_cache(maxsize=1)  # the site being planned; a larger cache would keep whole grids alive in a worker
def _slope_grids(cut_fill: CutFillGrid) -> tuple[np.ndarray, np.ndarray]:
    """The smoothed terrain's east and north slopes per cell, once per cut/fill (every face of a site reads them)."""
    # Normalized convolution: the surveyed cells alone are smoothed, so a survey's no-data edge does not
    # read as a slope towards a filled-in value (which turned faces on a watershed's rim off the survey).
    surveyed = np.isfinite(cut_fill.current_m).astype(float)
    weight = ndimage.gaussian_filter(surveyed, SLOPE_SMOOTHING_CELLS)
    total = ndimage.gaussian_filter(np.nan_to_num(cut_fill.current_m, nan=0.0), SLOPE_SMOOTHING_CELLS)
    fallback = float(np.nanmean(cut_fill.current_m))
    smooth = np.where(weight > 1e-6, total / np.maximum(weight, 1e-6), fallback)
    d_row, d_col = np.gradient(smooth, cut_fill.grid.cell_size_m)
    return d_col, -d_row  # rows run north to south, so the northward slope is minus the row gradient


def _region_span_m(cut_fill: CutFillGrid, region: EarthworkRegion, heading_rad: float) -> tuple[float, float]:
    """The region's width across ``heading_rad`` and its length along it, m."""
    grid = cut_fill.grid
    rows, cols = np.nonzero(region.cells)
    xs = grid.x0_m + (cols + 0.5) * grid.cell_size_m
    ys = grid.y0_m + (grid.row_count - 0.5 - rows) * grid.cell_size_m
    along = xs * math.cos(heading_rad) + ys * math.sin(heading_rad)
    across = -xs * math.sin(heading_rad) + ys * math.cos(heading_rad)
    size = grid.cell_size_m
    return float(np.ptp(across) + size), float(np.ptp(along) + size)


def _held_past_gaps(ground: np.ndarray) -> np.ndarray:
    """Beyond the survey's edge the last surveyed height is held (the profile's own rule beyond its points)."""
    out = ground.copy()
    for k in range(1, len(out)):
        if not np.isfinite(out[k]):
            out[k] = out[k - 1]
    return out
