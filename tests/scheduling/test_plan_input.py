"""Bad input is refused with a sentence a site manager can act on."""

from __future__ import annotations

from dataclasses import replace

import pytest

from tests.scheduling.problems import tiny_instance
from worksite_engine.errors import WorksiteInputError
from worksite_engine.scheduling.allocation import allocate
from worksite_engine.scheduling.instance import DumpPoint, PlanInputError, ProductionGoal


def test_negative_goal() -> None:
    instance = tiny_instance()
    with pytest.raises(PlanInputError, match="asks for -5.0 t: a goal cannot be negative"):
        replace(instance, goals=(ProductionGoal("G1", "A", ("D1",), -5.0),))


def test_candidate_for_a_model_no_vehicle_is() -> None:
    instance = tiny_instance()
    stray = replace(instance.candidates[0], candidate_id="ghost", machine_model="ghost-model")
    with pytest.raises(PlanInputError, match="machine model 'ghost-model', which no vehicle of the fleet is"):
        allocate(replace(instance, candidates=(*instance.candidates, stray)))


@pytest.mark.parametrize(("field", "value"), [("cycle_time_s", 0.0), ("payload_kg", -1.0), ("bank_m3_per_cycle", 0.0)])
def test_candidate_figures_must_be_positive(field: str, value: float) -> None:
    instance = tiny_instance()
    bad = replace(instance.candidates[0], **{field: value})
    with pytest.raises(PlanInputError, match=f"{field} = {value}: it must be above zero"):
        allocate(replace(instance, candidates=(bad, *instance.candidates[1:])))


def test_truck_stand_without_haul_rate() -> None:
    instance = tiny_instance()
    stand = DumpPoint("D1", instance.dumps[0].pose, "truck", truck_count=2)
    with pytest.raises(PlanInputError, match="truck stand D1 has no haul rate"):
        allocate(replace(instance, dumps=(stand,)))


def test_goals_counting_the_same_tonnes_twice() -> None:
    instance = tiny_instance()
    goals = (ProductionGoal("G1", "A", ("D1",), 10.0), ProductionGoal("G2", "A", ("D1",), 10.0))
    with pytest.raises(PlanInputError, match="goals G1 and G2 both count tonnes from region A to D1"):
        allocate(replace(instance, goals=goals))


def test_refusals_are_input_errors_the_api_turns_into_4xx() -> None:
    assert issubclass(PlanInputError, WorksiteInputError)


def test_goal_no_candidate_serves() -> None:
    instance = tiny_instance()
    with pytest.raises(PlanInputError, match="goal G1 has no candidate cycle from region A to D1"):
        allocate(replace(instance, candidates=()))


def test_no_goals_is_an_empty_plan() -> None:
    instance = replace(tiny_instance(), goals=())
    allocation = allocate(instance)
    assert allocation.ok and allocation.cost == 0.0 and allocation.cycle_counts == {}
