"""The faces the planner would propose on a site, before any plan is asked: one per cut region.

The plan form draws them on the map, so a site manager starts from them, moves them or places
others, and sends the faces the plan uses (``PlanRequest.faces``). Each face is proposed as a plan
with no faces would propose it: on the region's edge, facing uphill, towards the dump points when
some are given (:func:`~worksite_engine.scheduling.dig_faces.propose_face`). A region where no face
can be proposed is listed with the planner's sentence instead of a pose.
"""

from __future__ import annotations

from dataclasses import dataclass

from api_schemas.plan_request import PlanOptions
from worksite_engine.scheduling.dig_faces import propose_face
from worksite_engine.scheduling.instance import DumpPoint, PlanInputError, Pose
from worksite_engine.scheduling.site_candidates import MIN_REGION_AREA_M2
from worksite_engine.site.cut_fill import compute_cut_fill, connected_regions
from worksite_engine.site.terrain_surface import TerrainSurface


@dataclass(frozen=True)
class FaceProposal:
    """A proposed face's toe pose (site metres, heading from +x anticlockwise), or why there is none."""

    region_id: str
    face_id: str
    region_volume_m3: float
    x_m: float | None
    y_m: float | None
    heading_rad: float | None
    width_m: float | None
    height_m: float | None
    refusal: str | None


def propose_site_faces(
    terrain: TerrainSurface,
    design: TerrainSurface,
    options: PlanOptions,
    toward: tuple[float, float] | None = None,
) -> list[FaceProposal]:
    """One proposal per cut region of at least MIN_REGION_AREA_M2, largest first (C1, C2, ...).

    ``toward`` is a point (a dump point the site manager has in mind) the faces are put nearest to;
    without it each face is at its region's edge nearest the region's centroid.
    """
    cut_fill = compute_cut_fill(terrain, design, cell_size_m=options.cell_size_m, tolerance_m=options.tolerance_m)
    regions = [r for r in connected_regions(cut_fill, min_area_m2=MIN_REGION_AREA_M2) if r.kind == "cut"]
    dumps = [] if toward is None else [DumpPoint("toward", Pose(toward[0], toward[1], 0.0), "truck")]
    out = []
    for region in regions:
        face_id = f"{region.region_id}-face"
        try:
            face = propose_face(cut_fill, region, face_id, dumps)
        except PlanInputError as refusal:
            out.append(
                FaceProposal(region.region_id, face_id, region.volume_m3, None, None, None, None, None, str(refusal))
            )
            continue
        out.append(
            FaceProposal(
                region.region_id,
                face_id,
                region.volume_m3,
                face.toe.x_m,
                face.toe.y_m,
                face.toe.heading_rad,
                face.width_m,
                face.height_m,
                None,
            )
        )
    return out
