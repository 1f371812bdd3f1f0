"""A solve's result depends on its inputs alone (issue 25, item 1).

Iteration budgets decide convergence; the wall-clock safety net only stops a solve the machine has
slowed past all reason, and such a stop is a transient failure that says so. The safety net is set
tiny here, through the scenario's ``solver.max_wall_time_s``, rather than by loading the machine: what
is under test is how the stop is classified and reported, not the timer. The load itself is tested
by solving the same cycle beside two busy processes.
"""

from __future__ import annotations

import json
import subprocess
import sys
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import numpy as np

from api_schemas.cycle_scenario import CycleScenario
from api_schemas.scenario import parse_scenario
from worksite_engine.optimal_control.cycle_ladder import solve_cycle
from worksite_engine.optimal_control.loading_cycle import build_cycle_problem
from worksite_engine.optimal_control.problem import PLAIN_STATUS_MESSAGES, SAFETY_STOP_STATUSES

SCENARIOS = Path(__file__).resolve().parents[2] / "scenarios"
# Far below one IPOPT iteration of the six-stage cycle (about 25 ms here), so the first iteration trips it.
TINY_SAFETY_S = 1e-3
# Words that would blame the input for a stop the machine's load caused.
BLAMING_WORDS = ("constraint", "cannot be reached", "unbounded", "ill-posed", "infeasible", "add candidates")


def reference(**solver: float) -> CycleScenario:
    document = json.loads((SCENARIOS / "cycle_reference.json").read_text())
    document["solver"] = {**document.get("solver", {}), **solver}
    scenario = parse_scenario(document)
    assert isinstance(scenario, CycleScenario)
    return scenario


def test_a_solve_the_safety_net_stops_is_a_transient_failure_after_a_second_climb() -> None:
    solution = solve_cycle(reference(max_wall_time_s=TINY_SAFETY_S))
    assert not solution.verified and solution.safety_stopped and solution.stopped
    assert solution.raw.return_status in SAFETY_STOP_STATUSES
    assert "climb 2 of the ladder" in solution.message, solution.message  # retried through the ladder once
    assert "safety limit" in solution.message and "too busy" in solution.message
    assert not any(word in solution.message for word in BLAMING_WORDS), solution.message


def test_the_safety_nets_sentence_never_blames_the_input() -> None:
    for status in SAFETY_STOP_STATUSES:
        sentence = PLAIN_STATUS_MESSAGES[status]
        assert "safety limit" in sentence and "not kept" in sentence
        assert not any(word in sentence for word in BLAMING_WORDS), sentence


@contextmanager
def busy_processes(count: int) -> Iterator[list[subprocess.Popen[bytes]]]:
    """Processes spinning on the CPU (this machine has two cores), ended by their own ids."""
    spinners = [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(count)]
    try:
        yield spinners
    finally:
        for spinner in spinners:
            spinner.kill()
            spinner.wait(timeout=10)


def test_a_cycle_solves_to_the_same_point_beside_two_busy_processes() -> None:
    scenario = reference()
    build_cycle_problem(scenario)  # built first, so both solves below start alike: cold, on the built problem
    quiet = solve_cycle(scenario)
    assert quiet.verified, quiet.message
    with busy_processes(2) as spinners:
        loaded = solve_cycle(scenario)
        assert all(spinner.poll() is None for spinner in spinners), "the load was there throughout"
    assert loaded.verified, loaded.message
    assert loaded.raw.iterations == quiet.raw.iterations
    assert loaded.raw.cost == quiet.raw.cost  # exactly: the same iterations on the same numbers
    np.testing.assert_array_equal(loaded.raw.primal, quiet.raw.primal)
