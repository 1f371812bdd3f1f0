"""The NLP structures a fresh install compiles ahead (``worksite compile-solvers``, run by scripts/setup.sh).

Since a pile's shape is an NLP parameter (issue 25), a handful of structures covers what the product
solves: the report's scenes (scenarios/*.json: the transport, and the cycle on the parabola, straight
and curved piles) and a site's terrain faces, one structure per machine model for the default
material (every face is a 17-point polyline, :mod:`worksite_engine.scheduling.dig_faces`). Each is
compiled in its own process into the solver cache (:mod:`.optimal_control.compiled_solvers`), where
every later process finds it; one already there is only loaded. Other materials, moistures and meshes
still solve, building their problem in the process that needs it (about 1.6 s) and evaluating it
through CasADi's virtual machine.
"""

from __future__ import annotations

import math
import os
import time
from collections.abc import Iterable
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from api_schemas.cycle_scenario import CycleScenario, DumpPose, PileSpec
from api_schemas.plan_request import PlanOptions, WeatherSpec
from api_schemas.scenario import Scenario, load_scenario_file
from worksite_engine.optimal_control.loading_cycle import build_cycle_problem
from worksite_engine.optimal_control.transport import build_transport_problem
from worksite_engine.scheduling.dig_faces import SECTION_LENGTH_M, SECTION_STEP_M
from worksite_engine.solver_cache_settings import SolverCacheError
from worksite_engine.vehicle.params import available_machines, load_machine

SCENARIO_DIR = Path(__file__).resolve().parents[1] / "scenarios"
SHIPPED_SCENES = ("transport_reference.json", "cycle_reference.json")
# A representative face: any 17-point section builds the structure; a 34 deg spoil slope (1 : 1.5).
FACE_SLOPE = 1.0 / 1.5


@dataclass(frozen=True)
class CompiledStructure:
    """One structure's outcome: which scene stood for it, whether it is compiled, how long it took."""

    label: str
    compiled: bool
    seconds: float
    reason: str = ""  # why it is not compiled (no C compiler, a failed compile)


def site_face_scenario(machine_model: str) -> CycleScenario:
    """A terrain face's cycle for ``machine_model`` on the default material: it builds the structure every
    face of a site solves on (the shape's numbers are parameters)."""
    distances = np.arange(0.0, SECTION_LENGTH_M + 1e-9, SECTION_STEP_M)
    return CycleScenario(
        kind="cycle",
        name=f"site face ({machine_model})",
        machine=machine_model,
        payload_kg=load_machine(machine_model).mass.rated_payload_kg,
        material=PlanOptions().default_material,
        moisture=WeatherSpec().moisture,
        pile=PileSpec(
            profile="polyline",
            x_m=0.0,
            y_m=0.0,
            heading_rad=0.0,
            distances_m=[float(d) for d in distances],
            heights_m=[round(float(d) * FACE_SLOPE, 3) for d in distances],
        ),
        dump=DumpPose(x_m=-14.0, y_m=4.0, heading_rad=-math.pi / 2),
    )


def structure_scenarios() -> list[Scenario]:
    """One scene per structure to compile: the shipped scenes, then a site face per machine model."""
    scenes: list[Scenario] = [load_scenario_file(SCENARIO_DIR / name) for name in SHIPPED_SCENES]
    return scenes + [site_face_scenario(model) for model in available_machines()]


def _compile(scenario: Scenario) -> CompiledStructure:
    os.environ["WORKSITE_SOLVER_CACHE"] = "compile"  # this worker process only
    started = time.perf_counter()
    label = scenario.name or "scenario"
    try:
        if isinstance(scenario, CycleScenario):
            problem = build_cycle_problem(scenario)
        else:
            problem = build_transport_problem(scenario)
    except SolverCacheError as exc:  # the product still solves, only slower to start: say so, go on
        return CompiledStructure(label, False, time.perf_counter() - started, str(exc))
    return CompiledStructure(label, problem.compiled, time.perf_counter() - started)


def compile_structures(scenarios: Iterable[Scenario], jobs: int) -> list[CompiledStructure]:
    """Compile each scenario's structure into the solver cache, ``jobs`` at a time (separate processes)."""
    with ProcessPoolExecutor(max_workers=max(jobs, 1)) as pool:
        return list(pool.map(_compile, scenarios))
