"""``GET /sites/{id}/faces/proposed``: the dig faces a plan with no faces would propose, one per cut region."""

from __future__ import annotations

from pydantic import BaseModel


class FaceProposalPublic(BaseModel):
    """A cut region's proposed face: the loader's toe pose in site metres, or the sentence why there is none."""

    region_id: str
    face_id: str
    region_volume_m3: float
    x_m: float | None
    y_m: float | None
    heading_rad: float | None  # from +x (east), anticlockwise: the uphill direction the loader digs into
    width_m: float | None
    height_m: float | None
    refusal: str | None  # set when the region has no face a loader can dig (x_m, y_m, heading_rad are null)


class FaceProposalsPublic(BaseModel):
    site_id: int
    data: list[FaceProposalPublic]
