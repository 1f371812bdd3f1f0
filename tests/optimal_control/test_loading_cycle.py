"""The combined six-stage loading cycle and the digging phase alone (issue 5)."""

from __future__ import annotations

import json
import math
import random
from pathlib import Path

import numpy as np
import pytest

from api_schemas.cycle_scenario import CycleScenario
from api_schemas.scenario import parse_scenario
from worksite_engine import api
from worksite_engine.errors import ScenarioError, WorksiteInputError
from worksite_engine.optimal_control.cycle_checks import check_cycle_scenario
from worksite_engine.optimal_control.cycle_ladder import solve_cycle
from worksite_engine.optimal_control.cycle_stages import DIGGING_MAX_SPEED_M_S, STAGE_NAMES
from worksite_engine.optimal_control.digging import DIGGING_MAX_TIME_S, solve_digging
from worksite_engine.optimal_control.solution import CycleSolution
from worksite_engine.soil.materials import material_ids
from worksite_engine.vehicle.bucket_pose import rack_back_limit, tip_reach_polynomial

SCENARIOS = Path(__file__).resolve().parents[2] / "scenarios"


def _load(name: str) -> CycleScenario:
    scenario = parse_scenario(json.loads((SCENARIOS / f"{name}.json").read_text()))
    assert isinstance(scenario, CycleScenario)
    return scenario


@pytest.fixture(scope="module")
def reference() -> tuple[CycleScenario, CycleSolution]:
    scenario = _load("cycle_reference")
    return scenario, solve_cycle(scenario)


def _final(solution: CycleSolution, stage: str, state: str) -> float:
    index = [s.name for s in solution.stages].index(stage)
    model = solution.stages[index].model
    return float(solution.site_states(index)[-1, model.index(state)])


def test_reference_cycle_is_optimal_and_verified(reference: tuple[CycleScenario, CycleSolution]) -> None:
    scenario, solution = reference
    assert solution.status == "optimal", solution.message
    assert [stage.name for stage in solution.stages] == list(STAGE_NAMES)
    assert solution.verification is not None and solution.verification.passed


def test_reference_cycle_digs_the_payload_and_returns_to_the_truck(
    reference: tuple[CycleScenario, CycleSolution],
) -> None:
    scenario, solution = reference
    _machine, setting, where = check_cycle_scenario(scenario)
    # The bucket holds the payload's cross-section at the material's density (A = m / (rho w)).
    needed = scenario.payload_kg / (setting.bulk_density_kg_m3 * 2.9)
    assert _final(solution, "bucket_loading_2", "fill_area_m2") >= needed - 1e-6
    # Its tip ends on the pile's surface (eq. 125).
    tip_x = _final(solution, "bucket_loading_2", "tip_x_m")
    tip_z = _final(solution, "bucket_loading_2", "tip_z_m")
    assert abs(tip_z - float(setting.profile.height_m(tip_x))) < 1e-6
    # The machine stops in the pile, and ends where it started with the bucket at dump height.
    assert abs(_final(solution, "bucket_loading_1", "final_drive_speed_rad_s")) < 1e-6
    assert (
        math.hypot(
            _final(solution, "transport_forward_2", "x_m") - scenario.dump.x_m,
            _final(solution, "transport_forward_2", "y_m") - scenario.dump.y_m,
        )
        < 1e-6
    )
    assert abs(_final(solution, "transport_forward_2", "lift_cylinder_m") - scenario.dump.lift_cylinder_m) < 1e-6
    # It reached the approach pose facing the pile before digging.
    assert (
        math.hypot(
            _final(solution, "transport_forward_1", "x_m") - where.approach_x_m,
            _final(solution, "transport_forward_1", "y_m") - where.approach_y_m,
        )
        < 1e-6
    )


def test_reference_cycle_digs_as_the_linkage_can(reference: tuple[CycleScenario, CycleSolution]) -> None:
    # Decision #76: the tip is where the linkage puts it (machine travel plus its reach at that height and
    # pitch), the bucket within its rack-back stop, the machine at most DIGGING_MAX_SPEED_M_S in the pile.
    _scenario, solution = reference
    names = [s.name for s in solution.stages]
    model = solution.stages[0].model
    machine = model.machine
    reach, stop = tip_reach_polynomial(machine), rack_back_limit(machine)
    first = solution.raw.stages[names.index("bucket_loading_1")].states[0]
    heading = float(first[model.index("heading_rad")])
    for stage in ("bucket_loading_1", "bucket_loading_2"):
        states = solution.raw.stages[names.index(stage)].states
        column = {name: states[:, model.index(name)] for name in model.state_names}
        travel = (column["x_m"] - first[model.index("x_m")]) * math.cos(heading) + (
            column["y_m"] - first[model.index("y_m")]
        ) * math.sin(heading)
        linkage_x = travel + reach(column["tip_z_m"], column["bucket_angle_rad"]) - reach(0.0, 0.0)
        np.testing.assert_allclose(column["tip_x_m"], linkage_x, atol=2e-3)
        assert np.all(column["bucket_angle_rad"][:-1] <= stop(column["tip_z_m"][:-1]) + 1e-6)
        speed = column["final_drive_speed_rad_s"] * machine.wheel_radius_per_final_drive_m
        assert np.all(speed <= DIGGING_MAX_SPEED_M_S + 1e-6)
    assert travel[-1] > 0.3  # it drives into the pile rather than digging standing


def test_states_are_continuous_across_stages(reference: tuple[CycleScenario, CycleSolution]) -> None:
    _scenario, solution = reference
    for before, after in zip(solution.raw.stages, solution.raw.stages[1:], strict=False):
        np.testing.assert_allclose(before.states[-1], after.states[0], atol=1e-6)


@pytest.mark.parametrize("name", ["cycle_straight_pile", "cycle_curved_pile"])
def test_the_reports_other_pile_shapes_solve(name: str) -> None:
    solution = solve_cycle(_load(name))
    assert solution.status == "optimal", solution.message
    assert solution.verification is not None and solution.verification.passed


def test_warm_resolve_after_moving_the_pile_and_adding_payload(reference: tuple[CycleScenario, CycleSolution]) -> None:
    scenario, solution = reference
    moved = scenario.model_copy(
        update={
            "pile": scenario.pile.model_copy(update={"x_m": scenario.pile.x_m + 0.3}),
            "payload_kg": 1.1 * scenario.payload_kg,
        }
    )
    warm = solve_cycle(moved, warm_start=solution)
    assert warm.status == "optimal", warm.message
    assert warm.verification is not None and warm.verification.passed
    assert warm.construction_time_s == 0.0  # the built problem was reused
    assert warm.raw.iterations < solution.raw.iterations


def test_digging_alone_meets_the_reports_constraints() -> None:
    result = solve_digging()
    solution = result.solution
    assert solution.status == "optimal", solution.message
    assert solution.verification is not None and solution.verification.passed
    assert result.fill_area_m2 >= 1.0 - 1e-6
    assert abs(result.surface_residual_m) < 1e-6
    assert solution.cycle_time_s <= DIGGING_MAX_TIME_S + 1e-9
    assert solution.fuel_g > 0.0


def test_the_fee_makes_digging_cost_more_than_no_resistance_would() -> None:
    # Same problem, the FEE's resistance against the report's constant: the FEE's gravel resists more
    # than 15 kN at the depths a 1 m^2 cut reaches, so the digging costs more fuel.
    constant = solve_digging(resistance="constant_15kN").solution
    fee = solve_digging(resistance="fee").solution
    assert constant.ok and fee.ok
    assert fee.fuel_g > constant.fuel_g


def _document(**changes: object) -> dict:
    document = json.loads((SCENARIOS / "cycle_reference.json").read_text())
    document.update(changes)
    return document


def test_unknown_material_is_refused_listing_the_known_ones() -> None:
    with pytest.raises(WorksiteInputError, match="gravel"):
        api.validate_scenario(_document(material="peat"))


def test_payload_beyond_the_bucket_is_refused() -> None:
    with pytest.raises(ScenarioError, match="bucket"):
        api.validate_scenario(_document(payload_kg=9000))


def test_a_pile_too_small_for_the_payload_is_refused() -> None:
    pile = {"profile": "parabola", "x_m": 0, "y_m": 0, "heading_rad": 3.14159, "peak_height_m": 0.2}
    with pytest.raises(ScenarioError, match="pile"):
        api.validate_scenario(_document(pile=pile, payload_kg=3000))


def _random_cycle(rng: random.Random) -> CycleScenario:
    pile_heading = rng.uniform(-math.pi, math.pi)
    distance = rng.uniform(10.0, 16.0)
    bearing = pile_heading + math.pi + rng.uniform(-1.0, 1.0)  # the truck stands behind the approach
    pile_x, pile_y = rng.uniform(-5.0, 5.0), rng.uniform(-5.0, 5.0)
    document = {
        "kind": "cycle",
        "name": "random",
        "machine": "reference-midsize",
        "payload_kg": rng.uniform(1000.0, 4000.0),
        "material": rng.choice(material_ids()),
        "pile": {"profile": "parabola", "x_m": pile_x, "y_m": pile_y, "heading_rad": pile_heading},
        "dump": {
            "x_m": pile_x + distance * math.cos(bearing),
            "y_m": pile_y + distance * math.sin(bearing),
            # The truck's side faces the loader, 70-110 deg off the bearing (issue 14's site domain). A truck
            # in line beyond the loader (within ~35 deg of the bearing) needs a 180 deg turn (known limits).
            "heading_rad": bearing + rng.choice((-1.0, 1.0)) * rng.uniform(math.radians(70), math.radians(110)),
        },
    }
    scenario = parse_scenario(document)
    assert isinstance(scenario, CycleScenario)
    return scenario


@pytest.mark.slow
def test_twenty_random_feasible_cycles_solve_and_verify() -> None:
    rng = random.Random(2026)
    failures = []
    for k in range(20):
        scenario = _random_cycle(rng)
        solution = solve_cycle(scenario)
        verified = solution.verification is not None and solution.verification.passed
        if solution.status != "optimal" or not verified:
            check = solution.verification
            replay = (
                f"; replay off by {check.max_position_error_m:.3f} m, fuel {check.fuel_error_fraction:.2%}"
                if check
                else ""
            )
            failures.append(f"#{k} {scenario.material} {scenario.payload_kg:.0f} kg: {solution.message}{replay}")
    assert not failures, f"{len(failures)} of 20 random cycles failed:\n" + "\n".join(failures)


@pytest.mark.slow
def test_cycle_pareto_curve_is_monotone() -> None:
    curve = api.pareto(_load("cycle_reference"), (0.2, 0.35, 0.6))
    assert all(point.status == "optimal" for point in curve.points), curve.points
    assert curve.monotone


def test_the_separately_solved_phases_lead_to_the_same_optimum(reference) -> None:
    # Report sec. 2.2.3 starts the combined problem from its separately solved phases.
    scenario, geometric = reference
    phases = solve_cycle(scenario.model_copy(update={"initial_guess": "solved_phases"}))
    assert phases.ok and phases.verification is not None and phases.verification.passed
    assert phases.raw.cost == pytest.approx(geometric.raw.cost, rel=1e-4)


def test_a_start_cut_short_is_finished_by_a_monotone_restart_from_its_iterate(reference) -> None:
    # The reference cycle takes about 60 iterations from the geometric guess: 30 stop it short, and the
    # ladder's next rung restarts from that iterate, warm, with the monotone barrier update.
    scenario, _unconstrained = reference
    tight = scenario.model_copy(update={"solver": scenario.solver.model_copy(update={"max_iterations": 30})})
    solution = solve_cycle(tight)
    assert solution.verified, solution.message
    assert "monotone restart from its last iterate" in solution.message


def test_when_every_rung_fails_the_solve_says_so_and_hands_out_no_plan(reference) -> None:
    # 15 iterations are too few for every start: the geometric guess, its monotone restart, the separately
    # solved phases and the neighbour to continue from. The failure names each rung, and has no trajectory.
    scenario, _unconstrained = reference
    tight = scenario.model_copy(update={"solver": scenario.solver.model_copy(update={"max_iterations": 15})})
    solution = solve_cycle(tight)
    assert solution.status == "failed" and not solution.ok
    assert "restarted from the separately solved phases" in solution.message
    assert "the neighbour with the truck at the report's place did not solve" in solution.message
    with pytest.raises(ValueError, match="no trajectory"):
        solution.trajectory()
