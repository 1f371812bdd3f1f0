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


# Mounds in a row, 60 m apart, each lower than the last (so cut regions C1, C2, ... follow the row: the
# largest volume is named first): each mound's face has its own pile profile, so its candidates are a
# candidate group of their own (one NLP structure), and a plan on n mounds has n independent groups.
MOUND_ROW_SPACING_M = 60.0


def mound_row_site(heights_m: tuple[float, ...]) -> SyntheticSite:
    assert list(heights_m) == sorted(heights_m, reverse=True), "heights fall along the row"
    mounds = tuple(Mound(40.0 + MOUND_ROW_SPACING_M * i, 30.0, 6.0, height) for i, height in enumerate(heights_m))
    return SyntheticSite(20.0 + MOUND_ROW_SPACING_M * len(heights_m), 60.0, mounds)


def mound_row_request_document(heights_m: tuple[float, ...], tonnes_each: float = 60.0) -> dict[str, Any]:
    """A goal per mound, each with the reference scene's face and truck stand; two loaders of one model."""
    document = plan_request_document()
    dump, face = document["dumps"][0], document["faces"][0]
    document.update(goals=[], dumps=[], faces=[])
    document["fleet"][0]["count"] = 2
    for i, mound in enumerate(mound_row_site(heights_m).mounds):
        toe_x_m = mound.centre_x_m - mound.base_half_width_m
        document["faces"].append(dict(face, face_id=f"W{i + 1}", x_m=toe_x_m))
        document["dumps"].append(dict(dump, dump_id=f"T{i + 1}", x_m=toe_x_m - 14.0))
        document["goals"].append(
            {"goal_id": f"G{i + 1}", "region_id": f"C{i + 1}", "dump_ids": [f"T{i + 1}"], "tonnes": tonnes_each}
        )
    return document
