"""The cycle scenario behind every candidate: a face, a dump point, a machine model, a material, a face advance.

Each pairing becomes an ordinary six-stage cycle scenario (:class:`api_schemas.cycle_scenario.CycleScenario`)
that the optimizer solves like a hand-written one. The pile is the face's terrain cross-section
(``polyline``), its toe the face's toe moved back by the advance; the dump pose is the dump point's.
"""

from __future__ import annotations

from dataclasses import dataclass

from api_schemas.common import Solver
from api_schemas.cycle_scenario import CycleScenario, CycleWeights, DumpPose, PileSpec
from worksite_engine.scheduling.dig_faces import FaceGeometry
from worksite_engine.scheduling.instance import DumpPoint
from worksite_engine.vehicle.params import load_machine

# Share of the machine's rated payload a planned cycle carries: a full bucket. Loaders are rated at
# their bucket's heaped capacity times a typical density (SAE J818); planning at rated is the fleet
# tools' default, and the optimizer's dig must then fill it.
PAYLOAD_SHARE_OF_RATED = 1.0
# The ground's rolling resistance after the weather (Caterpillar Performance Handbook, "rolling
# resistance factors": a firm roadway flexing slightly under load about 3 %, a rutted dirt road
# flexing under load about 5 %, soft, muddy, rutted ground 10-20 %). Dry and moist ground is the
# machine file's compacted site (3 %); wet ruts; saturated is the soft end, taken at its low 10 %.
GROUND_ROLLING_RESISTANCE: dict[str, float | None] = {"dry": None, "moist": None, "wet": 0.05, "saturated": 0.10}


@dataclass(frozen=True)
class CandidateSpec:
    """What one candidate cycle is, before it is solved."""

    face: FaceGeometry
    dump: DumpPoint
    machine_model: str
    material_id: str
    moisture: str
    removed_bank_m3: float = 0.0  # how far the face has advanced when this cycle runs
    ground_moisture: str = "moist"  # the site's ground after the weather (its rolling resistance)

    @property
    def candidate_id(self) -> str:
        return f"{self.face.face_id}>{self.dump.dump_id}:{self.machine_model}"

    @property
    def payload_kg(self) -> float:
        return load_machine(self.machine_model).mass.rated_payload_kg * PAYLOAD_SHARE_OF_RATED


def cycle_scenario(
    spec: CandidateSpec, weights: CycleWeights | None = None, safety_wall_time_s: float | None = None
) -> CycleScenario:
    """The six-stage cycle scenario of a candidate at its face advance; ``safety_wall_time_s`` replaces the
    solver's wall-clock safety net per IPOPT call (it decides no stored result: not in the cycle's key)."""
    toe = spec.face.toe_after(spec.removed_bank_m3)
    solver = Solver() if safety_wall_time_s is None else Solver(max_wall_time_s=safety_wall_time_s)
    return CycleScenario(
        kind="cycle",
        name=f"{spec.candidate_id}@{spec.removed_bank_m3:.0f}m3",
        description=f"face {spec.face.face_id} (region {spec.face.region_id}) to {spec.dump.kind} {spec.dump.dump_id}",
        machine=spec.machine_model,
        payload_kg=spec.payload_kg,
        material=spec.material_id,
        moisture=spec.moisture,  # type: ignore[arg-type]  # checked by the plan request's schema
        rolling_resistance=GROUND_ROLLING_RESISTANCE[spec.ground_moisture],
        pile=PileSpec(
            profile="polyline",
            x_m=toe.x_m,
            y_m=toe.y_m,
            heading_rad=toe.heading_rad,
            distances_m=list(spec.face.section_distances_m),
            heights_m=list(spec.face.section_heights_m),
        ),
        dump=DumpPose(x_m=spec.dump.pose.x_m, y_m=spec.dump.pose.y_m, heading_rad=spec.dump.pose.heading_rad),
        weights=weights or CycleWeights(),
        solver=solver,
    )
