"""The site origin a site's plans go to its vehicles from (docs/can-bridge.md, "Site origin").

The south-west corner of the site's latest terrain, floored to whole metres, or (0, 0) on a site without
terrain: each delivery stores the origin it was made with, and the gateway turns a vehicle's relative
position back into site coordinates with the origin of the plan the vehicle says it runs.
"""

from __future__ import annotations

from sqlalchemy.orm import Session

from backend.site_surfaces import latest_file
from worksite_engine import api


def site_plan_origin(session: Session, site_id: int) -> tuple[int, int]:
    terrain = latest_file(session, site_id, "terrain")
    summary = terrain.summary if terrain is not None else {}
    return api.plan_site_origin(summary.get("min_x_m"), summary.get("min_y_m"))
