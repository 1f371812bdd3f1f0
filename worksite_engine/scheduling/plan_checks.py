"""Input the allocation refuses before it builds a program, each with a sentence saying what to change.

``PlanInstance`` already refuses unknown ids, duplicate ids and negative goals; these are the
checks that only matter once cycles are counted: figures a cycle count cannot be built on, dump
points without their capacities, and goals that would count the same tonnes twice.
"""

from __future__ import annotations

import math

from worksite_engine.scheduling.instance import PlanInputError, PlanInstance


def check_plan_input(instance: PlanInstance) -> None:
    """Raise :class:`PlanInputError` on input the allocation cannot plan as given."""
    models = {v.machine_model for v in instance.vehicles}
    for c in instance.candidates:
        if c.machine_model not in models:
            raise PlanInputError(
                f"candidate {c.candidate_id} is for machine model {c.machine_model!r}, which no vehicle of the "
                f"fleet is ({', '.join(sorted(models))}): fix the model name or add such a loader"
            )
        figures = {"cycle_time_s": c.cycle_time_s, "payload_kg": c.payload_kg, "bank_m3_per_cycle": c.bank_m3_per_cycle}
        for name, value in figures.items():
            if not (math.isfinite(value) and value > 0.0):
                raise PlanInputError(f"candidate {c.candidate_id} has {name} = {value}: it must be above zero")
        if not (math.isfinite(c.fuel_g) and c.fuel_g >= 0.0):
            raise PlanInputError(f"candidate {c.candidate_id} burns {c.fuel_g} g: fuel cannot be negative")
    for face in instance.faces:
        if face.bank_volume_m3 < 0.0 or face.bank_density_kg_m3 <= 0.0:
            raise PlanInputError(
                f"face {face.face_id} holds {face.bank_volume_m3} m³ at {face.bank_density_kg_m3} kg/m³: "
                "give a volume of zero or more and a density above zero"
            )
    for dump in instance.dumps:
        if dump.kind == "truck":
            if dump.haul_rate_t_per_h is None or dump.haul_rate_t_per_h < 0.0:
                raise PlanInputError(
                    f"truck stand {dump.dump_id} has no haul rate: give what its trucks haul away, in tonnes per hour"
                )
        elif dump.kind == "fill":
            if dump.capacity_bank_m3 is None or dump.capacity_bank_m3 < 0.0:
                raise PlanInputError(
                    f"fill zone {dump.dump_id} has no capacity: give the bank cubic metres it can take"
                )
        else:
            raise PlanInputError(f"dump point {dump.dump_id} is of kind {dump.kind!r}: give 'truck' or 'fill'")
    for i, first in enumerate(instance.goals):
        for second in instance.goals[i + 1 :]:
            shared = sorted(set(first.dump_ids) & set(second.dump_ids))
            if first.region_id == second.region_id and shared:
                raise PlanInputError(
                    f"goals {first.goal_id} and {second.goal_id} both count tonnes from region {first.region_id} "
                    f"to {', '.join(shared)}: merge them into one goal or give them different dump points"
                )
    region_of = {f.face_id: f.region_id for f in instance.faces}
    for goal in instance.goals:
        if goal.tonnes > 0.0 and not goal.dump_ids:
            raise PlanInputError(f"goal {goal.goal_id} names no dump point: say where its material goes")
        served = any(region_of[c.face_id] == goal.region_id and c.dump_id in goal.dump_ids for c in instance.candidates)
        if goal.tonnes > 0.0 and not served:
            raise PlanInputError(
                f"goal {goal.goal_id} has no candidate cycle from region {goal.region_id} to "
                f"{', '.join(goal.dump_ids)}: add candidates for those faces and dump points"
            )
