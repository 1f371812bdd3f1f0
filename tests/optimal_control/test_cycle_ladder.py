"""The solve ladder and the pile's frame (issue 14): every cycle solves, wherever the site puts it."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from api_schemas.cycle_scenario import CycleScenario
from api_schemas.scenario import parse_scenario
from worksite_engine.errors import ScenarioError
from worksite_engine.optimal_control import loading_cycle
from worksite_engine.optimal_control.cycle_ladder import home_scenario, solve_cycle
from worksite_engine.optimal_control.pile_frame import PileFrame

SCENARIOS = Path(__file__).resolve().parents[2] / "scenarios"


def _reference() -> CycleScenario:
    scenario = parse_scenario(json.loads((SCENARIOS / "cycle_reference.json").read_text()))
    assert isinstance(scenario, CycleScenario)
    return scenario


def _moved(scenario: CycleScenario, turn_rad: float, dx_m: float, dy_m: float) -> CycleScenario:
    """The whole scene turned by ``turn_rad`` about the origin, then moved by (dx, dy)."""
    c, s = math.cos(turn_rad), math.sin(turn_rad)

    def place(x: float, y: float) -> tuple[float, float]:
        return c * x - s * y + dx_m, s * x + c * y + dy_m

    pile_x, pile_y = place(scenario.pile.x_m, scenario.pile.y_m)
    dump_x, dump_y = place(scenario.dump.x_m, scenario.dump.y_m)
    return scenario.model_copy(
        update={
            "pile": scenario.pile.model_copy(
                update={"x_m": pile_x, "y_m": pile_y, "heading_rad": scenario.pile.heading_rad + turn_rad}
            ),
            "dump": scenario.dump.model_copy(
                update={"x_m": dump_x, "y_m": dump_y, "heading_rad": scenario.dump.heading_rad + turn_rad}
            ),
        }
    )


def test_the_pile_frame_round_trips_poses() -> None:
    frame = PileFrame(312.5, -845.0, 2.1)
    x, y, heading = frame.to_frame(300.0, -850.0, 0.4)
    back = frame.to_site(np.array([x]), np.array([y]), np.array([heading]))
    np.testing.assert_allclose([float(v[0]) for v in back], [300.0, -850.0, 0.4], atol=1e-9)


def test_a_scene_turned_and_moved_into_site_coordinates_plans_the_same_cycle() -> None:
    reference = _reference()
    moved = _moved(reference, 1.1, 350.0, -420.0)
    here, there = solve_cycle(reference), solve_cycle(moved)
    assert here.verified and there.verified, (here.message, there.message)
    assert there.cycle_time_s == pytest.approx(here.cycle_time_s, rel=5e-3)
    assert there.fuel_g == pytest.approx(here.fuel_g, rel=5e-3)
    # The trajectory is handed out in site coordinates: it starts and ends at the moved truck.
    columns = there.trajectory()
    for k in (0, -1):
        assert math.hypot(columns["x_m"][k] - moved.dump.x_m, columns["y_m"][k] - moved.dump.y_m) < 1e-6
        assert math.remainder(columns["heading_rad"][k] - moved.dump.heading_rad, 2 * math.pi) == pytest.approx(0.0)


def test_explicit_site_bounds_keep_their_axes_and_still_bind() -> None:
    reference = _reference()
    moved = _moved(reference, 0.0, 500.0, 200.0)
    boxed = moved.model_copy(update={"bounds": moved.bounds.model_copy(update={"x_m": (490.0, 520.0)})})
    assert PileFrame.of(boxed).rotation_rad == 0.0
    solution = solve_cycle(boxed)
    assert solution.verified, solution.message
    x = solution.trajectory()["x_m"]
    assert x.min() >= 490.0 - 1e-6 and x.max() <= 520.0 + 1e-6


def test_an_unreachable_dump_is_refused_before_the_nlp_naming_the_pose() -> None:
    reference = _reference()
    far = reference.model_copy(
        update={
            "dump": reference.dump.model_copy(update={"x_m": 400.0}),
            "bounds": reference.bounds.model_copy(update={"transport_stage_duration_s": (0.5, 20.0)}),
        }
    )
    built = loading_cycle.build_count
    with pytest.raises(ScenarioError, match=r"\(400\.0, -4\.0\) m heading 1\.571 rad") as refused:
        solve_cycle(far)
    assert "cannot be reached" in str(refused.value)
    assert loading_cycle.build_count == built  # no NLP was built for it


def test_the_home_neighbour_stands_on_the_targets_side_of_the_pile() -> None:
    reference = _reference()
    frame = PileFrame.of(reference)
    target = frame.scenario_in_frame(reference)
    home = home_scenario(target)
    assert home.dump.x_m == pytest.approx(-14.0) and abs(home.dump.y_m) == pytest.approx(4.0)
    assert math.copysign(1.0, home.dump.y_m) == math.copysign(1.0, target.dump.y_m)


@pytest.mark.slow
def test_the_truck_close_beside_the_pile_with_a_heavy_gravel_load_solves() -> None:
    # Issue 14: this cycle failed from both direct starts (500 iterations each, "probably unreachable").
    reference = _reference()
    hard = reference.model_copy(
        update={"dump": reference.dump.model_copy(update={"x_m": 12.0, "y_m": -7.0}), "payload_kg": 2500.0}
    )
    solution = solve_cycle(hard)
    assert solution.verified, solution.message
