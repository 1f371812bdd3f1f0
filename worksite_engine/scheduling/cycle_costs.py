"""Candidate cycle costs from real optimizer solves, each solved once and kept under a hash of its inputs.

Every figure the allocation prices comes from a verified six-stage cycle solve (never a guess): a
candidate whose solve fails is left out of the plan with the solver's reason. Solves are grouped by
what fixes the NLP's structure (machine, material, the pile profile's kind and point count; a face's
shape is a parameter): inside a group, solved in order in one process, each solve is seeded from the
nearest one solved before it, and groups run in parallel on the caller's executor (worker processes).
A store (in memory here; the service keeps one in its database) answers repeated inputs without solving.

Only what the inputs decide is stored: verified costs, and structural verdicts (an unreachable or
refused cycle, an infeasible one, an iteration budget spent). A solve the wall-clock safety net
stopped is ``transient``: it is handed to the caller but never stored, so the next run solves it
afresh instead of finding the failure (decision #781).
"""

from __future__ import annotations

import hashlib
import json
import os
from collections.abc import Callable, Iterable, Mapping
from concurrent.futures import Executor
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol

from api_schemas.cycle_scenario import CycleScenario
from worksite_engine.optimal_control.cycle_ladder import LADDER_BUDGETS
from worksite_engine.optimal_control.loading_cycle import problem_structure_key

# Bump when a model, a solver setting or the cost's meaning changes: stored costs of older models
# then miss, and are solved again, instead of being priced as if they were today's. 2: iteration
# budgets decide a solve, and a wall-clock stop is never stored (decision #784); the stores of version
# 1 hold such stops as if they were verdicts. 3: a face's shape is an NLP parameter and each solve is
# seeded from its nearest solved neighbour, so a failure stored by 2 may solve now (issue 25).
COST_MODEL_VERSION = "cycle-costs-3"
FUEL_MODEL = (
    "optimizer plan on the control-oriented cycle model (report eq. 29-51, 92-117); "
    "see the plan's fuel_note for its gap to the full-order replay"
)


@dataclass(frozen=True)
class CycleCost:
    """One solved cycle: its figures if it verified, the reason if not, and the solution document."""

    key: str
    status: str  # "optimal" or "failed"
    message: str
    cycle_time_s: float | None
    fuel_g: float | None
    solve_time_s: float
    solution: dict[str, Any] | None  # the TransportSolution document (trajectory included) when optimal
    # The wall-clock safety net (or a cancellation) stopped the solve: the machine's load decided it, so
    # it is never stored, and a plan that needs it fails as the solver's failure, not the input's.
    transient: bool = False

    @property
    def ok(self) -> bool:
        return self.status == "optimal" and not self.transient

    def as_dict(self) -> dict[str, Any]:
        return dict(self.__dict__)

    @classmethod
    def from_dict(cls, document: Mapping[str, Any]) -> CycleCost:
        defaults = {"transient": False}
        return cls(**{name: document.get(name, defaults.get(name)) for name in cls.__dataclass_fields__})


class CycleCostStore(Protocol):
    """Where solved cycle costs are kept between plans."""

    def get(self, key: str) -> CycleCost | None: ...

    def put(self, cost: CycleCost) -> None: ...


class MemoryCycleCostStore:
    """A store for one process (the CLI's and the tests')."""

    def __init__(self) -> None:
        self._costs: dict[str, CycleCost] = {}

    def get(self, key: str) -> CycleCost | None:
        return self._costs.get(key)

    def put(self, cost: CycleCost) -> None:
        self._costs[cost.key] = cost


def cycle_key(scenario: CycleScenario) -> str:
    """SHA-256 of what decides a cycle's solution: the scenario less its name and its wall-clock safety net
    (which decides nothing that is stored), the cost model's version and the solve ladder's budgets."""
    document = scenario.model_dump(
        mode="json", exclude={"name": True, "description": True, "solver": {"max_wall_time_s"}}
    )
    canonical = json.dumps(
        {"version": COST_MODEL_VERSION, "ladder": LADDER_BUDGETS, "scenario": document}, sort_keys=True
    )
    return hashlib.sha256(canonical.encode()).hexdigest()


def structure_group(scenario: CycleScenario) -> str:
    """Scenarios of one group share one built NLP (machine, material, the pile's structure, not its shape), so
    each is seeded from its nearest solved neighbour in the group: another face, another dump."""
    return problem_structure_key(scenario)


ProgressCallback = Callable[[int, int], None]  # (solved or found, total)
# Asked between solves and at every IPOPT iteration of an in-process solve; True: stop (a cancellation,
# or the job's budget spent).
StopCheck = Callable[[], bool]
# Solves one structure group in order, warm-starting each from the last, in a worker process: takes
# [(key, scenario document)] and, in this process, a StopCheck; returns CycleCost.as_dict() documents
# (with a StopCheck that said stop, only those solved before it: a solve cut short is never returned).
# The engine's front door (worksite_engine.api.solve_cost_group) provides it, as it owns judging and
# serializing a solve.
GroupSolver = Callable[..., list[dict[str, Any]]]


def solve_cycle_costs(
    scenarios: Iterable[CycleScenario],
    store: CycleCostStore,
    solve_group: GroupSolver,
    executor: Executor | None = None,
    progress: ProgressCallback | None = None,
    should_stop: StopCheck | None = None,
) -> dict[str, CycleCost]:
    """Every scenario's cost, by key: from the store where known, else solved (in parallel on ``executor``).

    Once ``should_stop`` says stop, the costs solved so far are kept in the store and returned, and no
    further group is started: the caller, who asked to stop, does not read the missing ones. A
    ``transient`` cost is returned and never stored.
    """
    by_key = {cycle_key(s): s for s in scenarios}
    costs: dict[str, CycleCost] = {}
    missing: dict[str, list[tuple[str, dict[str, Any]]]] = {}
    for key, scenario in by_key.items():
        known = store.get(key)
        if known is not None:
            costs[key] = known
        else:
            missing.setdefault(structure_group(scenario), []).append((key, scenario.model_dump(mode="json")))
    total = len(by_key)
    if progress:
        progress(len(costs), total)
    groups = list(missing.values())
    results: Iterable[list[dict[str, Any]]]
    if executor is None and should_stop is not None:
        results = (solve_group(group, should_stop) for group in groups)
    elif executor is None:
        results = map(solve_group, groups)
    else:  # solved elsewhere: stopped between groups only
        results = executor.map(solve_group, groups)
    for solved in results:
        for document in solved:
            cost = CycleCost.from_dict(document)
            if not cost.transient:
                store.put(cost)
            costs[cost.key] = cost
        if progress:
            progress(len(costs), total)
        if should_stop is not None and should_stop():
            break
    return costs


class DirectoryCycleCostStore:
    """A store on disk for the CLI: one JSON file per key, written whole or not at all."""

    def __init__(self, directory: Path) -> None:
        self.directory = directory
        directory.mkdir(parents=True, exist_ok=True)

    def _path(self, key: str) -> Path:
        return self.directory / f"{key}.json"

    def get(self, key: str) -> CycleCost | None:
        path = self._path(key)
        if not path.is_file():
            return None
        try:
            return CycleCost.from_dict(json.loads(path.read_text(encoding="utf-8")))
        except (ValueError, KeyError, TypeError):
            return None  # a damaged entry is solved again, not trusted

    def put(self, cost: CycleCost) -> None:
        staged = self._path(cost.key).with_suffix(".part")
        staged.write_text(json.dumps(cost.as_dict()), encoding="utf-8")
        os.replace(staged, self._path(cost.key))
