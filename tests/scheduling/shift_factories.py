"""Small plan instances and hand-written timelines for the shift-simulation tests.

The sequencing is not on this branch, so timelines are laid end to end here from the instance's
own cycle and travel times.
"""

from __future__ import annotations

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
from worksite_engine.scheduling.shift_simulation import SimulationOptions
from worksite_engine.scheduling.timeline import TimelineEvent, VehicleTimeline

MODEL = "reference-midsize"
PAYLOAD_KG = 4000.0
DENSITY_KG_M3 = 2000.0
CYCLE_S = 40.0
FUEL_G = 60.0

EXACT = SimulationOptions(cycle_time_cv=0.0, travel_time_cv=0.0, truck_trip_cv=0.0)


def face(face_id: str, region_id: str, bank_m3: float = 10_000.0, x_m: float = 0.0) -> DigFace:
    return DigFace(face_id, region_id, Pose(x_m, 0.0, 0.0), "gravel", "moist", bank_m3, DENSITY_KG_M3)


def candidate(face_id: str, dump_id: str, cycle_s: float = CYCLE_S) -> CandidateCycle:
    return CandidateCycle(
        candidate_id=f"{face_id}-{dump_id}",
        face_id=face_id,
        dump_id=dump_id,
        machine_model=MODEL,
        payload_kg=PAYLOAD_KG,
        cycle_time_s=cycle_s,
        fuel_g=FUEL_G,
        fuel_model="test",
        bank_m3_per_cycle=PAYLOAD_KG / DENSITY_KG_M3,
    )


def vehicle(vehicle_id: str) -> Vehicle:
    return Vehicle(vehicle_id, MODEL, Pose(0.0, 0.0, 0.0), machine_rate_per_h=80.0, operator_rate_per_h=40.0)


def site(
    *,
    truck_count: int = 20,
    haul_rate_t_per_h: float = 10_000.0,
    goal_t: float = 200.0,
    vehicles: int = 2,
    face_bank_m3: float = 10_000.0,
    fill_m3: float = 10_000.0,
    shift_h: float = 2.0,
) -> PlanInstance:
    """Two faces in region A (near F1, far F2), one in region B; a truck stand T and a fill zone Z.

    Goals: ``goal_t`` from A to the truck stand, ``goal_t`` from B to the fill.
    """
    faces = (face("F1", "A", face_bank_m3), face("F2", "A", face_bank_m3, 200.0), face("F3", "B", face_bank_m3, 400.0))
    dumps = (
        DumpPoint("T", Pose(0.0, 10.0, 0.0), "truck", truck_count=truck_count, haul_rate_t_per_h=haul_rate_t_per_h),
        DumpPoint("Z", Pose(400.0, 10.0, 0.0), "fill", capacity_bank_m3=fill_m3),
    )
    goals = (ProductionGoal("GA", "A", ("T",), goal_t), ProductionGoal("GB", "B", ("Z",), goal_t))
    fleet = tuple(vehicle(f"L{k + 1}") for k in range(vehicles))
    candidates = (candidate("F1", "T"), candidate("F2", "T", 45.0), candidate("F3", "Z", 50.0))
    travel: dict[tuple[str, str], float] = {("F1", "F2"): 60.0, ("F1", "F3"): 120.0, ("F2", "F3"): 60.0}
    for k, v in enumerate(fleet):
        travel[(v.vehicle_id, "F1")] = 20.0 + 10.0 * k
        travel[(v.vehicle_id, "F2")] = 70.0
        travel[(v.vehicle_id, "F3")] = 130.0
    return PlanInstance(
        faces, dumps, goals, fleet, candidates, ShiftConstraints(shift_h, min(1.0, shift_h)), travel, "test"
    )


def timeline(
    instance: PlanInstance, vehicle_id: str, steps: list[tuple[str, int]], start_s: float = 0.0
) -> VehicleTimeline:
    """Lay ``(candidate_id, count)`` runs end to end, with a move before each run to its face."""
    by_id = {c.candidate_id: c for c in instance.candidates}
    events: list[TimelineEvent] = []
    here, t = vehicle_id, start_s
    for candidate_id, count in steps:
        cand = by_id[candidate_id]
        if here != cand.face_id:
            key = (here, cand.face_id) if (here, cand.face_id) in instance.travel_time_s else (cand.face_id, here)
            move_s = instance.travel_time_s[key]
            events.append(TimelineEvent("move", t, t + move_s, from_id=here, to_id=cand.face_id))
            here, t = cand.face_id, t + move_s
        for _ in range(count):
            events.append(TimelineEvent("cycle", t, t + cand.cycle_time_s, candidate_id=candidate_id))
            t += cand.cycle_time_s
    return VehicleTimeline(vehicle_id, tuple(events))
