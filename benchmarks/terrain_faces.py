"""Cycle costs for a real site's faces (issue 25): every candidate solved, in seconds, the same on any load.

Run: python -m benchmarks.terrain_faces [--busy 2]

The site (georeferenced: its south-west corner at 512,000 E, 4,180,000 N, a UTM-sized origin) carries
three mounds of different shapes, so their faces have different cross-sections: a flat-topped spoil
heap (4 m, sides 1 : 1.5), a long ridge with a rounded crest (3 m, 36 m long) and a low dome (2.2 m,
a cosine hump 13 m in radius). Each mound is a goal with three truck stands around its approach, so
the planner proposes one face per mound and pairs it with each stand; two machine models and four
face-advance points make 72 candidate solves (the planner's own candidate_specs and cycle_scenario).

Every candidate is solved from an empty cycle store in one process, as a plan's solve group runs, with
the shared structures compiled (``worksite compile-solvers``; the benchmark says if they are not).
Prints the share solved, the median and p95 wall time per solve (one process: per core), then the same
solves again with ``--busy`` processes spinning beside them, and the largest relative difference of any
candidate's cycle time or fuel between the two runs.

Targets: 100 % solved; median <= 3 s and p95 <= 10 s per solve; costs within 0.1 % under load.
Same-run baseline: 10,000 evaluations of the cycle model's dynamics (benchmarks/cycle_solve.py).
"""

from __future__ import annotations

import argparse
import math
import multiprocessing
import os
import statistics
import time
from dataclasses import dataclass

import numpy as np

from api_schemas.cycle_scenario import CycleScenario
from api_schemas.plan_request import PlanRequest
from api_schemas.scenario import load_scenario_file
from benchmarks.cycle_solve import SCENARIO as REFERENCE_CYCLE
from benchmarks.cycle_solve import baseline_s
from worksite_engine.api import solve_cost_group
from worksite_engine.optimal_control.loading_cycle import build_cycle_problem
from worksite_engine.scheduling.candidate_scenarios import cycle_scenario
from worksite_engine.scheduling.cycle_costs import MemoryCycleCostStore, cycle_key, solve_cycle_costs
from worksite_engine.scheduling.site_candidates import candidate_specs, prepare_site
from worksite_engine.site.cut_fill import compute_cut_fill, connected_regions
from worksite_engine.site.synthetic_site import SPOIL_SIDE_SLOPE_RAD
from worksite_engine.site.terrain_surface import TerrainSurface

MEDIAN_TARGET_S, P95_TARGET_S, LOAD_TARGET = 3.0, 10.0, 0.001
X0_M, Y0_M = 512_000.0, 4_180_000.0
WIDTH_M, LENGTH_M, BASE_M = 300.0, 120.0, 250.0
CENTRE_Y_M = 60.0
# Mound centres (site-local x, m); the approach to each is from the west.
HEAP_X_M, RIDGE_X_M, DOME_X_M = 60.0, 150.0, 240.0


def _heap(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """A square flat-topped spoil heap: 4 m high, 8 m top half-width, sides 1 : 1.5."""
    distance = np.maximum(np.abs(x - HEAP_X_M), np.abs(y - CENTRE_Y_M))
    return np.clip((8.0 + 4.0 / math.tan(SPOIL_SIDE_SLOPE_RAD) - distance) * math.tan(SPOIL_SIDE_SLOPE_RAD), 0.0, 4.0)


def _ridge(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """A ridge running north-south, 36 m long: a 3 m parabolic crest over a 9 m half-width, ends at 1 : 2."""
    across = np.clip(1.0 - ((x - RIDGE_X_M) / 9.0) ** 2, 0.0, None)
    along = np.clip((18.0 + 6.0 - np.abs(y - CENTRE_Y_M)) / 6.0, 0.0, 1.0)
    return 3.0 * across * along


def _dome(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """A low round hump: 2.2 m high, a cosine profile 13 m in radius."""
    radius = np.hypot(x - DOME_X_M, y - CENTRE_Y_M)
    return np.where(radius < 13.0, 1.1 * (1.0 + np.cos(math.pi * radius / 13.0)), 0.0)


def _grid(elevation: np.ndarray, note: str) -> TerrainSurface:
    return TerrainSurface(
        "synthetic", "meter", elevation_m=elevation, cell_size_m=1.0, x0_m=X0_M, y0_m=Y0_M, notes=(note,)
    )


def site_surfaces() -> tuple[TerrainSurface, TerrainSurface]:
    cols, rows = int(WIDTH_M), int(LENGTH_M)
    x, y = np.meshgrid(np.arange(cols) + 0.5, rows - 0.5 - np.arange(rows))
    ground = BASE_M - 0.01 * x
    mounds = _heap(x, y) + _ridge(x, y) + _dome(x, y)
    return _grid(ground + mounds, "terrain: heap, ridge, dome"), _grid(ground, "design: the pad under them")


def _region_ids(terrain: TerrainSurface, design: TerrainSurface) -> list[str]:
    regions = connected_regions(compute_cut_fill(terrain, design))
    centres = (HEAP_X_M, RIDGE_X_M, DOME_X_M)
    return [
        min(
            regions, key=lambda r: abs(r.centroid_m[0] - X0_M - cx) + abs(r.centroid_m[1] - Y0_M - CENTRE_Y_M)
        ).region_id
        for cx in centres
    ]


def site_request(terrain: TerrainSurface, design: TerrainSurface) -> PlanRequest:
    """Three goals, one per mound, each with three truck stands west of it (no faces given: the planner's own)."""
    dumps, goals = [], []
    for k, (region, centre_x) in enumerate(
        zip(_region_ids(terrain, design), (HEAP_X_M, RIDGE_X_M, DOME_X_M), strict=True)
    ):
        stands = []
        for j, (back_m, side_m, heading) in enumerate(((26.0, 0.0, -math.pi / 2), (22.0, 8.0, 0.0), (22.0, -8.0, 0.0))):
            dump_id = f"T{k + 1}{'abc'[j]}"
            stands.append(dump_id)
            dumps.append(
                {
                    "dump_id": dump_id,
                    "kind": "truck",
                    "x_m": X0_M + centre_x - back_m,
                    "y_m": Y0_M + CENTRE_Y_M + side_m,
                    "heading_rad": heading,
                    "truck_count": 6,
                    "haul_rate_t_per_h": 1500.0,
                }
            )
        goals.append({"goal_id": f"mound {k + 1}", "region_id": region, "dump_ids": stands, "tonnes": 500.0})
    return PlanRequest.model_validate(
        {
            "name": "benchmark: terrain faces",
            "dumps": dumps,
            "goals": goals,
            "fleet": [
                {"machine_model": "reference-midsize", "count": 2, "machine_rate_per_h": 95, "operator_rate_per_h": 45},
                {"machine_model": "large-30t", "count": 1, "machine_rate_per_h": 160, "operator_rate_per_h": 45},
            ],
            "shift": {"shift_length_h": 8.0, "block_length_h": 1.0},
        }
    )


def candidate_scenarios() -> list[CycleScenario]:
    terrain, design = site_surfaces()
    request = site_request(terrain, design)
    specs = candidate_specs(request, prepare_site(request, terrain, design, None))
    order = sorted(range(len(specs)), key=lambda i: (specs[i].candidate_id, specs[i].removed_bank_m3))
    return [cycle_scenario(specs[i]) for i in order]


@dataclass(frozen=True)
class Run:
    solve_s: list[float]
    figures: dict[str, tuple[float, float] | None]  # key: (cycle time, fuel), None when not solved
    wall_s: float
    load: float


def solve_all(scenarios: list[CycleScenario]) -> Run:
    started = time.perf_counter()
    costs = solve_cycle_costs(scenarios, MemoryCycleCostStore(), solve_cost_group)
    wall = time.perf_counter() - started
    figures: dict[str, tuple[float, float] | None] = {}
    for scenario in scenarios:
        cost = costs[cycle_key(scenario)]
        ok = cost.ok and cost.cycle_time_s is not None and cost.fuel_g is not None
        figures[scenario.name or ""] = (cost.cycle_time_s, cost.fuel_g) if ok else None  # type: ignore[assignment]
    return Run([costs[cycle_key(s)].solve_time_s for s in scenarios], figures, wall, os.getloadavg()[0])


def _spin(stop_at: float) -> None:
    while time.monotonic() < stop_at:
        pass


def _report(label: str, run: Run, base_s: float) -> None:
    times = sorted(run.solve_s)
    solved = sum(v is not None for v in run.figures.values())
    p95 = times[min(len(times) - 1, math.ceil(0.95 * len(times)) - 1)]
    median = statistics.median(times)
    print(
        f"{label}: {solved}/{len(times)} solved ({100 * solved / len(times):.0f} %), median {median:.2f} s "
        f"(x{median / base_s:.1f} baseline), p95 {p95:.2f} s, worst {times[-1]:.2f} s, all {run.wall_s:.0f} s, "
        f"load average {run.load:.1f}"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--busy", type=int, default=2, help="spinning processes beside the second run")
    args = parser.parse_args()
    scenarios = candidate_scenarios()
    compiled = {build_cycle_problem(s).compiled for s in scenarios}  # built (and loaded) before timing
    print(f"{len(scenarios)} candidate solves; structures compiled: {sorted(compiled)}; load {os.getloadavg()[0]:.1f}")
    base = baseline_s(load_scenario_file(REFERENCE_CYCLE))
    print(f"baseline: 10,000 cycle-model evaluations in {base:.3f} s")
    quiet = solve_all(scenarios)
    _report("quiet", quiet, base)
    context = multiprocessing.get_context("spawn")
    spinners = [context.Process(target=_spin, args=(time.monotonic() + 3600.0,), daemon=True) for _ in range(args.busy)]
    for spinner in spinners:
        spinner.start()
    try:
        busy = solve_all(scenarios)
    finally:
        for spinner in spinners:
            spinner.terminate()
    _report(f"beside {args.busy} busy processes", busy, base)
    differences = [
        max(abs(a[0] - b[0]) / a[0], abs(a[1] - b[1]) / a[1])
        for a, b in ((quiet.figures[k], busy.figures[k]) for k in quiet.figures)
        if a is not None and b is not None
    ]
    same_set = {k for k, v in quiet.figures.items() if v} == {k for k, v in busy.figures.items() if v}
    worst = max(differences, default=math.inf)
    print(
        f"largest relative difference under load: {worst:.2e} (target <= {LOAD_TARGET:g}); "
        f"same candidates solved: {same_set}"
    )
    ok = worst <= LOAD_TARGET and same_set and all(v is not None for v in quiet.figures.values())
    times = sorted(quiet.solve_s)
    ok = ok and statistics.median(times) <= MEDIAN_TARGET_S and times[math.ceil(0.95 * len(times)) - 1] <= P95_TARGET_S
    print("targets met" if ok else "targets NOT met")


if __name__ == "__main__":
    main()
