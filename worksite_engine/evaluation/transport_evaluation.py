"""Baseline against optimized transport, on the full-order model and on the virtual testbed.

The report's Tables 1 and 3 compare, phase by phase, the baseline cycle and the
optimized one, each simulated and each run on the testbed. Here:

* baseline simulation: the rule-based baseline tracked on the full-order model
  (:mod:`worksite_engine.baseline.forward_simulation`);
* optimized simulation: each transport phase is optimized from the baseline's
  own start pose to its own end pose (transport with lifting: pile to dump
  point, raising the bucket to the dump height; after dumping: dump point back
  to the pile, lowering it), and the optimizer's trajectory is replayed on the
  full-order model from the baseline's machine state at that phase's start: its
  fuelling and braking become throttle and brake feed-forward (fuel over the
  full-load fuel at that engine speed; brake torque over the brakes' capacity),
  with the operator's loops correcting speed, steering and the bucket around
  them. The simplified model's own fuel figure is never used;
* testbed rows: the simulated engine operating points replayed on the virtual
  testbed (:mod:`worksite_engine.baseline.testbed_replay`). Where the testbed
  cannot follow an optimized phase (its tracking diverges, as for the loaded
  plan at time weight 100), that phase's testbed cells say so and the reason is
  kept; the simulated rows stand.

Digging is not optimized yet; its optimized cells say so.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from api_schemas.evaluation import EvaluationScenario, EvaluationScene
from api_schemas.scenario import EndPose, StartPose, TransportBounds, TransportScenario, Weights
from api_schemas.solution import TransportSolution
from worksite_engine import api
from worksite_engine.baseline.forward_simulation import BaselineOperator, BaselineRun, simulate_baseline
from worksite_engine.baseline.profiles import PHASE_NAMES, BaselineProfile, baseline_profiles
from worksite_engine.baseline.scene import BaselineScene
from worksite_engine.baseline.testbed_replay import TestbedReplay, replay_on_testbed
from worksite_engine.errors import WorksiteError
from worksite_engine.evaluation.plan_replay import plan_engine_speed, plan_pedals, state_at
from worksite_engine.optimal_control.scenario_bounds import bounds_around
from worksite_engine.testbed.errors import TrackingDivergedError
from worksite_engine.trajectory_files import table_csv
from worksite_engine.vehicle.machine_assembly import machine_model
from worksite_engine.vehicle.machine_simulation import simulate_machine
from worksite_engine.vehicle.params import MachineParams, load_machine

LOADED_PHASES = (PHASE_NAMES[1], PHASE_NAMES[2])  # transport with lifting: drive back, drive forward lifting
EMPTY_PHASES = (PHASE_NAMES[4], PHASE_NAMES[5])  # transport after dumping
DIG_PHASE = PHASE_NAMES[0]
COLUMNS = ("transport_with_lifting", "transport_after_dumping", "total_transport", "digging", "total")
NOT_OPTIMIZED = "not yet optimized"
# An optimized phase's testbed cell when the testbed could not follow it (the reason is in testbed_failure).
TESTBED_DIVERGED = "testbed diverged"


class EvaluationError(WorksiteError):
    """An optimized phase could not be solved or replayed; the message says which and why."""


@dataclass
class PhaseReplay:
    solution: TransportSolution
    run: BaselineRun  # the optimized trajectory tracked on the full-order model
    # The run replayed on the testbed; None when the testbed could not follow it (testbed_failure says why).
    testbed: TestbedReplay | None
    testbed_failure: str = ""

    @property
    def testbed_fuel_g(self) -> float | str:
        return self.testbed.fuel_g if self.testbed is not None else TESTBED_DIVERGED

    @property
    def fuel_g(self) -> float:
        return self.run.fuel_g

    @property
    def duration_s(self) -> float:
        return float(self.run.profile.time_s[-1])


@dataclass
class TransportEvaluation:
    baseline: BaselineRun
    baseline_testbed: TestbedReplay
    loaded: PhaseReplay
    empty: PhaseReplay

    def baseline_duration_s(self, which: str) -> float:
        start, end = _phase_window(self.baseline.profile, LOADED_PHASES if which == "loaded" else EMPTY_PHASES)
        return end - start

    def rows(self) -> list[tuple[str, list[float | str]]]:
        """The table: label, then one cell per column in COLUMNS (g of fuel, or % benefit)."""
        base = self.baseline.fuel_by_phase_g
        base_tb = self.baseline_testbed.fuel_by_phase_g

        def transport(by_phase: dict[str, float], phases: tuple[str, ...]) -> float:
            return sum(by_phase[name] for name in phases)

        def row(loaded: float | str, empty: float | str, dig: float | str) -> list[float | str]:
            if not (isinstance(loaded, float) and isinstance(empty, float)):
                return [loaded, empty, TESTBED_DIVERGED, dig, TESTBED_DIVERGED if isinstance(dig, float) else dig]
            total: float | str = loaded + empty + dig if isinstance(dig, float) else NOT_OPTIMIZED
            return [loaded, empty, loaded + empty, dig, total]

        baseline_sim = row(transport(base, LOADED_PHASES), transport(base, EMPTY_PHASES), base[DIG_PHASE])
        baseline_tb = row(transport(base_tb, LOADED_PHASES), transport(base_tb, EMPTY_PHASES), base_tb[DIG_PHASE])
        optimized_sim = row(self.loaded.fuel_g, self.empty.fuel_g, NOT_OPTIMIZED)
        optimized_tb = row(self.loaded.testbed_fuel_g, self.empty.testbed_fuel_g, NOT_OPTIMIZED)
        benefit: list[float | str] = []
        for b, o in zip(baseline_sim, optimized_sim, strict=True):
            benefit.append(100.0 * (1.0 - o / b) if isinstance(o, float) and isinstance(b, float) else NOT_OPTIMIZED)
        return [
            ("baseline simulation (g)", baseline_sim),
            ("baseline testbed (g)", baseline_tb),
            ("optimized simulation (g)", optimized_sim),
            ("optimized testbed (g)", optimized_tb),
            ("benefit, simulation (%)", benefit),
        ]


def _phase_window(profile: BaselineProfile, phases: tuple[str, ...]) -> tuple[float, float]:
    return profile.phase_window_s(phases[0])[0], profile.phase_window_s(phases[-1])[1]


def _pose(profile: BaselineProfile, t_s: float) -> tuple[float, float, float, float]:
    at = lambda values: float(np.interp(t_s, profile.time_s, values))  # noqa: E731
    return at(profile.x_m), at(profile.y_m), at(profile.heading_rad), at(profile.lift_cylinder_m)


def _scenario(
    machine: MachineParams, run: BaselineRun, phases: tuple[str, ...], lift: str, payload_kg: float, weights: Weights
) -> TransportScenario:
    profile = run.profile
    start_s, end_s = _phase_window(profile, phases)
    x0, y0, h0, l0 = _pose(profile, start_s)
    x1, y1, h1, l1 = _pose(profile, end_s)
    engine_speed = float(np.interp(start_s, run.trace.t_s, run.trace.states["engine_speed_rad_s"]))
    # Position bounds around the whole baseline scene (its poses, the pile and the dump), not just this phase's poses.
    xs, ys = (x0, x1, 0.0, profile.dump_x_m), (y0, y1, 0.0, profile.dump_y_m)
    x_bounds, y_bounds = bounds_around(list(zip(xs, ys, strict=True)))
    bounds = TransportBounds(x_m=x_bounds, y_m=y_bounds)
    low = machine.engine.min_operating_speed_rad_s
    return TransportScenario(
        kind="transport",
        name=f"{lift}-{phases[-1]}",
        machine=machine.model_id,
        payload_kg=payload_kg,
        lift=lift,  # type: ignore[arg-type]
        start=StartPose(x_m=x0, y_m=y0, heading_rad=h0, lift_cylinder_m=l0, engine_speed_rad_s=max(engine_speed, low)),
        end=EndPose(x_m=x1, y_m=y1, heading_rad=h1, lift_cylinder_m=l1),
        weights=weights,
        bounds=bounds,
    )


def _reference_from_solution(
    solution: TransportSolution, payload_kg: float, phases: tuple[str, ...]
) -> BaselineProfile:
    """The optimizer's trajectory as the tracking operator's reference (tilt held, payload constant)."""
    assert solution.trajectory is not None
    traj = {name: np.asarray(values) for name, values in solution.trajectory.items() if name != "stage"}
    stage = list(solution.trajectory["stage"])
    t = traj["t_s"]
    names = tuple(phases[0] if s == "reverse" else phases[1] for s in stage)
    switch = next(k for k, s in enumerate(stage) if s == "forward")
    bounds = ((phases[0], float(t[0]), float(t[switch])), (phases[1], float(t[switch]), float(t[-1])))
    zeros = np.zeros_like(t)
    return BaselineProfile(
        time_s=t,
        phase=names,
        phase_bounds_s=bounds,
        vehicle_speed_m_s=traj["speed_m_s"],
        vehicle_accel_m_s2=np.gradient(traj["speed_m_s"], t),
        articulation_rad=traj["steering_rad"],
        articulation_rate_rad_s=traj["steering_rate_rad_s"],
        lift_cylinder_speed_m_s=traj["lift_cylinder_speed_m_s"],
        lift_cylinder_m=traj["lift_cylinder_m"],
        tilt_cylinder_speed_m_s=zeros,
        tilt_cylinder_m=zeros,  # replaced by the start state's tilt below
        payload_kg=np.full_like(t, payload_kg),
        x_m=traj["x_m"],
        y_m=traj["y_m"],
        heading_rad=traj["heading_rad"],
        dump_lift_cylinder_m=math.nan,
        dump_x_m=math.nan,
        dump_y_m=math.nan,
    )


def _replay(
    machine: MachineParams,
    baseline: BaselineRun,
    phases: tuple[str, ...],
    lift: str,
    payload_kg: float,
    weights: Weights,
) -> PhaseReplay:
    scenario = _scenario(machine, baseline, phases, lift, payload_kg, weights)
    solution = api.optimize(scenario)
    if solution.status != "optimal":
        raise EvaluationError(f"the optimized {lift} transport ({' + '.join(phases)}) failed: {solution.message}")
    profile = _reference_from_solution(solution, payload_kg, phases)
    state = state_at(baseline.trace, _phase_window(baseline.profile, phases)[0])
    model = machine_model(machine, "full")
    start_state = np.array([state[name] for name in model.state_names])
    profile = replace(profile, tilt_cylinder_m=np.full_like(profile.time_s, state["tilt_cylinder_m"]))
    assert solution.trajectory is not None
    estimate = plan_engine_speed(solution.trajectory)
    operator = BaselineOperator(
        machine, profile, estimate, pedal_feed_forward=plan_pedals(machine, solution.trajectory)
    )
    trace = simulate_machine(model, operator, initial_state=start_state)  # type: ignore[arg-type]
    run = BaselineRun.from_trace(profile, estimate, trace)
    try:
        testbed = replay_on_testbed(machine, run, runs=5)
    except TrackingDivergedError as exc:
        # The simulated replay stands; only the testbed's rows go missing, with the reason.
        return PhaseReplay(solution=solution, run=run, testbed=None, testbed_failure=str(exc))
    return PhaseReplay(solution=solution, run=run, testbed=testbed)


def evaluate_transport(
    machine_id: str = "reference-midsize", scene: BaselineScene | None = None, weights: Weights | None = None
) -> TransportEvaluation:
    machine = load_machine(machine_id)
    scene = scene or BaselineScene()
    weights = weights or Weights()
    baseline = simulate_baseline(machine, baseline_profiles(machine, scene))
    baseline_testbed = replay_on_testbed(machine, baseline, runs=5)
    loaded = _replay(machine, baseline, LOADED_PHASES, "raise", scene.payload_kg, weights)
    empty = _replay(machine, baseline, EMPTY_PHASES, "lower", 0.0, weights)
    return TransportEvaluation(baseline, baseline_testbed, loaded, empty)


def baseline_scene(scene: EvaluationScene) -> BaselineScene:
    """The baseline's scene with an evaluation file's pile, truck, payload and dump height."""
    return replace(
        BaselineScene(),
        pile_x_m=scene.pile_x_m,
        pile_y_m=scene.pile_y_m,
        truck_x_m=scene.truck_x_m,
        truck_y_m=scene.truck_y_m,
        payload_kg=scene.payload_kg,
        dump_pin_height_m=scene.dump_pin_height_m,
    )


def evaluate_scenario(scenario: EvaluationScenario) -> TransportEvaluation:
    return evaluate_transport(scenario.machine, baseline_scene(scenario.scene), scenario.weights)


def evaluation_csv(evaluation: TransportEvaluation) -> str:
    return table_csv(["row", *COLUMNS], ([label, *cells] for label, cells in evaluation.rows()), number_format=".3f")
