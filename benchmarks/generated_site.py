"""A generated site for the scheduler's benchmarks: faces on cut regions, dump points, a mixed fleet.

Every figure here is SYNTHETIC: cycle times, fuel, payloads, rates, haul rates and travel times
are drawn from plausible ranges with a seeded generator, not taken from optimizer solves or a
survey. The allocation benchmark uses it now; the real benchmark (candidates from the optimizer)
can keep the layout and replace the candidate figures.

"The fleet's capacity" is what the site lets the fleet move: one loader per face at a time, so at
most min(loaders, faces) dig at once, each at the best rate of its candidates. With 10 loaders
and 6 faces, counting all 10 would ask for more than the faces allow.
"""

from __future__ import annotations

import math

import numpy as np

from worksite_engine.scheduling.instance import (
    CandidateCycle,
    DigFace,
    DumpPoint,
    PlanInstance,
    Pose,
    ProductionGoal,
    ShiftConstraints,
    Vehicle,
)

TRAVEL_SPEED_M_S = 3.0  # synthetic: a loader repositioning on a haul road, about 11 km/h
MODELS = ("reference-midsize", "reference-large")
# Synthetic per-model ranges: payload (kg), cycle time (s), fuel per cycle (g), machine rate (per h).
MODEL_RANGES = {
    "reference-midsize": {
        "payload_kg": (3000.0, 4000.0),
        "cycle_s": (25.0, 34.0),
        "fuel_g": (50.0, 70.0),
        "rate": 95.0,
    },
    "reference-large": {"payload_kg": (4000.0, 5000.0), "cycle_s": (30.0, 40.0), "fuel_g": (65.0, 90.0), "rate": 135.0},
}
OPERATOR_RATE_PER_H = 45.0
BANK_DENSITY_KG_M3 = 1900.0


def fleet_capacity_t(instance: PlanInstance) -> float:
    """Tonnes the fleet could move in the shift if the best min(loaders, faces) loaders dug non-stop."""
    rates = sorted(
        (
            max(c.payload_kg / 1000.0 * 3600.0 / c.cycle_time_s for c in instance.candidates_for(v))
            for v in instance.vehicles
        ),
        reverse=True,
    )
    digging_at_once = min(len(instance.vehicles), len(instance.faces))
    return sum(rates[:digging_at_once]) * instance.constraints.shift_length_h


def generated_site(
    *,
    seed: int = 15,
    regions: int = 3,
    faces_per_region: int = 2,
    loaders: int = 10,
    shift_h: float = 10.0,
    block_h: float = 1.0,
    goal_share: float = 0.8,
) -> PlanInstance:
    """The issue's benchmark site: 6 faces on 3 cut regions, 3 dump points, 10 loaders of 2 models."""
    rng = np.random.default_rng(seed)
    region_ids = [chr(ord("A") + r) for r in range(regions)]
    faces = []
    for r, region in enumerate(region_ids):
        for k in range(faces_per_region):
            pose = Pose(150.0 * r + 40.0 * k, 60.0 * k + float(rng.uniform(-10, 10)), math.pi / 2)
            faces.append(DigFace(f"{region}{k + 1}", region, pose, "gravel", "moist", 0.0, BANK_DENSITY_KG_M3))
    dumps = [
        DumpPoint("T1", Pose(60.0, -120.0, 0.0), "truck", truck_count=6, haul_rate_t_per_h=0.0),
        DumpPoint("T2", Pose(260.0, -120.0, 0.0), "truck", truck_count=6, haul_rate_t_per_h=0.0),
        DumpPoint("FILL", Pose(380.0, 150.0, 0.0), "fill", capacity_bank_m3=0.0),
    ]
    vehicles = []
    for i in range(loaders):
        model = MODELS[i % 2]
        start = Pose(float(rng.uniform(0, 350)), -60.0, 0.0)
        vehicles.append(Vehicle(f"L{i + 1:02d}", model, start, MODEL_RANGES[model]["rate"], OPERATOR_RATE_PER_H))
    candidates = []
    for model in MODELS:
        ranges = MODEL_RANGES[model]
        for face in faces:
            for dump in dumps:
                distance = math.dist((face.toe.x_m, face.toe.y_m), (dump.pose.x_m, dump.pose.y_m))
                # A dump further away takes longer; the spread stays inside the model's range.
                reach = min(distance / 300.0, 1.0)
                low, high = ranges["cycle_s"]
                cycle_s = low + (high - low) * (0.5 * reach + 0.5 * float(rng.uniform()))
                payload = float(rng.uniform(*ranges["payload_kg"]))
                fuel = float(rng.uniform(*ranges["fuel_g"]))
                candidates.append(
                    CandidateCycle(
                        f"{model}:{face.face_id}:{dump.dump_id}",
                        face.face_id,
                        dump.dump_id,
                        model,
                        payload,
                        cycle_s,
                        fuel,
                        "synthetic",
                        payload / BANK_DENSITY_KG_M3,
                    )
                )
    travel: dict[tuple[str, str], float] = {}
    places = {f.face_id: f.toe for f in faces} | {v.vehicle_id: v.start for v in vehicles}
    for origin, at in places.items():
        for face in faces:
            if origin != face.face_id:
                travel[origin, face.face_id] = (
                    math.dist((at.x_m, at.y_m), (face.toe.x_m, face.toe.y_m)) / TRAVEL_SPEED_M_S
                )
    draft = PlanInstance(
        faces=tuple(faces),
        dumps=tuple(dumps),
        goals=(),
        vehicles=tuple(vehicles),
        candidates=tuple(candidates),
        constraints=ShiftConstraints(shift_length_h=shift_h, block_length_h=block_h),
        travel_time_s=travel,
        travel_model=f"synthetic: straight line at {TRAVEL_SPEED_M_S} m/s",
    )
    total_t = goal_share * fleet_capacity_t(draft)
    # Each region has as many faces as the others, so each gets about a third, jittered by +-5 %.
    jitter = rng.uniform(0.95, 1.05, regions)
    shares = jitter / jitter.sum()
    goal_dumps = [("T1",), ("T2", "FILL"), ("FILL", "T2")]
    goals = tuple(
        ProductionGoal(f"G{region}", region, goal_dumps[r % len(goal_dumps)], round(float(total_t * shares[r]), 0))
        for r, region in enumerate(region_ids)
    )
    # Material: each region holds 1.3x its goal (bank m3), split unevenly between its faces, so a
    # face can run out. Dump points take 1.2-1.5x what the goals could send them.
    faces = [
        DigFace(
            f.face_id,
            f.region_id,
            f.toe,
            f.material_id,
            f.moisture,
            1.3
            * next(g.tonnes for g in goals if g.region_id == f.region_id)
            * 1000.0
            / BANK_DENSITY_KG_M3
            * (0.6 if f.face_id.endswith("1") else 0.4),
            f.bank_density_kg_m3,
        )
        for f in faces
    ]
    to_t1 = sum(g.tonnes for g in goals if "T1" in g.dump_ids)
    to_rest = sum(g.tonnes for g in goals if "T1" not in g.dump_ids)
    dumps = [
        DumpPoint("T1", dumps[0].pose, "truck", truck_count=6, haul_rate_t_per_h=1.3 * to_t1 / shift_h),
        DumpPoint("T2", dumps[1].pose, "truck", truck_count=6, haul_rate_t_per_h=0.8 * to_rest / shift_h),
        DumpPoint("FILL", dumps[2].pose, "fill", capacity_bank_m3=0.5 * to_rest * 1000.0 / BANK_DENSITY_KG_M3),
    ]
    return PlanInstance(
        faces=tuple(faces),
        dumps=tuple(dumps),
        goals=goals,
        vehicles=draft.vehicles,
        candidates=draft.candidates,
        constraints=draft.constraints,
        travel_time_s=travel,
        travel_model=draft.travel_model,
    )
