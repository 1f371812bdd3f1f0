"""A one-mound site and a plan request on it, shared by the engine's and the service's plan tests."""

from __future__ import annotations

import math
from typing import Any

from worksite_engine.site.synthetic_site import Mound, SyntheticSite

# One mound 3 m high; its west toe at x = 40 - (6 + 3 * 1.5) = 29.5 m, where a face looks east.
MOUND_SITE = SyntheticSite(80.0, 60.0, (Mound(40.0, 30.0, 6.0, 3.0),))
TOE_X_M, TOE_Y_M = 29.5, 30.0


def plan_request_document(
    tonnes: float = 150.0, shift_h: float = 1.0, machine: str = "reference-midsize"
) -> dict[str, Any]:
    """One loader, one face, one truck stand 14 m back and 4 m aside (the report's scene), two advance points."""
    return {
        "goals": [{"goal_id": "G", "region_id": "C1", "dump_ids": ["T"], "tonnes": tonnes}],
        "fleet": [{"machine_model": machine, "count": 1, "machine_rate_per_h": 90}],
        "dumps": [
            {
                "dump_id": "T",
                "kind": "truck",
                "x_m": TOE_X_M - 14.0,
                "y_m": TOE_Y_M + 4.0,
                "heading_rad": -math.pi / 2,
                "truck_count": 3,
                "haul_rate_t_per_h": 400,
            }
        ],
        "faces": [{"face_id": "W", "x_m": TOE_X_M, "y_m": TOE_Y_M, "heading_rad": 0.0}],
        "shift": {"shift_length_h": shift_h, "block_length_h": min(1.0, shift_h)},
        "options": {"advance_points": 2},
    }


def two_model_request_document(tonnes: float = 120.0) -> dict[str, Any]:
    """The one-mound request with a loader of each machine model: the machine fixes the NLP's structure, so
    its candidates form two independent candidate groups, one per model (the held-out check is the first's)."""
    document = plan_request_document(tonnes)
    document["fleet"].append({"machine_model": "large-30t", "count": 1, "machine_rate_per_h": 120})
    return document
