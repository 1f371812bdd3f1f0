"""Seeded random cycle geometries, as a site would give them, for the throughput sweep (issue 14).

Each cycle: a pile of one of the four profile kinds and one of the six materials, its toe and
digging heading anywhere; the truck 8-22 m from the toe at a bearing within +-60 deg of the
loader's way out (straight back from the pile), facing 70-110 deg either side of that bearing;
a payload from 800 kg to the machine's rated payload, lowered where the bucket's 2 m^2 or the
pile's cross-section within reach cannot hold it. The whole scene is turned at random and moved
hundreds of metres from the origin, as site coordinates are.
"""

from __future__ import annotations

import math
import random

from api_schemas.cycle_scenario import CycleScenario
from api_schemas.scenario import parse_scenario
from worksite_engine.errors import ScenarioError
from worksite_engine.optimal_control.cycle_checks import check_cycle_scenario
from worksite_engine.soil.materials import material_ids
from worksite_engine.vehicle.params import load_machine

# One of each profile kind, from the shipped scenarios (report sec. 4.4) and a terrain-like polyline.
PILE_PROFILES: tuple[dict[str, object], ...] = (
    {"profile": "parabola"},
    {"profile": "straight", "slope_rad": 0.6109, "crest_height_m": 3.0},
    {"profile": "curve", "toe_slope_rad": 0.6981, "max_height_m": 3.0},
    {"profile": "polyline", "distances_m": [0.0, 1.0, 2.5, 4.0, 6.0], "heights_m": [0.0, 0.5, 1.6, 2.6, 3.0]},
)
MACHINE = "reference-midsize"
DISTANCE_M = (8.0, 22.0)
BEARING_RAD = math.radians(60.0)
DUMP_HEADING_RAD = (math.radians(70.0), math.radians(110.0))
MIN_PAYLOAD_KG = 800.0
SITE_OFFSET_M = (200.0, 800.0)


def random_cycle(rng: random.Random, index: int) -> CycleScenario:
    """Cycle number ``index`` of a sweep: materials and profiles in turn, the rest at random."""
    rated = load_machine(MACHINE).mass.rated_payload_kg
    material = material_ids()[index % len(material_ids())]
    profile = PILE_PROFILES[index % len(PILE_PROFILES)]
    pile_heading = rng.uniform(-math.pi, math.pi)
    bearing = pile_heading + math.pi + rng.uniform(-BEARING_RAD, BEARING_RAD)
    distance = rng.uniform(*DISTANCE_M)
    facing = rng.choice((-1.0, 1.0)) * rng.uniform(*DUMP_HEADING_RAD)
    origin = [rng.choice((-1.0, 1.0)) * rng.uniform(*SITE_OFFSET_M) for _ in range(2)]
    payload = rng.uniform(MIN_PAYLOAD_KG, rated)
    while True:
        document = {
            "kind": "cycle",
            "name": f"sweep-{index}",
            "machine": MACHINE,
            "payload_kg": payload,
            "material": material,
            "pile": {**profile, "x_m": origin[0], "y_m": origin[1], "heading_rad": pile_heading},
            "dump": {
                "x_m": origin[0] + distance * math.cos(bearing),
                "y_m": origin[1] + distance * math.sin(bearing),
                "heading_rad": bearing + facing,
            },
        }
        scenario = parse_scenario(document)
        assert isinstance(scenario, CycleScenario)
        try:
            check_cycle_scenario(scenario)
            return scenario
        except ScenarioError:
            if payload <= MIN_PAYLOAD_KG:
                raise
            payload = max(MIN_PAYLOAD_KG, 0.8 * payload)  # more than this bucket or pile can hold: dig less
