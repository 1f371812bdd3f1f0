"""The planning benchmark's site: three spoil mounds, two faces each, a truck stand per mound, ten loaders.

Each mound is 5 m high with a 40 m square top (11,400 m^3 bank). Its two faces are on its west side,
5 m either side of its centre line, facing east up the slope; its truck stand is 14 m west of the
toes on the centre line, the truck across the loaders' way out. The fleet: 6 mid-size and 4 large
loaders. Goals are set from the solved candidates: 80 % of what the site lets the fleet move.
"""

from __future__ import annotations

import math

from api_schemas.plan_document import PlanDocument
from api_schemas.plan_request import PlanRequest
from worksite_engine.site.cut_fill import compute_cut_fill, connected_regions
from worksite_engine.site.synthetic_site import Mound, SyntheticSite

SHIFT_H = 10.0
MOUND_CENTRES_X_M = (60.0, 160.0, 260.0)
CENTRE_Y_M = 60.0
TOP_HALF_WIDTH_M, HEIGHT_M = 20.0, 5.0


def planning_site() -> SyntheticSite:
    return SyntheticSite(
        320.0, 120.0, tuple(Mound(x, CENTRE_Y_M, TOP_HALF_WIDTH_M, HEIGHT_M) for x in MOUND_CENTRES_X_M)
    )


def mound_regions(site: SyntheticSite | None = None) -> list[str]:
    """Each mound's cut-region id (regions are numbered by volume, and these are equal: find them by place)."""
    site = site or planning_site()
    regions = connected_regions(compute_cut_fill(site.terrain(), site.design()))
    return [
        min(regions, key=lambda r: math.hypot(r.centroid_m[0] - m.centre_x_m, r.centroid_m[1] - m.centre_y_m)).region_id
        for m in site.mounds
    ]


def planning_request(goal_t: float) -> PlanRequest:
    """The site's faces, stands and fleet, with a goal of ``goal_t`` tonnes from each mound to its stand."""
    site = planning_site()
    faces, dumps, goals = [], [], []
    regions = mound_regions()
    for k, mound in enumerate(site.mounds):
        goals.append(
            {"goal_id": f"clear mound {k + 1}", "region_id": regions[k], "dump_ids": [f"T{k + 1}"], "tonnes": goal_t}
        )
        toe_x = mound.centre_x_m - mound.base_half_width_m
        for side, offset in (("n", 5.0), ("s", -5.0)):
            faces.append(
                {
                    "face_id": f"M{k + 1}{side}",
                    "x_m": toe_x,
                    "y_m": CENTRE_Y_M + offset,
                    "heading_rad": 0.0,
                    "region_id": regions[k],
                }
            )
        dumps.append(
            {
                "dump_id": f"T{k + 1}",
                "kind": "truck",
                "x_m": toe_x - 14.0,
                "y_m": CENTRE_Y_M,
                "heading_rad": -math.pi / 2,
                "truck_count": 15,
                "haul_rate_t_per_h": 2500.0,
            }
        )
    return PlanRequest.model_validate(
        {
            "name": "benchmark: three mounds",
            "faces": faces,
            "dumps": dumps,
            "goals": goals,
            "fleet": [
                {"machine_model": "reference-midsize", "count": 6, "machine_rate_per_h": 95, "operator_rate_per_h": 45},
                {"machine_model": "large-30t", "count": 4, "machine_rate_per_h": 160, "operator_rate_per_h": 45},
            ],
            "shift": {"shift_length_h": SHIFT_H, "block_length_h": 1.0},
        }
    )


def with_goals_at(solved: PlanDocument, share: float) -> PlanRequest:
    """The request with one goal per region at ``share`` of what its faces' best loaders move in the shift.

    The fleet's capacity is counted as the site allows it: one loader per face at a time, the large
    loaders to the faces first (they move most per hour), each at its best solved rate there.
    """
    request = planning_request(goal_t=1.0)
    large_left, mid_left = 4, 6
    region_t: dict[str, float] = {}
    face_region = {f.face_id: f.region_id for f in solved.faces}
    for face in solved.faces:
        rates = {}
        for candidate in solved.candidates:
            if candidate.face_id == face.face_id and candidate.status == "priced":
                rate = candidate.payload_kg / 1000.0 / (sum(candidate.cycle_time_s) / len(candidate.cycle_time_s))
                rates[candidate.machine_model] = rate * 3600.0
        if "large-30t" in rates and large_left:
            large_left -= 1
            rate = rates["large-30t"]
        elif "reference-midsize" in rates and mid_left:
            mid_left -= 1
            rate = rates["reference-midsize"]
        else:
            continue
        region_t[face_region[face.face_id]] = region_t.get(face_region[face.face_id], 0.0) + rate * SHIFT_H
    goals = [g.model_copy(update={"tonnes": share * region_t[g.region_id]}) for g in request.goals]
    return request.model_copy(update={"goals": goals})
