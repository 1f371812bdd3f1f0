"""The digging phase alone (report eq. 79-91) on the cycle's machinery: one stationary stage, minimum fuel,
T <= 3 s, in the report's own kinematics."""

from __future__ import annotations

import math
import time
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from api_schemas.cycle_scenario import CycleScenario
from worksite_engine.optimal_control.cycle_guess import cut_area_m2
from worksite_engine.optimal_control.cycle_scene import pile_setting
from worksite_engine.optimal_control.cycle_stages import MAX_FILL_AREA_M2, cycle_stages, stage_named
from worksite_engine.optimal_control.loading_cycle import CYCLE_CONTROL_SMOOTHING
from worksite_engine.optimal_control.problem import EndValue, MultiStageProblem, SolverSettings, StageValues
from worksite_engine.optimal_control.scenario_bounds import interval_from_bound, machine_limits
from worksite_engine.optimal_control.solution import CycleSolution
from worksite_engine.optimal_control.stage import Stage
from worksite_engine.optimal_control.terms import RunningCost
from worksite_engine.optimal_control.time_fuel import WEIGHT_FUEL
from worksite_engine.optimal_control.verification import judged_solution
from worksite_engine.soil.pile_profiles import PileProfile
from worksite_engine.vehicle.control_models import Gear, Lift
from worksite_engine.vehicle.loading_cycle_model import Bucket, CycleMode, loading_cycle_model
from worksite_engine.vehicle.params import load_machine

# The digging phase alone (eq. 86-91): report start engine speed, time limit, fill area.
DIGGING_START_ENGINE_SPEED_RAD_S = 95.0
DIGGING_MAX_TIME_S = 3.0
DIGGING_MIN_FILL_AREA_M2 = 1.0
# Standing on the brake, declutched, the bucket moving as the report's eq. 112-116 say.
REPORT_DIG = CycleMode(Gear.NEUTRAL, Lift.UNPUMPED, Bucket.REPORT_KINEMATICS, vehicle_moving=False)


@dataclass(frozen=True)
class DiggingResult:
    """The digging phase alone (eq. 79-91): the solution and the constraints it was held to."""

    solution: CycleSolution
    fill_area_m2: float
    surface_residual_m: float
    required_fill_area_m2: float
    max_time_s: float


def solve_digging(
    machine_id: str = "reference-midsize",
    material_id: str = "gravel",
    resistance: str = "constant_15kN",
    pile: Mapping[str, object] | None = None,
    intervals: int = 30,
) -> DiggingResult:
    """The report's stationary digging problem on the cycle's machinery: one bucket-loading stage.

    Minimum fuel (eq. 79), the vehicle held still, the bucket starting at the pile's toe pitched
    45 deg up (eq. 86: alpha = 0.75 pi), ending at rest (eq. 87) on the pile's surface with at
    least 1 m^2 of cross-section cut, within 3 s; the report's constant 15 kN resistance by default.
    Bounds from eq. 88-91 in this model's convention (docs/model-decisions.md).
    """
    spec: dict[str, object] = {"profile": "parabola", "x_m": 0.0, "y_m": 0.0, "heading_rad": 0.0}
    spec.update(pile or {})
    scenario = CycleScenario.model_validate(
        {
            "kind": "cycle",
            "machine": machine_id,
            "payload_kg": 1.0,
            "material": material_id,
            "resistance": resistance,
            "pile": spec,
            "dump": {"x_m": 10.0, "y_m": 0.0, "heading_rad": 0.0},
        }
    )
    machine = load_machine(machine_id)
    setting = pile_setting(scenario, machine)
    model = loading_cycle_model(machine, setting)
    bucket_loading = stage_named(cycle_stages(model, scenario, setting.profile), "bucket_loading_2")
    limits = {name: interval_from_bound(bound) for name, bound in machine_limits(machine).items()}
    stage = Stage(
        name="digging",
        model=model,
        # The report's kinematics (eq. 112-116), not the linkage's: the report's problem of eq. 79-91.
        model_parameters={**bucket_loading.model_parameters, **REPORT_DIG.model_parameters()},
        intervals=intervals,
        duration_bounds_s=(0.2, DIGGING_MAX_TIME_S),
        state_bounds={
            **bucket_loading.state_bounds,
            "engine_speed_rad_s": limits["engine_speed_rad_s"],
            "bucket_speed_m_s": (0.0, 2.0),  # eq. 88-89: v_L in [0, 2]
            "bucket_rate_rad_s": (-5.0, 5.0),  # eq. 88-89: |omega_t| <= 5
        },
        control_bounds={
            **bucket_loading.control_bounds,
            "bucket_accel_m_s2": (-2.0, 2.0),  # eq. 90-91
            "bucket_angular_accel_rad_s2": (-5.0, 5.0),
        },
        end_pinned_states=bucket_loading.end_pinned_states,
        costs=(RunningCost("fuel_g", WEIGHT_FUEL, model.fuel_rate_g_s),),  # eq. 79: fuel alone
        end_constraints=bucket_loading.end_constraints,
    )
    settings = SolverSettings(control_smoothing=CYCLE_CONTROL_SMOOTHING)
    started = time.perf_counter()
    problem = MultiStageProblem([stage], 3, settings)
    start = {name: 0.0 for name in model.state_names}
    start.update(engine_speed_rad_s=DIGGING_START_ENGINE_SPEED_RAD_S, bucket_angle_rad=math.pi / 4)
    ends: list[dict[str, EndValue]] = [
        {
            "bucket_speed_m_s": 0.0,
            "bucket_rate_rad_s": 0.0,
            "fill_area_m2": (DIGGING_MIN_FILL_AREA_M2, MAX_FILL_AREA_M2),
        }
    ]
    tip_x, tip_z, area = _digging_path(setting.profile, DIGGING_MIN_FILL_AREA_M2, machine.geometry.bucket_reach_m)
    picks = np.linspace(0, 400, intervals + 1).round().astype(int)
    states = np.zeros((intervals + 1, model.state_count))
    guess_columns = {
        "engine_speed_rad_s": np.full(intervals + 1, 150.0),
        "tip_x_m": tip_x[picks],
        "tip_z_m": tip_z[picks],
        "bucket_angle_rad": math.pi / 4 + 0.8 * (picks / 400.0),
        "bucket_speed_m_s": np.full(intervals + 1, 0.5),
        "bucket_rate_rad_s": np.full(intervals + 1, 0.3),
        "fill_area_m2": area[picks],
    }
    for name, values in guess_columns.items():
        states[:, model.index(name)] = values
    controls = np.zeros((intervals, model.control_count))
    controls[:, model.control_names.index("fuel_injection_mg_per_cycle")] = 60.0
    guess = [StageValues(states=states, controls=controls, duration_s=2.5)]
    parameters = {WEIGHT_FUEL: 1.0}
    raw = problem.solve(start, ends, parameters, guess)
    solution = judged_solution([stage], raw, problem.construction_time_s, started)
    last = raw.stages[0].states[-1]
    residual = float(setting.profile.surface_residual_m(last[model.index("tip_x_m")], last[model.index("tip_z_m")]))
    return DiggingResult(
        solution=solution,
        fill_area_m2=float(last[model.index("fill_area_m2")]),
        surface_residual_m=residual,
        required_fill_area_m2=DIGGING_MIN_FILL_AREA_M2,
        max_time_s=DIGGING_MAX_TIME_S,
    )


def _digging_path(
    profile: PileProfile, required_area_m2: float, reach_m: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The digging phase alone's guessed tip path (x, z, fill area on 2 * 200 points), in the report's
    kinematics, ending on the surface with ~10 % spare fill."""
    tau = np.linspace(0.0, 1.0, 401)

    def path(end_x: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        x = end_x * tau
        z = float(profile.height_m(end_x)) * tau**3
        return x, z, cut_area_m2(profile, x, z)

    low, high = 0.05, reach_m
    for _ in range(40):
        mid = 0.5 * (low + high)
        if path(mid)[2][-1] < 1.1 * required_area_m2:
            low = mid
        else:
            high = mid
    return path(high)
