"""The structures a fresh install compiles are the ones the planner solves on."""

from __future__ import annotations

from worksite_engine.optimal_control.loading_cycle import problem_structure_key
from worksite_engine.scheduling.candidate_scenarios import CandidateSpec, cycle_scenario
from worksite_engine.scheduling.dig_faces import propose_face
from worksite_engine.scheduling.instance import DumpPoint, Pose
from worksite_engine.site.cut_fill import compute_cut_fill, connected_regions
from worksite_engine.site.synthetic_site import Mound, SyntheticSite
from worksite_engine.solver_structures import site_face_scenario, structure_scenarios
from worksite_engine.vehicle.params import available_machines


def test_a_proposed_face_solves_on_the_compiled_site_structure_of_its_machine() -> None:
    site = SyntheticSite(80.0, 60.0, (Mound(40.0, 30.0, 6.0, 3.0),))
    cut_fill = compute_cut_fill(site.terrain(), site.design())
    (region,) = connected_regions(cut_fill)
    dump = DumpPoint("T1", Pose(10.0, 30.0, 0.0), "truck", truck_count=2, haul_rate_t_per_h=200.0)
    face = propose_face(cut_fill, region, "F1", [dump])
    for machine in available_machines():
        candidate = cycle_scenario(CandidateSpec(face, dump, machine, "gravel", "moist"))
        assert problem_structure_key(candidate) == problem_structure_key(site_face_scenario(machine))


def test_every_machine_model_and_the_reports_scenes_are_compiled() -> None:
    names = [scenario.name for scenario in structure_scenarios()]
    assert "cycle_reference" in names and "transport_reference" in names
    assert all(any(machine in name for name in names) for machine in available_machines())
