"""Gear choice per stage: the planning gear, the search over the machine's gear set, and the stop check."""

from __future__ import annotations

import numpy as np
import pytest

from api_schemas.scenario import TransportBounds, TransportScenario
from worksite_engine import api
from worksite_engine.optimal_control.gears import gear_set, holds_a_stop
from worksite_engine.optimal_control.transport import transport_stages
from worksite_engine.vehicle.control_models import transport_model
from worksite_engine.vehicle.params import load_machine


@pytest.fixture(scope="module")
def searched(reference_scenario: TransportScenario):
    scenario = reference_scenario.model_copy(update={"gear_selection": "search"})
    return api.to_schema(scenario, api.solve(scenario))


def test_fixed_selection_runs_every_stage_in_the_planning_gear(reference_scenario: TransportScenario) -> None:
    machine = load_machine(reference_scenario.machine)
    solution = api.optimize(reference_scenario)
    planning = machine.driveline.turbine_to_final_drive_ratio
    assert [s.gear_ratio for s in solution.stages] == [planning, planning]
    assert [s.gear for s in solution.stages] == [machine.transmission.reverse_gear_ratios.index(planning) + 1] * 2
    assert solution.gear_search == []


def test_search_is_never_worse_than_the_planning_gear(reference_scenario: TransportScenario, searched) -> None:
    fixed = api.optimize(reference_scenario)
    assert searched.status == "optimal" and searched.verification.passed
    assert searched.cost <= fixed.cost * (1 + 1e-6)
    first = searched.gear_search[0]
    assert first.gears == [s.gear for s in fixed.stages] and first.kept
    # The kept solution is the cheapest of the solved trials.
    solved = [t.cost for t in searched.gear_search if t.status == "optimal"]
    assert searched.cost == pytest.approx(min(solved), rel=1e-9)


def test_search_tries_every_other_gear_of_each_stage(reference_scenario: TransportScenario, searched) -> None:
    machine = load_machine(reference_scenario.machine)
    tried = {tuple(t.gears) for t in searched.gear_search}
    reverse = len(machine.transmission.reverse_gear_ratios)
    forward = len(machine.transmission.forward_gear_ratios)
    planning = searched.gear_search[0].gears
    assert {(g, planning[1]) for g in range(1, reverse + 1)} <= tried
    assert {(planning[0], g) for g in range(1, forward + 1)} <= tried


def test_the_trajectory_runs_in_the_gear_reported(searched) -> None:
    # The converter's speed ratio is turbine over engine speed, and the turbine turns at the gear's
    # ratio times the final drive: so each stage's trajectory gives back its own gear ratio.
    traj = {name: np.asarray(values) for name, values in searched.trajectory.items() if name != "stage"}
    stage = np.asarray(searched.trajectory["stage"])
    for summary in searched.stages:
        rows = (stage == summary.name) & (np.abs(traj["final_drive_speed_rad_s"]) > 5.0)
        ratio = (
            traj["speed_ratio"][rows] * traj["engine_speed_rad_s"][rows] / np.abs(traj["final_drive_speed_rad_s"][rows])
        )
        assert ratio == pytest.approx(summary.gear_ratio, rel=1e-9)


def test_first_gear_cannot_hold_a_stop_on_the_reports_brake_bound_but_can_on_the_brakes_capacity() -> None:
    machine = load_machine("reference-midsize")
    first = machine.transmission.forward_gear_ratios[0]
    report_bound = transport_stages(transport_model(machine), TransportBounds(), 10)
    assert report_bound[1].control_interval("brake_torque_n_m")[1] == 1500.0
    assert not holds_a_stop(report_bound[1], first, payload_kg=0.0)
    assert holds_a_stop(report_bound[1], gear_set(machine, report_bound[1])[1], payload_kg=0.0)
    capacity = machine.driveline.service_brake_capacity_n_m
    full_brake = transport_stages(transport_model(machine), TransportBounds(brake_torque_n_m=(0.0, capacity)), 10)
    assert holds_a_stop(full_brake[1], first, payload_kg=0.0)


def test_a_cancelled_search_stops_at_once(reference_scenario: TransportScenario) -> None:
    planning_iterations = api.solve(reference_scenario).raw.iterations
    seen: list[str] = []

    def cancel_during_the_first_trial(fraction: float, message: str) -> bool:
        seen.append(message)
        return sum(m.startswith("IPOPT iteration") for m in seen) > planning_iterations + 2

    scenario = reference_scenario.model_copy(update={"gear_selection": "search"})
    solution = api.solve(scenario, progress=cancel_during_the_first_trial)
    solved = [t for t in solution.gear_trials if t.status not in ("cannot hold the stop",)]
    assert len(solved) == 2  # the planning gears, then the one trial the cancellation stopped
    assert solution.gear_trials[-1].status == "failed" and not solution.gear_trials[-1].kept
