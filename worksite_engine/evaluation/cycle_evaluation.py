"""The whole optimized cycle against the baseline, both on the full-order model, both meeting the pile.

One scene serves both (:func:`cycle_scenario`): the baseline's (report sec. 4.2.2), with the
cycle's pile toe one bucket reach ahead of the baseline's dig start and the cycle's dump pose at
the baseline's dump point, 3 m short of the truck. Both replays meet the same pile through
:mod:`worksite_engine.vehicle.pile_contact`, which computes its resistance and the payload dug
from the machine's own state.

* Baseline: the human-like cycle whose dig follows the pile's surface
  (:mod:`worksite_engine.baseline.pile_dig`), tracked by the rule-based operator.
* Optimized: the six-stage cycle solved for the scene, replayed from the baseline's machine state
  after its dump (the cycle starts at the dump pose), with the optimizer's fuelling and braking as
  pedal feed-forward as in :mod:`.transport_evaluation`. Stages map to the baseline's phases
  (transport reverse 1 -> drive back empty, forward 1 -> drive forward to the pile, both bucket
  loadings -> bucket loading, reverse 2 -> drive back loaded, forward 2 -> drive forward lifting).

The digging model's three tip freedoms (distance into the pile, height, pitch) meet the machine's
three in the digging plane (travel, lift, tilt): the tip's height and pitch give the two cylinder
extensions (:func:`~worksite_engine.vehicle.bucket_pose.cylinders_for_tip`; a pitch beyond the
rack-back stop is held at the stop), and the tip's distance into the pile less the linkage's reach
at that pose gives where the machine must be. The cycle model's digging stages follow the linkage
too (decision #76), so that place is the plan's own travel, to within the reach fit's millimetres.

Tilt in transport, which the cycle model does not carry: after dumping it returns linearly to level
over both empty stages; after the dig it holds where the dig left it. The plan's braking is not
fed forward while digging: it held a machine that digs standing. The dig leaves the machine
further into the pile than the plan's; the reference position after it carries that offset,
fading to none at the dump, and the operator makes it up driving forward to the truck, where it
watches its position (``end_miss_m`` says how close each run ends). Lift: the dig starts with the
bucket on the ground (the plan carries it 9 cm up; the replay lowers those in the last second of
the approach), and transport with lifting starts from where the dig left the lift, the difference
to the plan fading out over the reverse stage.

The dump is not part of the optimized cycle (both start or end there with the bucket up); the
comparison covers the five other phases.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from api_schemas.cycle_scenario import CycleScenario, CycleWeights, DumpPose, PileSpec
from api_schemas.evaluation import EvaluationScenario
from api_schemas.solution import TransportSolution
from worksite_engine import api
from worksite_engine.baseline.forward_simulation import (
    APPROACH_POSITION_GAIN_PER_S,
    BaselineOperator,
    BaselineRun,
    simulate_baseline,
)
from worksite_engine.baseline.profiles import PHASE_NAMES, BaselineProfile, baseline_profiles, dump_lift_cylinder_m
from worksite_engine.baseline.scene import BaselineScene
from worksite_engine.errors import WorksiteError
from worksite_engine.evaluation.plan_replay import plan_engine_speed, plan_pedals, state_at
from worksite_engine.evaluation.transport_evaluation import baseline_scene
from worksite_engine.optimal_control.cycle_scene import pile_setting
from worksite_engine.optimal_control.cycle_stages import CARRY_LIFT_CYLINDER_M, STAGE_NAMES
from worksite_engine.trajectory_files import table_csv
from worksite_engine.vehicle.bucket_pose import cylinders_for_tip, level_tilt_cylinder_m, tip_ahead_m
from worksite_engine.vehicle.machine_assembly import machine_model
from worksite_engine.vehicle.machine_simulation import simulate_machine
from worksite_engine.vehicle.params import MachineParams, load_machine
from worksite_engine.vehicle.pile_contact import PileContact, PileContactOperator, PilePlacement

# The baseline phase each cycle stage replays as (the operator picks its gear by phase).
STAGE_PHASES = dict(
    zip(
        STAGE_NAMES,
        (PHASE_NAMES[4], PHASE_NAMES[5], PHASE_NAMES[0], PHASE_NAMES[0], PHASE_NAMES[1], PHASE_NAMES[2]),
        strict=True,
    )
)
COMPARED_PHASES = tuple(name for name in PHASE_NAMES if name != PHASE_NAMES[3])
# The plan's stages that make up each compared phase (the cycle starts at the dump: see STAGE_NAMES).
PHASE_STAGES = {
    "bucket_loading": ("bucket_loading_1", "bucket_loading_2"),
    "drive_back_loaded": ("transport_reverse_2",),
    "drive_forward_lifting": ("transport_forward_2",),
    "drive_back_empty": ("transport_reverse_1",),
    "drive_forward_to_pile": ("transport_forward_1",),
}
# The replay lowers the plan's carry height to the ground over this last part of the approach.
SET_DOWN_S = 1.0


class CycleEvaluationError(WorksiteError):
    """The optimized cycle could not be solved or replayed; the message says why."""


@dataclass
class CycleEvaluation:
    scenario: CycleScenario
    baseline: BaselineRun
    baseline_payload_kg: float
    solution: TransportSolution
    optimized: BaselineRun
    optimized_payload_kg: float

    def baseline_fuel_g(self) -> float:
        return sum(self.baseline.fuel_by_phase_g[name] for name in COMPARED_PHASES)

    def baseline_time_s(self) -> float:
        return sum(end - start for name, start, end in self.baseline.profile.phase_bounds_s if name in COMPARED_PHASES)

    @property
    def optimized_fuel_g(self) -> float:
        return self.optimized.fuel_g

    @property
    def optimized_time_s(self) -> float:
        return float(self.optimized.profile.time_s[-1])

    @property
    def end_miss_m(self) -> tuple[float, float]:
        """How far (baseline, optimized) end from where their references end, m."""

        def miss(run: BaselineRun) -> float:
            states, profile = run.trace.states, run.profile
            return math.hypot(states["x_m"][-1] - profile.x_m[-1], states["y_m"][-1] - profile.y_m[-1])

        return miss(self.baseline), miss(self.optimized)

    @property
    def saving_percent(self) -> float:
        return 100.0 * (1.0 - self.optimized_fuel_g / self.baseline_fuel_g())

    def plan_by_phase_g(self) -> dict[str, float]:
        """What the optimizer's own control model predicts for each compared phase, and in total (g)."""
        stage_fuel = {stage.name: stage.fuel_g for stage in self.solution.stages}
        plan = {phase: sum(stage_fuel[name] for name in stages) for phase, stages in PHASE_STAGES.items()}
        return {**plan, "total": sum(plan.values())}

    def rows(self) -> list[tuple[str, float, float]]:
        """Per compared phase and in total: (label, baseline g, optimized g)."""
        rows = [
            (name, self.baseline.fuel_by_phase_g[name], self.optimized.fuel_by_phase_g.get(name, 0.0))
            for name in COMPARED_PHASES
        ]
        return [*rows, ("total", self.baseline_fuel_g(), self.optimized_fuel_g)]


def cycle_scenario(machine: MachineParams, scene: BaselineScene, weights: CycleWeights | None = None) -> CycleScenario:
    """The cycle the optimizer solves for the baseline's scene: the report's parabola of moist gravel
    (the cycle scenarios' defaults), its toe one reach ahead of the dig start, dumping at the dump point."""
    reach = machine.geometry.bucket_reach_m
    return CycleScenario(
        kind="cycle",
        name="evaluation-cycle",
        machine=machine.model_id,
        payload_kg=scene.payload_kg,
        pile=PileSpec(
            x_m=scene.pile_x_m + reach * math.cos(scene.pile_heading_rad),
            y_m=scene.pile_y_m + reach * math.sin(scene.pile_heading_rad),
            heading_rad=scene.pile_heading_rad,
        ),
        dump=DumpPose(
            x_m=scene.dump_x_m,
            y_m=scene.dump_y_m,
            heading_rad=scene.dump_heading_rad,
            lift_cylinder_m=dump_lift_cylinder_m(machine, scene.dump_pin_height_m),
        ),
        weights=weights or CycleWeights(),
    )


def pile_placement(scenario: CycleScenario, machine: MachineParams) -> PilePlacement:
    setting = pile_setting(scenario, machine)
    return PilePlacement(
        setting.profile,
        setting.resistance,
        setting.bulk_density_kg_m3,
        scenario.pile.x_m,
        scenario.pile.y_m,
        scenario.pile.heading_rad,
    )


def _ramp(t: np.ndarray, start_s: float, end_s: float) -> np.ndarray:
    return np.clip((t - start_s) / max(end_s - start_s, 1e-9), 0.0, 1.0)


def _plan_samples(solution: TransportSolution) -> tuple[dict[str, np.ndarray], np.ndarray]:
    """The plan's trajectory columns and stage names. A stage's last node is the next stage's first
    sample, so each stage runs from its first sample to the next stage's first."""
    assert solution.trajectory is not None
    columns = {name: np.asarray(values, dtype=float) for name, values in solution.trajectory.items() if name != "stage"}
    return columns, np.asarray(solution.trajectory["stage"])


def _reference(
    machine: MachineParams, scenario: CycleScenario, solution: TransportSolution, start_tilt_m: float
) -> BaselineProfile:
    """The optimized cycle as the tracking operator's reference (see the module docstring)."""
    traj, stage = _plan_samples(solution)
    t = traj["t_s"]
    starts = [float(t[stage == name][0]) for name in STAGE_NAMES]
    bounds_by_stage = dict(zip(STAGE_NAMES, zip(starts, [*starts[1:], float(t[-1])], strict=True), strict=True))
    first = lambda name: bounds_by_stage[name][0]  # noqa: E731
    last = lambda name: bounds_by_stage[name][1]  # noqa: E731
    # The dig's own nodes, its end (the first sample of reverse 2) included.
    digging = (t >= first(STAGE_NAMES[2])) & (t <= last(STAGE_NAMES[3]))

    speed = traj["speed_m_s"].copy()
    x, y, heading = traj["x_m"].copy(), traj["y_m"].copy(), traj["heading_rad"].copy()
    level = level_tilt_cylinder_m(machine)
    lift = traj["lift_cylinder_m"] - CARRY_LIFT_CYLINDER_M * _ramp(
        t, last(STAGE_NAMES[1]) - SET_DOWN_S, last(STAGE_NAMES[1])
    )
    lift = np.where(t > last(STAGE_NAMES[1]), traj["lift_cylinder_m"], lift)
    tilt = start_tilt_m + (level - start_tilt_m) * _ramp(t, first(STAGE_NAMES[0]), last(STAGE_NAMES[1]))

    # Digging: the tip's height and pitch give the cylinders, its distance into the pile the machine's place.
    reach = machine.geometry.bucket_reach_m
    direction = (math.cos(scenario.pile.heading_rad), math.sin(scenario.pile.heading_rad))
    approach = (scenario.pile.x_m - reach * direction[0], scenario.pile.y_m - reach * direction[1])
    guess = (0.0, level)
    advance = np.zeros_like(t)
    for k in np.flatnonzero(digging):
        guess = cylinders_for_tip(machine, traj["tip_z_m"][k], traj["bucket_angle_rad"][k], guess)
        lift[k], tilt[k] = guess
        advance[k] = traj["tip_x_m"][k] - (tip_ahead_m(machine, *guess) - reach)
    dig_index = np.flatnonzero(digging)
    dig_t = t[dig_index]
    speed[dig_index] = np.gradient(advance[dig_index], dig_t)
    x[dig_index] = approach[0] + advance[dig_index] * direction[0]
    y[dig_index] = approach[1] + advance[dig_index] * direction[1]

    # Transport with lifting: from where the dig left the cylinders, the lift's offset fading over reverse 2.
    after = t > dig_t[-1]
    offset = lift[dig_index[-1]] - traj["lift_cylinder_m"][dig_index[-1]]
    fade = 1.0 - _ramp(t, dig_t[-1], last(STAGE_NAMES[4]))
    lift = np.where(after, traj["lift_cylinder_m"] + offset * fade, lift)
    tilt = np.where(after, tilt[dig_index[-1]], tilt)
    # The machine ends the dig further into the pile than the plan (which digs standing); the way to
    # the dump makes that up, the reference position's offset fading to none at the dump.
    end = dig_index[-1]
    to_dump = 1.0 - _ramp(t, dig_t[-1], float(t[-1]))
    x = np.where(after, x + (x[end] - traj["x_m"][end]) * to_dump, x)
    y = np.where(after, y + (y[end] - traj["y_m"][end]) * to_dump, y)

    payload = scenario.payload_kg * _ramp(t, dig_t[0], dig_t[-1])
    phase = tuple(PHASE_NAMES[0] if dig else STAGE_PHASES[str(s)] for s, dig in zip(stage, digging, strict=True))
    return BaselineProfile(
        time_s=t,
        phase=phase,
        phase_bounds_s=tuple(
            (STAGE_PHASES[a], first(a), last(b))
            for a, b in (
                (STAGE_NAMES[0], STAGE_NAMES[0]),
                (STAGE_NAMES[1], STAGE_NAMES[1]),
                (STAGE_NAMES[2], STAGE_NAMES[3]),
                (STAGE_NAMES[4], STAGE_NAMES[4]),
                (STAGE_NAMES[5], STAGE_NAMES[5]),
            )
        ),
        vehicle_speed_m_s=speed,
        vehicle_accel_m_s2=np.gradient(speed, t),
        articulation_rad=traj["steering_rad"],
        articulation_rate_rad_s=traj["steering_rate_rad_s"],
        lift_cylinder_speed_m_s=np.gradient(lift, t),
        lift_cylinder_m=lift,
        tilt_cylinder_speed_m_s=np.gradient(tilt, t),
        tilt_cylinder_m=tilt,
        payload_kg=payload,
        x_m=x,
        y_m=y,
        heading_rad=heading,
        dump_lift_cylinder_m=math.nan,
        dump_x_m=math.nan,
        dump_y_m=math.nan,
    )


def replay_cycle(
    machine: MachineParams,
    scenario: CycleScenario,
    solution: TransportSolution,
    start_state: dict[str, float],
    pile: PilePlacement,
) -> tuple[BaselineRun, float]:
    """Replay ``solution`` on the full-order model from ``start_state`` (placed at the plan's start pose)."""
    profile = _reference(machine, scenario, solution, start_state["tilt_cylinder_m"])
    assert solution.trajectory is not None
    throttle, brake = plan_pedals(machine, solution.trajectory)
    # The plan brakes to hold a machine that digs standing; the replayed machine drives into the pile
    # there (its speed loop still brakes where it must).
    brake = np.where(np.isin(profile.phase, PHASE_NAMES[0]), 0.0, brake)
    estimate = plan_engine_speed(solution.trajectory)
    operator = PileContactOperator(
        BaselineOperator(
            machine,
            profile,
            estimate,
            pedal_feed_forward=(throttle, brake),
            position_gain_per_s=APPROACH_POSITION_GAIN_PER_S,
        ),
        PileContact(machine, pile),
        scenario.payload_kg,
    )
    model = machine_model(machine, "full")
    state = dict(start_state)
    state.update(x_m=float(profile.x_m[0]), y_m=float(profile.y_m[0]), heading_rad=float(profile.heading_rad[0]))
    trace = simulate_machine(model, operator, initial_state=np.array([state[name] for name in model.state_names]))
    return BaselineRun.from_trace(profile, estimate, trace), operator.contact.payload_kg


def evaluate_cycle(
    machine_id: str = "reference-midsize", scene: BaselineScene | None = None, weights: CycleWeights | None = None
) -> CycleEvaluation:
    machine = load_machine(machine_id)
    scene = scene or BaselineScene()
    scenario = cycle_scenario(machine, scene, weights)
    pile = pile_placement(scenario, machine)
    profile = baseline_profiles(machine, scene, pile)
    baseline = simulate_baseline(machine, profile, pile=pile, payload_kg=scenario.payload_kg)
    baseline_payload = _dug_payload_kg(machine, pile, baseline, profile.phase_window_s(PHASE_NAMES[3])[0])
    solution = api.optimize(scenario)
    if solution.status != "optimal":
        raise CycleEvaluationError(f"the optimized cycle failed: {solution.message}")
    start = state_at(baseline.trace, profile.phase_window_s(PHASE_NAMES[4])[0])
    optimized, payload = replay_cycle(machine, scenario, solution, start, pile)
    return CycleEvaluation(scenario, baseline, baseline_payload, solution, optimized, payload)


def evaluate_cycle_scenario(scenario: EvaluationScenario) -> CycleEvaluation:
    """``worksite evaluate-cycle``: an evaluation file's scene, machine and cycle weights."""
    return evaluate_cycle(scenario.machine, baseline_scene(scenario.scene), scenario.cycle_weights)


def cycle_evaluation_csv(evaluation: CycleEvaluation) -> str:
    """Per phase: the baseline's and the optimized replay's fuel (full-order model), the benefit, and the
    plan's own figure (control model) with how far the replay lies above it."""
    plan = evaluation.plan_by_phase_g()
    rows = [
        [label, base, optimized, 100.0 * (1.0 - optimized / base), plan[label], 100.0 * (optimized / plan[label] - 1)]
        for label, base, optimized in evaluation.rows()
    ]
    planned_s = evaluation.solution.cycle_time_s or math.nan
    rows.append(["time_s", evaluation.baseline_time_s(), evaluation.optimized_time_s, math.nan, planned_s, math.nan])
    dug = [evaluation.baseline_payload_kg, evaluation.optimized_payload_kg]
    rows.append(["payload_dug_kg", *dug, math.nan, math.nan, math.nan])
    header = ["row", "baseline", "optimized", "benefit_percent", "plan", "replay_over_plan_percent"]
    return table_csv(header, rows, number_format=".3f")


def _dug_payload_kg(machine: MachineParams, pile: PilePlacement, run: BaselineRun, until_s: float) -> float:
    """The payload a run dug before ``until_s``: the fill its tip's recorded path cut (as the contact counted it)."""
    contact = PileContact(machine, pile)
    names = list(run.trace.states)
    for k in np.flatnonzero(run.trace.t_s < until_s):
        contact.step(float(run.trace.t_s[k]), {name: float(run.trace.states[name][k]) for name in names})
    return contact.payload_kg
