"""Which constraints hold the plan back: those with less slack than one more cycle would use (#102).

Cycle counts are whole numbers, so a constraint is rarely met with equality; what matters to a
site manager is whether it stops one more cycle. A goal is binding when its surplus is smaller
than the smallest payload that counts towards it (the goal, not something else, sets the count);
a face's material when what is left is less than a cycle takes from it; a truck stand or fill
zone when it cannot take one more bucket; a vehicle's block when no cycle it could run fits in
the time left; the cost limit when the cheapest cycle would break it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from worksite_engine.scheduling.allocation_model import AllocationModel
from worksite_engine.scheduling.instance import PlanInstance


@dataclass(frozen=True)
class BindingConstraint:
    kind: str  # "goal", "face_material", "fill_capacity", "truck_haul", "vehicle_hours", "cost_limit"
    subject: str  # the goal, face, dump point or vehicle id ("" for the cost limit)
    block: int | None  # the block of a per-block constraint
    slack: float  # in ``unit``: how far the plan is from the limit
    unit: str


def find_binding(instance: PlanInstance, model: AllocationModel, x: np.ndarray) -> tuple[BindingConstraint, ...]:
    found: list[BindingConstraint] = []
    units = {
        "goal": "t",
        "face_material": "m3",
        "fill_capacity": "m3",
        "truck_haul": "t",
        "vehicle_hours": "s",
        "cost_limit": model.variant.constraints.currency,
    }
    cycle_vars = set(model.n.values())
    for key, row in model.lp.rows.items():
        kind = key[0]
        if kind not in units:
            continue
        # The smallest step one cycle makes in the row, from the coefficients of its cycle counts.
        steps = [abs(coef) for var, coef in row.coefficients.items() if var in cycle_vars]
        if not steps:
            continue
        activity = model.lp.activity(key, x)
        slack = activity - row.lower if kind == "goal" else row.upper - activity
        if slack < min(steps) - 1e-9:
            subject = key[1] if len(key) > 1 else ""
            block = int(key[2]) if len(key) > 2 else None
            found.append(BindingConstraint(kind, str(subject), block, slack, units[kind]))
    return tuple(found)


def describe_binding(binding: tuple[BindingConstraint, ...]) -> str:
    """One line per kind, for a report: which goals, faces, dump points, vehicles bind, and where."""
    lines: list[str] = []
    kinds: dict[str, list[BindingConstraint]] = {}
    for b in binding:
        kinds.setdefault(b.kind, []).append(b)
    for kind, items in kinds.items():
        per_subject: dict[str, list[int]] = {}
        for item in items:
            per_subject.setdefault(item.subject, [])
            if item.block is not None:
                per_subject[item.subject].append(item.block)
        parts = []
        for subject, blocks in per_subject.items():
            where = f" (blocks {', '.join(str(b) for b in sorted(blocks))})" if blocks else ""
            parts.append(f"{subject}{where}" if subject else "the limit")
        lines.append(f"{kind}: {'; '.join(parts)}")
    return "\n".join(lines)
