"""The ``worksite`` command: a thin shell over :mod:`worksite_engine.api`.

Exit codes: 0 success, 1 the optimizer failed (the message says why),
2 the input was refused (the message says which field and why).
"""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from api_schemas.evaluation import load_evaluation_file
from api_schemas.scenario import ScenarioFileError
from api_schemas.solution import ParetoCurve, TransportSolution
from worksite_engine import api
from worksite_engine.bridge.vehicle_command import add_vehicle_parser
from worksite_engine.errors import SolverTimeoutError, WorksiteInputError
from worksite_engine.optimal_control.problem import SAFETY_WALL_TIME_S
from worksite_engine.trajectory_files import write_pareto, write_simulation, write_solution
from worksite_engine.vehicle.commands import load_command_file
from worksite_engine.vehicle.params import available_machines, load_machine
from worksite_engine.vehicle.simulation import SimulationError

EXIT_OK, EXIT_SOLVE_FAILED, EXIT_BAD_INPUT = 0, 1, 2


def _positive_seconds(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not (math.isfinite(value) and value > 0.0):
        raise argparse.ArgumentTypeError(f"{text!r} is not a number of seconds above zero")
    return value


def _gear_label(gear: int | None, ratio: float | None) -> str:
    if ratio is None:
        return "neutral"
    return f"{gear}" if gear is not None else f"{ratio:g}:1"


def _summary(solution: TransportSolution) -> str:
    lines = [
        f"scenario   {solution.scenario}  (machine {solution.machine})",
        f"status     {solution.status}: {solution.message}",
    ]
    if solution.status == "optimal":
        assert solution.cycle_time_s is not None and solution.fuel_g is not None and solution.cost is not None
        lines += [
            f"cycle time {solution.cycle_time_s:8.2f} s",
            f"fuel       {solution.fuel_g:8.2f} g",
            f"cost       {solution.cost:8.2f}",
            "",
            f"{'stage':<20} {'duration_s':>10} {'fuel_g':>8} {'gear':>8}",
        ]
        lines += [
            f"{s.name:<20} {s.duration_s:>10.2f} {s.fuel_g:>8.2f} {_gear_label(s.gear, s.gear_ratio):>8}"
            for s in solution.stages
        ]
        if solution.gear_search:
            solved = sum(t.status == "optimal" for t in solution.gear_search)
            lines.append(f"gear search: {len(solution.gear_search)} trials, {solved} solved (solution.json lists them)")
    if solution.verification is not None:
        v = solution.verification
        lines += [
            "",
            f"verification {'passed' if v.passed else 'FAILED'}: final position error {v.final_position_error_m:.3f} m "
            f"(limit {v.position_tolerance_m} m), fuel error {100 * v.fuel_error_fraction:.2f} % "
            f"(limit {100 * v.fuel_tolerance_fraction:g} %)",
        ]
    lines.append(
        f"solver     {solution.solver.return_status}, {solution.iterations} iterations, "
        f"{solution.solve_time_s:.2f} s wall (construction {solution.solver.construction_time_s:.2f} s)"
    )
    return "\n".join(lines)


def _pareto_table(curve: ParetoCurve) -> str:
    lines = [f"{'w_time':>8} {'w_fuel':>7} {'status':>8} {'time_s':>8} {'fuel_g':>8}"]
    for p in curve.points:
        time_s = f"{p.cycle_time_s:8.2f}" if p.cycle_time_s is not None else f"{'-':>8}"
        fuel_g = f"{p.fuel_g:8.2f}" if p.fuel_g is not None else f"{'-':>8}"
        lines.append(f"{p.weight_time:>8g} {p.weight_fuel:>7g} {p.status:>8} {time_s} {fuel_g}")
    lines.append(f"monotone (less time costs more fuel): {'yes' if curve.monotone else 'NO'}")
    return "\n".join(lines)


def _optimize(args: argparse.Namespace) -> int:
    scenario = api.load_scenario(args.scenario)
    solution = api.optimize(scenario)
    print(_summary(solution))
    for path in write_solution(solution, args.out):
        print(f"wrote {path}")
    return EXIT_OK if solution.status == "optimal" else EXIT_SOLVE_FAILED


def _pareto(args: argparse.Namespace) -> int:
    scenario = api.load_scenario(args.scenario)
    weights = [float(w) for w in args.time_weights.split(",")] if args.time_weights else None
    if weights is not None and any(w <= 0 for w in weights):
        raise ScenarioFileError("--time-weights must all be positive")
    curve = api.pareto(scenario, weights)
    print(_pareto_table(curve))
    for path in write_pareto(curve, args.out):
        print(f"wrote {path}")
    solved = all(p.status == "optimal" for p in curve.points)
    return EXIT_OK if solved else EXIT_SOLVE_FAILED


def _simulate(args: argparse.Namespace) -> int:
    commands = load_command_file(args.inputs)
    trace = api.simulate(args.machine, commands, args.model, args.converter)
    end = trace.t_s[-1]
    print(
        f"{trace.model} model of {args.machine}: {end:.1f} s simulated in {trace.wall_time_s:.2f} s wall "
        f"({end / trace.wall_time_s:.0f}x real time)"
    )
    print(
        f"fuel {trace.states['fuel_g'][-1]:.1f} g, distance {trace.states['x_m'][-1]:.1f} m (x), "
        f"peak bucket pin height {trace.outputs['bucket_pin_height_m'].max():.2f} m"
    )
    for path in write_simulation(trace, args.machine, args.out):
        print(f"wrote {path}")
    return EXIT_OK


def _evaluate(args: argparse.Namespace) -> int:
    from worksite_engine.evaluation.transport_evaluation import COLUMNS, evaluate_scenario, evaluation_csv

    scenario = load_evaluation_file(args.scenario)
    evaluation = evaluate_scenario(scenario)
    width = max(len(label) for label, _ in evaluation.rows())
    print(f"{'':<{width}}  " + "  ".join(f"{name:>23}" for name in COLUMNS))
    for label, cells in evaluation.rows():
        print(f"{label:<{width}}  " + "  ".join(f"{c:>23.2f}" if isinstance(c, float) else f"{c:>23}" for c in cells))
    print(
        f"phase times: baseline transport with lifting {evaluation.baseline_duration_s('loaded'):.2f} s, "
        f"optimized {evaluation.loaded.duration_s:.2f} s; after dumping "
        f"{evaluation.baseline_duration_s('empty'):.2f} s, optimized {evaluation.empty.duration_s:.2f} s"
    )
    for label, replay, failure in (
        ("baseline", evaluation.baseline_testbed, ""),
        ("optimized transport with lifting", evaluation.loaded.testbed, evaluation.loaded.testbed_failure),
        ("optimized transport after dumping", evaluation.empty.testbed, evaluation.empty.testbed_failure),
    ):
        if replay is None:
            print(f"testbed, {label}: not replayed, the testbed could not follow it ({failure})")
            continue
        last = replay.result.runs[-1]
        print(
            f"testbed, {label}: speed RMSE {last.speed_rmse_pct:.2f} %, torque RMSE {last.torque_rmse_pct:.2f} % "
            f"(run {last.run}; {100 * replay.outside_envelope_fraction:.0f} % of samples outside the testbed envelope)"
        )
    args.out.mkdir(parents=True, exist_ok=True)
    path = args.out / "evaluation.csv"
    path.write_text(evaluation_csv(evaluation), encoding="utf-8")
    print(f"wrote {path}")
    return EXIT_OK


def _evaluate_cycle(args: argparse.Namespace) -> int:
    from worksite_engine.evaluation.cycle_evaluation import cycle_evaluation_csv, evaluate_cycle_scenario

    evaluation = evaluate_cycle_scenario(load_evaluation_file(args.scenario))
    print("whole cycle on the full-order model, both meeting the pile (dump phase excluded)")
    print("baseline and optimized: replayed on the full-order model; plan: the optimizer's control model")
    print(f"{'g of fuel':<24}{'baseline':>10}{'optimized':>11}{'benefit':>10}{'plan':>9}{'replay/plan':>13}")
    plan = evaluation.plan_by_phase_g()
    for label, base, optimized in evaluation.rows():
        over = 100 * (optimized / plan[label] - 1)
        print(
            f"{label:<24}{base:>10.2f}{optimized:>11.2f}{100 * (1 - optimized / base):>9.1f}%"
            f"{plan[label]:>9.2f}{over:>+12.1f}%"
        )
    print(
        f"cycle time: baseline {evaluation.baseline_time_s():.2f} s, optimized {evaluation.optimized_time_s:.2f} s "
        f"(plan {evaluation.solution.fuel_g:.2f} g); payload dug: baseline {evaluation.baseline_payload_kg:.0f} kg, "
        f"optimized {evaluation.optimized_payload_kg:.0f} kg (carried at most {evaluation.scenario.payload_kg:g} kg)"
    )
    base_miss, optimized_miss = evaluation.end_miss_m
    print(f"end pose missed by: baseline {base_miss:.2f} m, optimized {optimized_miss:.2f} m")
    args.out.mkdir(parents=True, exist_ok=True)
    path = args.out / "cycle_evaluation.csv"
    path.write_text(cycle_evaluation_csv(evaluation), encoding="utf-8")
    print(f"wrote {path}")
    return EXIT_OK


def _dig(args: argparse.Namespace) -> int:
    result = api.dig(args.machine, args.material, args.resistance)
    solution = result.solution
    print(f"digging alone (report eq. 79-91): {args.machine}, {args.material}, resistance {args.resistance}")
    print(f"status     {solution.status}: {solution.message}")
    if solution.ok and solution.verification is not None:
        print(f"time       {solution.cycle_time_s:.2f} s (limit {result.max_time_s:g} s)")
        print(f"fuel       {solution.fuel_g:.2f} g (report: about 14 g)")
        print(f"fill area  {result.fill_area_m2:.3f} m^2 (at least {result.required_fill_area_m2:g} m^2)")
        print(f"tip off the pile surface at the end: {abs(result.surface_residual_m):.2e} m")
        v = solution.verification
        print(f"replay     {v.final_position_error_m:.3f} m, fuel {100 * v.fuel_error_fraction:.3f} %")
    return EXIT_OK if solution.ok else EXIT_SOLVE_FAILED


def _plan(args: argparse.Namespace) -> int:
    import json
    from concurrent.futures import ProcessPoolExecutor

    from api_schemas.plan_request import PlanRequest, load_site_plan_file
    from worksite_engine.scheduling.cycle_costs import DirectoryCycleCostStore
    from worksite_engine.scheduling.plan_exports import (
        cycle_table_csv,
        paths_geojson,
        vehicle_trajectory,
        vehicle_trajectory_csv,
    )

    site = load_site_plan_file(args.site)
    terrain, design, materials = api.read_site_surfaces(site, args.site.parent)
    request = PlanRequest.model_validate(site.model_dump(exclude={"terrain", "design", "materials"}))
    store = DirectoryCycleCostStore(args.cache or args.out / "cycle_costs")

    def progress(fraction: float, message: str) -> bool:
        print(f"[{100 * fraction:5.1f} %] {message}", file=sys.stderr, flush=True)
        return False

    with ProcessPoolExecutor(max_workers=args.workers) as executor:
        document = api.plan(
            request,
            terrain,
            design,
            materials,
            store,
            executor=executor,
            progress=progress,
            solve_safety_s=args.solve_safety_s,
        )
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "plan.json").write_text(document.model_dump_json(indent=1), encoding="utf-8")
    print(f"plan       {document.status}: {document.message}")
    if document.status != "planned":  # infeasible is an answer (exit 0); failed is the solver's (exit 1)
        print(f"wrote {args.out / 'plan.json'}")
        return EXIT_SOLVE_FAILED if document.status == "failed" else EXIT_OK
    (args.out / "plan_cycles.csv").write_text(cycle_table_csv(document), encoding="utf-8")
    solutions = {}
    for key in {c.trajectory_key for c in document.cycles}:
        cost = store.get(key)
        solutions[key] = (cost.solution if cost is not None else None) or {}
    folder = args.out / "trajectories"
    folder.mkdir(exist_ok=True)
    for vehicle in document.vehicles:
        columns = vehicle_trajectory(document, vehicle.vehicle_id, solutions)
        (folder / f"{vehicle.vehicle_id}.csv").write_text(vehicle_trajectory_csv(columns), encoding="utf-8")
        (folder / f"{vehicle.vehicle_id}.json").write_text(json.dumps(columns), encoding="utf-8")
    (args.out / "paths.geojson").write_text(json.dumps(paths_geojson(document, solutions)), encoding="utf-8")
    for goal in document.goals:
        simulated = "" if goal.tonnes_simulated is None else f", simulated {goal.tonnes_simulated:,.0f} t"
        print(f"goal {goal.goal_id}: asked {goal.tonnes_asked:,.0f} t, planned {goal.tonnes_planned:,.0f} t{simulated}")
    for policy in document.simulation:
        print(f"simulated {policy.policy:<16} {policy.tonnes:>9,.0f} t {policy.cost:>10,.0f} {document.currency}")
    print(f"wrote {args.out}/plan.json, plan_cycles.csv, paths.geojson and trajectories/")
    return EXIT_OK


def _machines(_args: argparse.Namespace) -> int:
    for model_id in available_machines():
        machine = load_machine(model_id)
        print(f"{model_id:<20} {machine.description}")
    return EXIT_OK


def _compile_solvers(args: argparse.Namespace) -> int:
    from worksite_engine.solver_cache_settings import cache_dir
    from worksite_engine.solver_structures import compile_structures, structure_scenarios

    for outcome in compile_structures(structure_scenarios(), args.jobs):
        state = "compiled" if outcome.compiled else f"not compiled: {outcome.reason or 'see the solver cache settings'}"
        print(f"{outcome.label:<40} {state} ({outcome.seconds:.1f} s)")
    print(f"solver cache: {cache_dir()}")
    return EXIT_OK


# Adds more subcommands to the ``worksite`` parser: the service's (serve, keys) live in backend/cli.py,
# which stands above the engine and hands them in, so the engine never imports the service.
CommandAdder = Callable[[Any], None]


def build_parser(more_commands: CommandAdder | None = None) -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="worksite", description="Worksite Planner: wheel-loader cycle optimization")
    commands = parser.add_subparsers(dest="command", required=True)
    optimize = commands.add_parser("optimize", help="optimize one scenario and write solution.json and trajectory.csv")
    optimize.add_argument("--scenario", type=Path, required=True, help="scenario JSON file")
    optimize.add_argument("--out", type=Path, default=Path("out"), help="output folder (default: out)")
    optimize.set_defaults(run=_optimize)
    pareto = commands.add_parser("pareto", help="sweep the time/fuel weights and write the trade-off curve")
    pareto.add_argument("--scenario", type=Path, required=True)
    pareto.add_argument("--out", type=Path, default=Path("out"))
    pareto.add_argument(
        "--time-weights",
        default="",
        help="comma-separated time weights: transport, per s against 1 per g of fuel; cycle, shares in (0, 1)",
    )
    pareto.set_defaults(run=_pareto)
    simulate = commands.add_parser("simulate", help="simulate the full- or reduced-order model on a command file")
    simulate.add_argument("--inputs", type=Path, required=True, help="command file (CSV, see docs/formats.md)")
    simulate.add_argument("--out", type=Path, default=Path("out"))
    simulate.add_argument("--machine", default="reference-midsize")
    simulate.add_argument("--model", choices=("full", "reduced"), default="full")
    simulate.add_argument("--converter", choices=("kotwicki", "k_factor"), default="kotwicki")
    simulate.set_defaults(run=_simulate)
    evaluate = commands.add_parser("evaluate", help="baseline against optimized transport (report Tables 1 and 3)")
    evaluate.add_argument("--scenario", type=Path, required=True, help="evaluation scenario JSON")
    evaluate.add_argument("--out", type=Path, default=Path("out"))
    evaluate.set_defaults(run=_evaluate)
    evaluate_cycle = commands.add_parser(
        "evaluate-cycle", help="baseline against the optimized six-stage cycle, both on the full-order model"
    )
    evaluate_cycle.add_argument("--scenario", type=Path, required=True, help="evaluation scenario JSON")
    evaluate_cycle.add_argument("--out", type=Path, default=Path("out"))
    evaluate_cycle.set_defaults(run=_evaluate_cycle)
    dig = commands.add_parser("dig", help="optimize the digging phase alone (report eq. 79-91)")
    dig.add_argument("--machine", default="reference-midsize")
    dig.add_argument("--material", default="gravel")
    dig.add_argument("--resistance", choices=("constant_15kN", "fee"), default="constant_15kN")
    dig.set_defaults(run=_dig)
    plan = commands.add_parser("plan", help="plan a shift for the fleet from a site file (goals, fleet, constraints)")
    plan.add_argument("--site", type=Path, required=True, help="site plan JSON file (see docs/formats.md)")
    plan.add_argument("--out", type=Path, default=Path("out"))
    plan.add_argument("--cache", type=Path, default=None, help="folder of solved cycles (default OUT/cycle_costs)")
    plan.add_argument("--workers", type=int, default=2, help="worker processes for the cycle solves (default 2)")
    plan.add_argument(
        "--solve-safety-s",
        type=_positive_seconds,
        default=None,
        help=f"wall-clock safety limit per optimizer call, s (default {SAFETY_WALL_TIME_S:g}); it decides no result",
    )
    plan.set_defaults(run=_plan)
    machines = commands.add_parser("machines", help="list the machine models")
    machines.set_defaults(run=_machines)
    compile_solvers = commands.add_parser(
        "compile-solvers", help="compile the shared NLP structures into the solver cache (run by scripts/setup.sh)"
    )
    compile_solvers.add_argument("--jobs", type=int, default=2, help="structures compiled at once (default 2)")
    compile_solvers.set_defaults(run=_compile_solvers)
    add_vehicle_parser(commands)
    if more_commands is not None:
        more_commands(commands)
    return parser


def main(argv: Sequence[str] | None = None, more_commands: CommandAdder | None = None) -> int:
    args = build_parser(more_commands).parse_args(argv)
    try:
        return int(args.run(args))
    except (ScenarioFileError, WorksiteInputError, ValueError) as exc:
        print(f"worksite: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except SimulationError as exc:
        print(f"worksite: simulation failed: {exc}", file=sys.stderr)
        return EXIT_SOLVE_FAILED
    except SolverTimeoutError as exc:  # the machine's load, not the input: the solver's failure
        print(f"worksite: the optimizer failed: {exc}", file=sys.stderr)
        return EXIT_SOLVE_FAILED


if __name__ == "__main__":
    sys.exit(main())
