"""Where the optimized cycle's full-order replay burns more than its plan (issue 14, "honesty").

Run: python -m benchmarks.cycle_fuel_gap [--scenario scenarios/evaluation_reference.json]

Per compared phase, replay beside plan (kJ unless named): fuel, the engine's brake work and its
friction work at its speed (fuel is their sum over eta_i * LHV in both models, eq. 30-32 and 51),
the converter's pump work, the main pump's work and its split by flow (steering, lift, tilt: each
function's flow at the pump's pressure in the replay; the plan's own terms), the brake pump's and
the mean engine speed (rad/s). The plan's integrals are trapezoids over its nodes, so its fuel row
differs by a few per cent from its own collocation figure, which ``evaluate-cycle`` prints.
Decisions #83-#85 in docs/model-decisions.md read from it.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from api_schemas.evaluation import load_evaluation_file
from worksite_engine.evaluation.cycle_evaluation import PHASE_STAGES, CycleEvaluation, evaluate_cycle_scenario
from worksite_engine.vehicle.hydraulics import cylinder_areas_m2
from worksite_engine.vehicle.params import load_machine
from worksite_engine.vehicle.powertrain import friction_torque_n_m

ROWS = (
    "fuel_g",
    "brake_work_kj",
    "friction_work_kj",
    "converter_work_kj",
    "main_pump_work_kj",
    "steering_work_kj",
    "lift_work_kj",
    "tilt_work_kj",
    "brake_pump_work_kj",
    "mean_engine_speed_rad_s",
)


def _replay_powers(evaluation: CycleEvaluation) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    machine = load_machine(evaluation.scenario.machine)
    pump, work = machine.main_pump, machine.work_hydraulics
    pump_efficiency = pump.volumetric_efficiency * pump.mechanical_efficiency
    lift_head, lift_rod = cylinder_areas_m2(work.lift_bore_m, work.lift_rod_m, work.lift_cylinder_count)
    tilt_head, tilt_rod = cylinder_areas_m2(work.tilt_bore_m, work.tilt_rod_m, 1.0)
    trace = evaluation.optimized.trace
    states, outputs = trace.states, trace.outputs
    w = states["engine_speed_rad_s"]
    gauge_pa = states["pump_pressure_pa"] - pump.tank_pressure_pa
    v_lift, v_tilt = states["lift_cylinder_speed_m_s"], states["tilt_cylinder_speed_m_s"]
    # Each function's flow as its piston displaces it (head side extending, rod side retracting).
    lift_flow = np.where(v_lift > 0, lift_head * v_lift, -lift_rod * v_lift)
    tilt_flow = np.where(v_tilt > 0, tilt_head * v_tilt, -tilt_rod * v_tilt)
    return trace.t_s, {
        "fuel_g": outputs["fuel_rate_g_s"],
        "brake_work_kj": outputs["engine_torque_n_m"] * w,
        "friction_work_kj": friction_torque_n_m(machine.engine, w) * w,
        "converter_work_kj": outputs["converter_pump_torque_n_m"] * w,
        "main_pump_work_kj": outputs["main_pump_torque_n_m"] * w,
        "steering_work_kj": gauge_pa * outputs["steering_flow_m3_s"] / pump_efficiency,
        "lift_work_kj": gauge_pa * lift_flow / pump_efficiency,
        "tilt_work_kj": gauge_pa * tilt_flow / pump_efficiency,
        "brake_pump_work_kj": outputs["brake_pump_torque_n_m"] * w,
        "mean_engine_speed_rad_s": w,
    }


def _plan_powers(evaluation: CycleEvaluation) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    machine = load_machine(evaluation.scenario.machine)
    assert evaluation.solution.trajectory is not None
    plan = {k: np.asarray(v, dtype=float) for k, v in evaluation.solution.trajectory.items() if k != "stage"}
    w = plan["engine_speed_rad_s"]
    steering = plan["steering_pump_torque_n_m"] * w
    digging = plan["digging_pump_torque_n_m"] * w
    return plan["t_s"], {
        "fuel_g": plan["fuel_rate_g_s"],
        "brake_work_kj": plan["engine_torque_n_m"] * w,
        "friction_work_kj": friction_torque_n_m(machine.engine, w) * w,
        "converter_work_kj": plan["converter_pump_torque_n_m"] * w,
        "main_pump_work_kj": plan["main_pump_torque_n_m"] * w,
        "steering_work_kj": steering,
        "lift_work_kj": plan["main_pump_torque_n_m"] * w - steering - digging,
        "tilt_work_kj": digging,  # the digging stages' bucket work; transport has no tilt
        "brake_pump_work_kj": machine.engine.brake_pump_torque_n_m * w,
        "mean_engine_speed_rad_s": w,
    }


def _over(t_s: np.ndarray, values: np.ndarray, start_s: float, end_s: float) -> float:
    inside = (t_s >= start_s - 1e-9) & (t_s <= end_s + 1e-9)
    return float(np.trapezoid(values[inside], t_s[inside]))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", type=Path, default=Path("scenarios/evaluation_reference.json"))
    args = parser.parse_args()
    evaluation = evaluate_cycle_scenario(load_evaluation_file(args.scenario))
    (t_replay, replay), (t_plan, plan) = _replay_powers(evaluation), _plan_powers(evaluation)
    bounds = {name: (start, end) for name, start, end in evaluation.optimized.profile.phase_bounds_s}
    print(f"{'phase':24s} {'row':24s} {'replay':>9s} {'plan':>9s} {'gap':>9s}")
    for phase in PHASE_STAGES:
        start, end = bounds[phase]
        for row in ROWS:
            r, p = _over(t_replay, replay[row], start, end), _over(t_plan, plan[row], start, end)
            if row.endswith("_kj"):
                r, p = r / 1e3, p / 1e3
            elif row == "mean_engine_speed_rad_s":
                r, p = r / (end - start), p / (end - start)
            print(f"{phase if row == ROWS[0] else '':24s} {row:24s} {r:9.2f} {p:9.2f} {r - p:9.2f}")


if __name__ == "__main__":
    main()
