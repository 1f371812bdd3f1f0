"""The engine's front door: scenarios in, solutions out, as api_schemas types.

The CLI and (later) the web service call only this module.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Mapping, Sequence
from concurrent.futures import Executor
from pathlib import Path
from typing import Any

import numpy as np

from api_schemas.cycle_scenario import CycleScenario, CycleWeights
from api_schemas.plan_document import PlanDocument
from api_schemas.plan_request import PlanOptions, PlanRequest, SiteFileRef, SitePlanFile
from api_schemas.scenario import Scenario, ScenarioFileError, Weights, load_scenario_file, parse_scenario
from api_schemas.site_resource import SiteCrsSpec
from api_schemas.solution import (
    GearTrialSummary,
    ParetoCurve,
    ParetoPoint,
    SolverStatistics,
    StageSummary,
    TransportSolution,
)
from worksite_engine.errors import ScenarioError, SolverTimeoutError, WorksiteInputError
from worksite_engine.optimal_control.cycle_checks import check_cycle_scenario
from worksite_engine.optimal_control.cycle_ladder import nearest_neighbour, solve_cycle
from worksite_engine.optimal_control.digging import DiggingResult, solve_digging
from worksite_engine.optimal_control.gears import gear_number, stage_gear_ratio
from worksite_engine.optimal_control.loading_cycle import build_cycle_problem
from worksite_engine.optimal_control.problem import StageValues
from worksite_engine.optimal_control.solution import CycleSolution
from worksite_engine.optimal_control.stage import Stage
from worksite_engine.optimal_control.transport import build_transport_problem, check_transport_scenario, solve_transport
from worksite_engine.scheduling.cycle_costs import CycleCost, CycleCostStore, StopCheck
from worksite_engine.scheduling.face_proposals import propose_site_faces
from worksite_engine.scheduling.instance import PlanInputError
from worksite_engine.scheduling.shift_plan import check_plan_size, plan_shift
from worksite_engine.scheduling.site_candidates import candidate_specs, prepare_site
from worksite_engine.site.cut_fill import (
    DEFAULT_CELL_SIZE_M,
    DEFAULT_TOLERANCE_M,
    CutFillGrid,
    compute_cut_fill,
    connected_regions,
    heatmap_document,
    volumes,
)
from worksite_engine.site.decoded_size import UNBOUNDED, DecodedSizeError, DecodedSizeLimits
from worksite_engine.site.earthwork_volumes import earthwork_balance
from worksite_engine.site.material_formats import parse_material_map
from worksite_engine.site.material_map import MaterialMap, check_material_extent, summarize_material
from worksite_engine.site.site_crs import UNREFERENCED_SITE, SiteCrs
from worksite_engine.site.terrain_extent import NamedPose, check_poses_on_terrain, extent_of_summary
from worksite_engine.site.terrain_formats import parse_terrain
from worksite_engine.site.terrain_surface import TerrainSummary, TerrainSurface, summarize
from worksite_engine.vehicle.commands import CommandTable
from worksite_engine.vehicle.driveline import CONVERTER_METHODS
from worksite_engine.vehicle.machine_assembly import machine_model
from worksite_engine.vehicle.machine_simulation import MachineTrace, simulate_machine
from worksite_engine.vehicle.params import MachineParams, available_machines, load_machine, require_known_machine

# Time weights (per second, against 1 per gram of fuel) swept by default for the trade-off curve.
DEFAULT_PARETO_TIME_WEIGHTS: tuple[float, ...] = (2.0, 5.0, 10.0, 20.0, 50.0, 100.0, 200.0, 500.0)
# Hears (fraction done 0..1, what is happening); returning True asks the engine to stop (cancellation).
ProgressListener = Callable[[float, str], bool]
# Share of a job's progress spent in IPOPT; the rest is building the problem and verifying the result.
SOLVE_PROGRESS_SHARE = 0.85

# Time shares (against 1 - share on fuel) swept by default for a whole cycle's trade-off curve.
DEFAULT_CYCLE_TIME_SHARES: tuple[float, ...] = (0.1, 0.2, 0.35, 0.5, 0.7, 0.9)
# Relative slack when judging monotonicity: differences below this are solver tolerance, not trade-off.
PARETO_MONOTONE_SLACK = 1e-4

__all__ = [
    "load_scenario",
    "parse_scenario",
    "validate_scenario",
    "machines",
    "solve",
    "optimize",
    "to_schema",
    "pareto",
    "simulate",
    "ScenarioFileError",
    "SolverTimeoutError",
    "DecodedSizeLimits",
    "DecodedSizeError",
]


def load_scenario(path: Path) -> Scenario:
    return load_scenario_file(path)


def validate_scenario(document: object, source: str = "scenario") -> Scenario:
    """A scenario document checked as far as it can be without solving: shape, values, machine, payload.

    Raises :class:`ScenarioError` (a :class:`WorksiteInputError`) with one line per bad field.
    """
    try:
        scenario = parse_scenario(document, source=source)
    except ScenarioFileError as exc:
        raise ScenarioError(str(exc)) from exc
    require_known_machine(scenario.machine, field="machine")
    if isinstance(scenario, CycleScenario):
        check_cycle_scenario(scenario)
    else:
        check_transport_scenario(scenario)
    return scenario


def machines() -> list[MachineParams]:
    """Every bundled machine model, by id."""
    return [load_machine(model_id) for model_id in available_machines()]


def site_crs(spec: SiteCrsSpec | Mapping[str, Any] | None) -> SiteCrs:
    """A site's CRS from its wire form (None: an unreferenced local grid), checked against PROJ's EPSG database.

    Raises a :class:`~worksite_engine.site.errors.CrsError` with a sentence for an unknown code, a
    geographic or Pseudo-Mercator CRS, or a unit the planner does not read.
    """
    if spec is None:
        return UNREFERENCED_SITE
    checked = spec if isinstance(spec, SiteCrsSpec) else SiteCrsSpec.model_validate(spec)
    return SiteCrs(
        epsg=checked.epsg,
        origin_easting_m=checked.origin_easting_m,
        origin_northing_m=checked.origin_northing_m,
        rotation_deg=checked.rotation_deg,
    )


def scenario_poses(scenario: Scenario) -> list[NamedPose]:
    """The poses a scenario puts on the site: a cycle's pile toe and dump pose, a transport's start and end."""
    if isinstance(scenario, CycleScenario):
        return [
            NamedPose("the pile's toe", "pile", scenario.pile.x_m, scenario.pile.y_m),
            NamedPose("the dump pose", "dump", scenario.dump.x_m, scenario.dump.y_m),
        ]
    return [
        NamedPose("the start pose", "start", scenario.start.x_m, scenario.start.y_m),
        NamedPose("the end pose", "end", scenario.end.x_m, scenario.end.y_m),
    ]


def check_scenario_on_terrain(scenario: Scenario, terrain_summary: Mapping[str, Any] | None) -> None:
    """Refuse (:class:`~worksite_engine.site.terrain_extent.OffTerrainError`) a scenario whose poses lie off
    the terrain its stored upload summary describes; a site with no terrain (None) takes any pose."""
    if terrain_summary is not None:
        check_poses_on_terrain(scenario_poses(scenario), extent_of_summary(terrain_summary))


def summarize_terrain_upload(
    filename: str,
    data: bytes,
    *,
    surface_name: str | None = None,
    cell_size_m: float | None = None,
    nodata: float | None = None,
    linear_unit: str | None = None,
    datum_m: float | None = None,
    crs: str | None = None,
    site_crs: SiteCrs = UNREFERENCED_SITE,
    limits: DecodedSizeLimits = UNBOUNDED,
) -> dict[str, Any]:
    """Parse an uploaded terrain file, transform it into the site's CRS and describe it.

    The summary gives the extent, areas, elevations and volume above a datum, ``crs`` (the CRS it was
    transformed from; None for site coordinates) and ``site_crs`` (what the site's x and y are).
    Raises a :class:`~worksite_engine.site.errors.TerrainFileError` naming the line or field at fault,
    or a :class:`~worksite_engine.site.errors.CrsError` for a CRS that is unknown or cannot be placed,
    or a :class:`DecodedSizeError` for a file that decodes to more cells, points or faces than ``limits``.
    """
    surface = parse_terrain(
        filename,
        data,
        surface_name=surface_name,
        cell_size_m=cell_size_m,
        nodata=nodata,
        linear_unit=linear_unit,
        crs=crs,
        site_crs=site_crs,
        limits=limits,
    )
    summary: dict[str, Any] = summarize(surface, datum_m).as_dict()
    summary.update(
        source_format=surface.source_format,
        source_linear_unit=surface.source_linear_unit,
        surface_name=surface.surface_name,
        crs=surface.crs,
        site_crs=site_crs.describe(),
        notes=list(surface.notes),
    )
    return summary


def parse_stored_terrain(filename: str, data: bytes, options: dict[str, Any]) -> TerrainSurface:
    """A terrain or design surface from a stored upload and the options it was uploaded with."""
    return parse_terrain(filename, data, **options)


def parse_stored_material_map(filename: str, data: bytes, options: dict[str, Any]) -> MaterialMap:
    """A material map from a stored upload and the options it was uploaded with."""
    return parse_material_map(filename, data, **options)


def summarize_design_upload(
    filename: str,
    data: bytes,
    options: dict[str, Any],
    terrain: TerrainSurface,
    limits: DecodedSizeLimits = UNBOUNDED,
) -> dict[str, Any]:
    """Parse a design surface, compare it with the site's terrain, and describe both it and the cut/fill.

    A design that does not overlap the terrain is refused with both extents (DesignSurfaceError); one
    that decodes to more than ``limits`` with a :class:`DecodedSizeError`.
    """
    design = parse_terrain(filename, data, **options, limits=limits)
    cut_fill = compute_cut_fill(terrain, design)
    summary: dict[str, Any] = summarize(design).as_dict()
    summary.update(
        source_format=design.source_format,
        source_linear_unit=design.source_linear_unit,
        surface_name=design.surface_name,
        crs=design.crs,
        notes=list(design.notes) + cut_fill.notes(),
        cut_fill=volumes(cut_fill).as_dict(),
        regions=[r.as_dict() for r in connected_regions(cut_fill)],
    )
    return summary


def cut_fill_report(
    terrain: TerrainSurface,
    design: TerrainSurface,
    materials: MaterialMap | None,
    *,
    cell_size_m: float = DEFAULT_CELL_SIZE_M,
    tolerance_m: float = DEFAULT_TOLERANCE_M,
) -> tuple[CutFillGrid, dict[str, Any]]:
    """The cut/fill grid and its document: volumes, the balance by soil class, regions, and the heatmap."""
    cut_fill = compute_cut_fill(terrain, design, cell_size_m=cell_size_m, tolerance_m=tolerance_m)
    document = {
        "volumes": volumes(cut_fill).as_dict(),
        "notes": cut_fill.notes(),
        "balance": earthwork_balance(cut_fill, materials).as_dict(),
        "regions": [r.as_dict() for r in connected_regions(cut_fill)],
        "heatmap": heatmap_document(cut_fill),
    }
    return cut_fill, document


def summarize_material_upload(
    filename: str,
    data: bytes,
    *,
    cell_size_m: float | None = None,
    origin_x_m: float | None = None,
    origin_y_m: float | None = None,
    class_property: str | None = None,
    class_mapping: dict[str, str | None] | None = None,
    terrain_summary: dict[str, Any] | None = None,
    crs: str | None = None,
    site_crs: SiteCrs = UNREFERENCED_SITE,
    limits: DecodedSizeLimits = UNBOUNDED,
) -> dict[str, Any]:
    """Parse an uploaded material (soil-class) map and give each class's area and share.

    With the site's terrain summary given, the map must cover the terrain's extent (else
    :class:`~worksite_engine.site.errors.ExtentMismatchError`) and only the part inside it counts.
    A grid of more cells than ``limits`` allow is refused with a :class:`DecodedSizeError`.
    """
    material = parse_material_map(
        filename,
        data,
        cell_size_m=cell_size_m,
        x0_m=origin_x_m,
        y0_m=origin_y_m,
        class_property=class_property,
        class_mapping=class_mapping,
        crs=crs,
        site_crs=site_crs,
        limits=limits,
    )
    terrain = None
    if terrain_summary is not None:
        terrain = TerrainSummary(**{f.name: terrain_summary[f.name] for f in dataclasses.fields(TerrainSummary)})
        check_material_extent(material, terrain)
    summary: dict[str, Any] = summarize_material(material, terrain).as_dict()
    summary.update(
        kind=material.kind,
        source_format=material.source_format,
        crs=material.crs,
        site_crs=site_crs.describe(),
        notes=list(material.notes),
        class_shares={name: share for name, share in summary["share_by_class"].items() if share > 0.0},
    )
    return summary


def solve(
    scenario: Scenario,
    warm_start: CycleSolution | None = None,
    progress: ProgressListener | None = None,
    neighbour: tuple[CycleScenario, CycleSolution] | None = None,
) -> CycleSolution:
    """Solve a scenario, optionally warm-started from a previous solution of a similar scenario, or (a
    cycle) seeded from a solved ``neighbour`` (another face or dump of the site: the ladder's primal start
    and its continuation; see :mod:`worksite_engine.optimal_control.cycle_ladder`).

    ``progress`` hears real milestones: building, each IPOPT iteration (as a share of the iteration
    limit, which is an upper bound, so the fraction never runs backwards) and verification.
    """
    solver = _solver_for(scenario, neighbour)
    if progress is None:
        return solver(scenario, warm_start, None)
    limit = scenario.solver.max_iterations
    progress(0.0, "building the optimization problem")

    def on_iteration(iteration: int) -> bool:
        share = 0.05 + SOLVE_PROGRESS_SHARE * min(iteration / limit, 1.0)
        # A gear search or a restart runs several solves; ``iteration`` counts across them.
        return progress(share, f"IPOPT iteration {iteration} (limit {limit} per solve)")

    solution = solver(scenario, warm_start, on_iteration)
    progress(1.0, solution.message)
    return solution


def to_schema(scenario: Scenario, solution: CycleSolution) -> TransportSolution:
    """Judge a solution and put it on the wire. Unconverged or unverified solves carry no trajectory."""
    status, message = solution.status, solution.message
    verification = solution.verification
    if solution.ok and verification is not None and not verification.passed:
        status = "failed"
        message = (
            f"the optimizer converged, but replaying its controls through an independent integrator ended "
            f"{verification.final_position_error_m:.2f} m away with {100 * verification.fuel_error_fraction:.1f} % "
            f"fuel error (tolerances {verification.position_tolerance_m} m, "
            f"{100 * verification.fuel_tolerance_fraction:g} %); refine the mesh (mesh.intervals_per_stage)"
        )
    good = status == "optimal"
    machine = load_machine(scenario.machine)
    trajectory = None
    if good:
        columns = solution.trajectory()
        trajectory = {
            name: values.tolist() if name == "stage" else np.asarray(values, dtype=float).tolist()
            for name, values in columns.items()
        }
    raw = solution.raw
    return TransportSolution(
        status="optimal" if good else "failed",
        message=message,
        scenario=scenario.name,
        machine=scenario.machine,
        cost=raw.cost if good else None,
        cycle_time_s=solution.cycle_time_s if good else None,
        fuel_g=solution.fuel_g if good else None,
        solve_time_s=solution.solve_time_s,
        iterations=raw.iterations,
        stages=[
            _stage_summary(machine, stage, values) for stage, values in zip(solution.stages, raw.stages, strict=True)
        ]
        if good
        else [],
        trajectory=trajectory,
        verification=verification,
        solver=SolverStatistics(
            solver="ipopt (CasADi), Radau collocation",
            return_status=raw.return_status,
            iterations=raw.iterations,
            construction_time_s=solution.construction_time_s,
            ipopt_time_s=raw.solve_time_s,
        ),
        gear_search=[
            GearTrialSummary(gears=list(t.gears), status=t.status, cost=t.cost, kept=t.kept)
            for t in solution.gear_trials
        ],
    )


def _stage_summary(machine: MachineParams, stage: Stage, values: StageValues) -> StageSummary:
    ratio = stage_gear_ratio(stage, values.parameters)
    return StageSummary(
        name=stage.name,
        duration_s=values.duration_s,
        fuel_g=values.fuel_g,
        gear=gear_number(machine, stage, ratio),
        gear_ratio=ratio,
    )


def dig(machine_id: str, material_id: str, resistance: str) -> DiggingResult:
    """The digging phase alone (report eq. 79-91): minimum fuel, 1 m^2 cut, tip ending on the pile, T <= 3 s."""
    return solve_digging(machine_id, material_id, resistance)


def _solver_for(
    scenario: Scenario, neighbour: tuple[CycleScenario, CycleSolution] | None = None
) -> Callable[..., CycleSolution]:
    if isinstance(scenario, CycleScenario):
        return lambda s, warm, listener: solve_cycle(s, warm_start=warm, on_iteration=listener, neighbour=neighbour)
    return lambda s, warm, listener: solve_transport(s, warm_start=warm, on_iteration=listener)


def _stopping_listener(should_stop: StopCheck) -> ProgressListener:
    """A progress listener that hears nothing but asks, at each IPOPT iteration, whether to stop."""

    def listener(_fraction: float, _message: str) -> bool:
        return should_stop()

    return listener


def solve_cost_group(
    group: list[tuple[str, dict[str, Any]]], should_stop: StopCheck | None = None
) -> list[dict[str, Any]]:
    """Solve candidate cycles of one NLP structure in order, each seeded from the nearest one solved before it
    (:func:`~worksite_engine.optimal_control.cycle_ladder.nearest_neighbour`: the same face with another
    dump, the same dump with another face), so the order alone, never which process runs it, decides.

    Runs in a worker process for :func:`worksite_engine.scheduling.cycle_costs.solve_cycle_costs`; a
    candidate the optimizer refuses or fails is reported with its reason, and priced by nothing; one the
    wall-clock safety net stopped (after the ladder's retry) is reported ``transient``, never to be stored.
    ``should_stop`` is asked before each solve and at each IPOPT iteration: once it says stop, the
    solves finished so far are returned, and the one it cut short is not (its figures mean nothing).
    """
    solved: list[tuple[CycleScenario, CycleSolution]] = []
    out: list[dict[str, Any]] = []
    listener = None if should_stop is None else _stopping_listener(should_stop)
    for key, document in group:
        if should_stop is not None and should_stop():
            break
        scenario = CycleScenario.model_validate(document)
        try:
            solution = solve(scenario, progress=listener, neighbour=nearest_neighbour(scenario, solved))
        except WorksiteInputError as exc:
            out.append(CycleCost(key, "failed", str(exc), None, None, 0.0, None).as_dict())
            continue
        if should_stop is not None and should_stop():
            break
        wire = to_schema(scenario, solution)
        ok = wire.status == "optimal"
        if ok:
            solved.append((scenario, solution))
        cost = CycleCost(
            key=key,
            status=wire.status,
            message=wire.message,
            cycle_time_s=wire.cycle_time_s,
            fuel_g=wire.fuel_g,
            solve_time_s=wire.solve_time_s,
            solution=wire.model_dump(mode="json") if ok else None,
            transient=solution.stopped,
        )
        out.append(cost.as_dict())
    return out


def read_site_surfaces(site: SitePlanFile, folder: Path) -> tuple[TerrainSurface, TerrainSurface, MaterialMap | None]:
    """The terrain, design and material map a site plan file names (paths relative to ``folder``)."""

    def read(ref: SiteFileRef) -> tuple[str, bytes]:
        path = folder / ref.path
        try:
            return path.name, path.read_bytes()
        except OSError as exc:
            raise PlanInputError(f"cannot read {path}: {exc.strerror}") from exc

    def surface(ref: SiteFileRef) -> TerrainSurface:
        return parse_terrain(
            *read(ref), surface_name=ref.surface_name, cell_size_m=ref.cell_size_m, linear_unit=ref.linear_unit
        )

    materials = None
    if site.materials is not None:
        materials = parse_material_map(*read(site.materials), cell_size_m=site.materials.cell_size_m)
    return surface(site.terrain), surface(site.design), materials


def check_plan_request(
    request: PlanRequest, terrain: TerrainSurface, design: TerrainSurface, materials: MaterialMap | None
) -> None:
    """Refuse, with a sentence, a request its site cannot carry (machines, regions, goals, faces), or one
    larger than a plan job may run (cycle solves, allocation variables)."""
    check_plan_size(request, candidate_specs(request, prepare_site(request, terrain, design, materials)))


def plan(
    request: PlanRequest,
    terrain: TerrainSurface,
    design: TerrainSurface,
    materials: MaterialMap | None,
    store: CycleCostStore,
    *,
    executor: Executor | None = None,
    progress: ProgressListener | None = None,
    solve_safety_s: float | None = None,
) -> PlanDocument:
    """A shift plan for the fleet (report sec. 2.1.3): every cycle priced by a verified optimizer solve.

    Raises :class:`SolverTimeoutError` when the wall-clock safety net (``solve_safety_s`` per IPOPT call,
    else the solver's default) stopped a candidate's solve: the solver's failure, not the input's.
    """
    return plan_shift(
        request,
        terrain,
        design,
        materials,
        store,
        solve_cost_group,
        executor=executor,
        progress=progress,
        solve_safety_s=solve_safety_s,
    )


def build_problem(scenario: Scenario) -> None:
    """Build, and keep in this process, the NLP that solving ``scenario`` will use (a warm worker's warm-up)."""
    if isinstance(scenario, CycleScenario):
        build_cycle_problem(scenario)
    else:
        build_transport_problem(scenario)


def optimize(scenario: Scenario, progress: ProgressListener | None = None) -> TransportSolution:
    return to_schema(scenario, solve(scenario, progress=progress))


def _monotone(points: Sequence[ParetoPoint]) -> bool:
    """Less time must cost more fuel: along rising time weight, time falls and fuel rises."""
    solved = [p for p in points if p.status == "optimal"]
    if len(solved) != len(points):
        return False
    ordered = sorted(solved, key=lambda p: p.weight_time / p.weight_fuel)
    for a, b in zip(ordered, ordered[1:], strict=False):
        assert (
            a.cycle_time_s is not None and b.cycle_time_s is not None and a.fuel_g is not None and b.fuel_g is not None
        )
        if b.cycle_time_s > a.cycle_time_s * (1 + PARETO_MONOTONE_SLACK) or b.fuel_g < a.fuel_g * (
            1 - PARETO_MONOTONE_SLACK
        ):
            return False
    return True


def pareto(scenario: Scenario, time_weights: Sequence[float] | None = None) -> ParetoCurve:
    """Sweep the time weight; each solve warm-starts from the previous one.

    Transport: time weights per second against a fuel weight of 1 per gram. Cycles (eq. 118):
    time shares w against a fuel share 1 - w, both normalized by the human cycle.
    """
    cycle = isinstance(scenario, CycleScenario)
    if time_weights is None:
        time_weights = DEFAULT_CYCLE_TIME_SHARES if cycle else DEFAULT_PARETO_TIME_WEIGHTS
    if cycle and not all(0.0 < w < 1.0 for w in time_weights):
        raise WorksiteInputError("a cycle's time weights are shares of the cost: each must lie between 0 and 1")
    points: list[ParetoPoint] = []
    previous: CycleSolution | None = None
    for weight_time in sorted(time_weights):
        weight_fuel = 1.0 - weight_time if cycle else 1.0
        weights = CycleWeights(time=weight_time, fuel=weight_fuel) if cycle else Weights(time=weight_time, fuel=1.0)
        variant = scenario.model_copy(update={"weights": weights})
        solution = solve(variant, warm_start=previous)
        result = to_schema(variant, solution)
        points.append(
            ParetoPoint(
                weight_time=weight_time,
                weight_fuel=weight_fuel,
                status=result.status,
                cycle_time_s=result.cycle_time_s,
                fuel_g=result.fuel_g,
                message=result.message,
            )
        )
        previous = solution if result.status == "optimal" else None
    return ParetoCurve(scenario=scenario.name, machine=scenario.machine, points=points, monotone=_monotone(points))


def simulate(machine_id: str, commands: CommandTable, order: str = "full", converter: str = "kotwicki") -> MachineTrace:
    """Simulate a machine model (``full`` or ``reduced`` order) under an operator command table."""
    if order not in ("full", "reduced"):
        raise WorksiteInputError(f"model order {order!r} is not known; choose full or reduced")
    if converter not in CONVERTER_METHODS:
        raise WorksiteInputError(
            f"converter method {converter!r} is not known; choose {' or '.join(CONVERTER_METHODS)}"
        )
    machine = load_machine(machine_id)
    return simulate_machine(machine_model(machine, order, converter), commands)  # type: ignore[arg-type]


def vehicle_plan_payload(
    trajectory: Mapping[str, Sequence[float] | Sequence[str]],
    gateway_address: int,
    vehicle_address: int,
    rate_hz: int,
    origin_m: tuple[int, int] = (0, 0),
) -> bytes:
    """A trajectory as the CAN bridge sends it to a vehicle: setpoints at ``rate_hz``, quantized by the DBC.

    Positions go out as metres from ``origin_m`` (the plan's site origin, whole metres, which the manifest
    states). Raises :class:`~worksite_engine.bridge.errors.SignalRangeError` (an input error) with a
    sentence naming the trajectory's field, its value and the range when a value does not fit.
    """
    from worksite_engine.bridge.setpoints import encode_payload, resample
    from worksite_engine.bridge.site_origin import SiteOrigin, check_plan_fits

    origin = SiteOrigin(*origin_m)
    setpoints = resample(trajectory, rate_hz)
    check_plan_fits(setpoints, origin, rate_hz)
    return encode_payload([origin.relative(sp) for sp in setpoints], rate_hz, gateway_address, vehicle_address)


def plan_site_origin(terrain_min_x_m: float | None, terrain_min_y_m: float | None) -> tuple[int, int]:
    """The site origin a site's plans go to its vehicles from: its terrain's south-west corner, floored, or (0, 0)."""
    from worksite_engine.bridge.site_origin import SiteOrigin

    if terrain_min_x_m is None or terrain_min_y_m is None:
        return (0, 0)
    return SiteOrigin.of_corner(terrain_min_x_m, terrain_min_y_m).as_tuple


def propose_faces(
    terrain: TerrainSurface,
    design: TerrainSurface,
    options: PlanOptions | None = None,
    toward: tuple[float, float] | None = None,
) -> list[dict[str, Any]]:
    """The faces a plan with no faces would propose, one per cut region (the plan form's starting faces)."""
    proposals = propose_site_faces(terrain, design, options or PlanOptions(), toward)
    return [dataclasses.asdict(proposal) for proposal in proposals]
