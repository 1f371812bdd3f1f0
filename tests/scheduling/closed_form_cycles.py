"""A held-out planning site and a closed-form stand-in for the cycle optimizer, for the plan's timing tests.

The thing those tests check is the plan's own arithmetic in time and money (rows, blocks, the
trajectory files, the simulation's clock, the cost limit), not the optimizer: a real solve takes
20-40 s here, and a site of 3 faces, 3 truck stands and 2 machine models needs 18 of them. The
stand-in prices a cycle in closed form from its scenario, steeply enough along the face's advance
that a schedule at the mean would miss its blocks by many seconds (the issue measured 17.6 s):

    cycle time = BASE_S[machine] + SECONDS_PER_M * (distance from the pile's toe to the truck)
    fuel       = FUEL_G_PER_S[machine] * cycle time

and gives each solve a trajectory of that duration: out to the truck and back, sampled evenly.
The plan pipeline, the store, the allocation, the sequencing and the simulation are the real ones.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from api_schemas.plan_request import PlanRequest
from benchmarks.planning_site import mound_regions
from worksite_engine.scheduling.cycle_costs import CycleCost, StopCheck
from worksite_engine.scheduling.plan_exports import VEHICLE_SIGNALS
from worksite_engine.site.synthetic_site import Mound, SyntheticSite

BASE_S = {"reference-midsize": 22.0, "large-30t": 30.0}
FUEL_G_PER_S = {"reference-midsize": 1.6, "large-30t": 2.9}
SECONDS_PER_M = 2.5  # steep: a face's toe moves metres over a shift, so its cycle changes by many seconds
SAMPLES = 41

# Held out: not the demo's, the tests' one mound, nor the benchmark's three equal mounds. Three
# mounds of different sizes, one face on each, a truck stand 14 m from each toe.
HELD_OUT_SITE = SyntheticSite(
    260.0,
    140.0,
    (Mound(50.0, 50.0, 9.0, 4.0), Mound(130.0, 85.0, 12.0, 3.5), Mound(205.0, 55.0, 7.0, 4.5)),
)
SHIFT_H = 4.0


def closed_form_cycle(document: dict[str, Any]) -> tuple[float, float, dict[str, list[Any]]]:
    """(cycle time s, fuel g, trajectory columns) of one cycle scenario, by the closed form above."""
    pile, dump, machine = document["pile"], document["dump"], document["machine"]
    distance_m = math.hypot(pile["x_m"] - dump["x_m"], pile["y_m"] - dump["y_m"])
    time_s = BASE_S[machine] + SECONDS_PER_M * distance_m
    share = np.concatenate([np.linspace(0.0, 1.0, SAMPLES // 2 + 1), np.linspace(1.0, 0.0, SAMPLES // 2 + 1)[1:]])
    trajectory: dict[str, list[Any]] = {name: [0.0] * len(share) for name in VEHICLE_SIGNALS}
    trajectory["t_s"] = list(np.linspace(0.0, time_s, len(share)))
    trajectory["stage"] = ["to truck" if k <= SAMPLES // 2 else "to pile" for k in range(len(share))]
    trajectory["x_m"] = list(pile["x_m"] + share * (dump["x_m"] - pile["x_m"]))
    trajectory["y_m"] = list(pile["y_m"] + share * (dump["y_m"] - pile["y_m"]))
    return time_s, FUEL_G_PER_S[machine] * time_s, trajectory


def closed_form_group(group: list[tuple[str, dict[str, Any]]], should_stop: StopCheck | None = None) -> list[dict]:
    """A ``GroupSolver``: every scenario of the group priced by :func:`closed_form_cycle`."""
    out = []
    for key, document in group:
        time_s, fuel_g, trajectory = closed_form_cycle(document)
        solution = {"status": "optimal", "trajectory": trajectory}
        out.append(CycleCost(key, "optimal", "closed form", time_s, fuel_g, 0.0, solution).as_dict())
    return out


def held_out_request(
    goal_t: tuple[float, float, float], *, max_cost: float | None = None, haul_rate_t_per_h: float = 900.0
) -> PlanRequest:
    """5 loaders (3 mid-size, 2 large), 3 faces, 3 truck stands, a 4 h shift in 1 h blocks."""
    faces, dumps, goals = [], [], []
    for k, (mound, region_id) in enumerate(zip(HELD_OUT_SITE.mounds, mound_regions(HELD_OUT_SITE), strict=True)):
        toe_x = mound.centre_x_m - mound.base_half_width_m
        faces.append({"face_id": f"F{k + 1}", "x_m": toe_x, "y_m": mound.centre_y_m, "heading_rad": 0.0})
        dumps.append(
            {
                "dump_id": f"T{k + 1}",
                "kind": "truck",
                "x_m": toe_x - 14.0,
                "y_m": mound.centre_y_m + 3.0,
                "heading_rad": -math.pi / 2,
                "truck_count": 8,
                "haul_rate_t_per_h": haul_rate_t_per_h,
            }
        )
        goals.append({"goal_id": f"G{k + 1}", "region_id": region_id, "dump_ids": [f"T{k + 1}"], "tonnes": goal_t[k]})
    return PlanRequest.model_validate(
        {
            "name": "held-out: three mounds, five loaders",
            "faces": faces,
            "dumps": dumps,
            "goals": goals,
            "fleet": [
                {"machine_model": "reference-midsize", "count": 3, "machine_rate_per_h": 95, "operator_rate_per_h": 45},
                {"machine_model": "large-30t", "count": 2, "machine_rate_per_h": 160, "operator_rate_per_h": 45},
            ],
            "shift": {"shift_length_h": SHIFT_H, "block_length_h": 1.0, "max_operating_cost": max_cost},
            "options": {"advance_points": 3},
        }
    )
