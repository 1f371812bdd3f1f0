"""Small plan instances the scheduling tests share (problem factories, as in rockit's tests/problems.py)."""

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


def tiny_instance(
    *,
    goal_t: float = 45.0,
    shift_h: float = 1.0,
    block_h: float = 0.5,
    bank_m3: tuple[float, float] = (100.0, 100.0),
    haul_rate_t_per_h: float = 1000.0,
    max_cost: float | None = None,
    dump_kind: str = "truck",
    fill_capacity_m3: float | None = None,
) -> PlanInstance:
    """2 loaders (2 models), 2 faces of one region, 1 dump point, cycles of a few minutes.

    The cycle times are long (6-9 min) so that a block holds only a handful of cycles and the
    integer counts can be enumerated by brute force.
    """
    faces = tuple(
        DigFace(f"F{i}", "A", Pose(40.0 * i, 0.0, 0.0), "gravel", "moist", bank_m3[i - 1], 2000.0) for i in (1, 2)
    )
    if dump_kind == "truck":
        dump = DumpPoint("D1", Pose(20.0, 30.0, 0.0), "truck", truck_count=2, haul_rate_t_per_h=haul_rate_t_per_h)
    else:
        dump = DumpPoint("D1", Pose(20.0, 30.0, 0.0), "fill", capacity_bank_m3=fill_capacity_m3)
    vehicles = (
        Vehicle("L1", "small", Pose(0.0, -20.0, 0.0), machine_rate_per_h=80.0, operator_rate_per_h=40.0),
        Vehicle("L2", "large", Pose(40.0, -20.0, 0.0), machine_rate_per_h=110.0, operator_rate_per_h=40.0),
    )
    figures = {  # (model, face): cycle time s, fuel g, payload kg
        ("small", "F1"): (420.0, 300.0, 3000.0),
        ("small", "F2"): (480.0, 330.0, 3000.0),
        ("large", "F1"): (500.0, 420.0, 5000.0),
        ("large", "F2"): (440.0, 380.0, 5000.0),
    }
    candidates = tuple(
        CandidateCycle(f"{model}-{face}", face, "D1", model, payload, time_s, fuel, "synthetic", payload / 2000.0)
        for (model, face), (time_s, fuel, payload) in figures.items()
    )
    travel = {("F1", "F2"): 60.0, ("F2", "F1"): 60.0}
    for v in vehicles:
        travel[v.vehicle_id, "F1"] = 30.0 if v.vehicle_id == "L1" else 80.0
        travel[v.vehicle_id, "F2"] = 90.0 if v.vehicle_id == "L1" else 25.0
    return PlanInstance(
        faces=faces,
        dumps=(dump,),
        goals=(ProductionGoal("G1", "A", ("D1",), goal_t),),
        vehicles=vehicles,
        candidates=candidates,
        constraints=ShiftConstraints(
            shift_length_h=shift_h, block_length_h=block_h, max_operating_cost=max_cost, fuel_price_per_l=1.6
        ),
        travel_time_s=travel,
        travel_model="synthetic straight-line",
    )
