"""Forward simulation of the baseline cycle on a machine model (report sec. 4.1.2, Fig. 50-51).

A rule-based operator model tracks the baseline's reference profiles on the
full-order (or reduced-order) simulation model, closed loop, at the simulator's
control step:

* driving: the gear follows the phase's direction of travel (1st while digging,
  automatic up to 2nd otherwise, neutral while dumping), and once the machine is to stand for the
  rest of its phase it is declutched on the brake (transmission cut-off, standard on wheel loaders:
  revving for the hydraulics in gear would push it on against the brakes); throttle is a PI on the
  vehicle-speed error with a feed-forward of the reference speed, and the brake
  takes over when the machine runs faster than the reference (the engine-speed
  demand below can push it faster, and an operator brakes against that);
* engine: throttle is raised to at least what a PI on the estimated engine
  speed (Fig. 48) asks, so the hydraulics get their flow;
* work circuit: each valve opens with the reference cylinder speed over the
  speed at full pump flow, plus a proportional correction on position;
* steering: the steering-wheel speed is the reference articulation rate over
  the steering unit's articulation per wheel radian, plus a proportional
  correction on articulation.

Without a pile the pile's resistance while digging is not modelled (no thrust or soil force); with
one (``simulate_baseline(..., pile=...)``) it comes from the machine's state.
Tracking is reported as RMSE in percent of each reference's range.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from worksite_engine.baseline.engine_speed import EngineSpeedEstimate, estimate_engine_speed
from worksite_engine.baseline.profiles import PHASE_NAMES, BaselineProfile
from worksite_engine.vehicle.hydraulics import cylinder_areas_m2
from worksite_engine.vehicle.machine_assembly import Order, machine_model
from worksite_engine.vehicle.machine_simulation import Controller, MachineModel, MachineTrace, simulate_machine
from worksite_engine.vehicle.machine_state import lift_stroke_m, tilt_stroke_m
from worksite_engine.vehicle.params import MachineParams
from worksite_engine.vehicle.pile_contact import PileContact, PileContactOperator, PilePlacement

# Operator gains, tuned by hand for a loader of this class (units: per unit of the error named).
THROTTLE_PER_M_S = 0.6
THROTTLE_INTEGRAL_PER_M = 0.4
BRAKE_PER_M_S = 3.0
THROTTLE_PER_RAD_S_ENGINE = 0.05
VALVE_PER_M = 8.0
ARTICULATION_GAIN_PER_S = 4.0
TORQUE_OUTPUTS = ("engine_torque_n_m", "converter_pump_torque_n_m", "main_pump_torque_n_m", "brake_pump_torque_n_m")
# Approaching a pile or the truck, the operator corrects the speed by 0.5 m/s per metre behind: a 2 s
# time constant, slow against the speed loop, quick enough to meet the pile within ~0.1 m.
APPROACH_POSITION_GAIN_PER_S = 0.5
# The phases in which the operator watches the machine's position: driving forward to a target, the
# pile (and into it) or the truck. Backing out, speed only.
APPROACH_PHASES = (PHASE_NAMES[5], PHASE_NAMES[0], PHASE_NAMES[2])
# Cylinder references are kept this far from either end of the stroke.
STOP_MARGIN_M = 0.01
# Below this reference speed the operator treats the machine as meant to be standing.
STANDING_M_S = 0.05


@dataclass
class BaselineRun:
    profile: BaselineProfile
    estimate: EngineSpeedEstimate
    trace: MachineTrace
    rmse_percent: dict[str, float]
    fuel_by_phase_g: dict[str, float]
    mean_torque_by_phase_n_m: dict[str, dict[str, float]]

    @property
    def fuel_g(self) -> float:
        return float(sum(self.fuel_by_phase_g.values()))

    @classmethod
    def from_trace(cls, profile: BaselineProfile, estimate: EngineSpeedEstimate, trace: MachineTrace) -> BaselineRun:
        """Tracking errors, fuel and torques per phase of a simulated run against its reference."""
        t = trace.t_s

        def reference(values: np.ndarray) -> np.ndarray:
            return np.interp(t, profile.time_s, values)

        rmse = {
            "lift_speed": rmse_percent(
                trace.states["lift_cylinder_speed_m_s"], reference(profile.lift_cylinder_speed_m_s)
            ),
            "tilt_speed": rmse_percent(
                trace.states["tilt_cylinder_speed_m_s"], reference(profile.tilt_cylinder_speed_m_s)
            ),
            "vehicle_speed": rmse_percent(trace.outputs["vehicle_speed_m_s"], reference(profile.vehicle_speed_m_s)),
            "engine_speed": rmse_percent(trace.states["engine_speed_rad_s"], reference(estimate.engine_speed_rad_s)),
        }
        fuel = trace.states["fuel_g"]
        fuel_by_phase, torques = {}, {}
        for name, start, end in profile.phase_bounds_s:
            fuel_by_phase[name] = float(np.interp(end, t, fuel) - np.interp(start, t, fuel))
            sel = (t >= start) & (t < end)
            torques[name] = {key: float(np.mean(trace.outputs[key][sel])) for key in TORQUE_OUTPUTS}
        return cls(profile, estimate, trace, rmse, fuel_by_phase, torques)


class BaselineOperator:
    """The closed-loop operator (see the module docstring); a :class:`Controller` for the simulator."""

    def __init__(
        self,
        machine: MachineParams,
        profile: BaselineProfile,
        estimate: EngineSpeedEstimate,
        pedal_feed_forward: tuple[np.ndarray, np.ndarray] | None = None,
        position_gain_per_s: float = 0.0,
    ) -> None:
        """``pedal_feed_forward``: (throttle, brake) on ``profile.time_s`` to apply, with the speed loop
        only correcting around them (used to replay an optimizer's controls); without it the throttle
        tracks the reference engine speed as a human operator would. ``position_gain_per_s``: in the
        APPROACH_PHASES the reference speed is corrected by this much per metre the machine is behind (or
        ahead of) its reference position along its heading, as a driver who watches where the bucket
        will meet the pile or the truck does; 0 tracks speed only."""
        self.machine, self.profile, self.estimate = machine, profile, estimate
        self._pedals = pedal_feed_forward
        self._position_gain_per_s = position_gain_per_s
        self.end_s = float(profile.time_s[-1])
        self._speed_integral = 0.0
        self._last_t = 0.0
        pump = machine.main_pump
        full_flow = pump.displacement_m3_per_rad * machine.engine.high_idle_speed_rad_s * pump.volumetric_efficiency
        work = machine.work_hydraulics
        # Head-side cylinder speeds at full pump flow: the valve opening that asks for a speed.
        self._lift_full_m_s = (
            full_flow / cylinder_areas_m2(work.lift_bore_m, work.lift_rod_m, work.lift_cylinder_count)[0]
        )
        self._tilt_full_m_s = full_flow / cylinder_areas_m2(work.tilt_bore_m, work.tilt_rod_m, 1.0)[0]
        self._lift_stroke_m, self._tilt_stroke_m = lift_stroke_m(machine), tilt_stroke_m(machine)
        steer = machine.steering
        self._articulation_per_wheel_rad = (
            steer.gerotor_displacement_m3_rad
            * steer.gerotor_volumetric_efficiency
            / (steer.cylinder_effective_area_m2 * steer.articulation_lever_arm_m)
        )
        self._direction = {name: self._phase_direction(name) for name in set(profile.phase)}
        self._stopped_for_phase = _stopped_for_rest_of_phase(profile)

    def _phase_direction(self, name: str) -> int:
        speeds = np.asarray(self.profile.vehicle_speed_m_s)[np.asarray(self.profile.phase) == name]
        if speeds.size == 0 or np.max(np.abs(speeds)) < STANDING_M_S:
            return 0
        return 1 if float(np.mean(speeds)) > 0 else -1

    def _reference(self, name: str, t_s: float) -> float:
        return float(np.interp(t_s, self.profile.time_s, getattr(self.profile, name)))

    def _sample(self, t_s: float) -> int:
        """The reference sample in force at ``t_s`` (the last at or before it)."""
        k = min(int(np.searchsorted(self.profile.time_s, t_s, side="right")) - 1, len(self.profile.phase) - 1)
        return max(k, 0)

    def _phase(self, t_s: float) -> str:
        return self.profile.phase[self._sample(t_s)]

    def initial_commands(self) -> dict[str, float]:
        return self(0.0, {}, {})

    def _valve(self, name: str, t_s: float, states: dict[str, float], full_m_s: float, stroke_m: float) -> float:
        """Valve opening: the reference speed's feed-forward plus a correction on position. A reference
        within STOP_MARGIN_M of a stroke end is held there, its speed dropped: an operator does not hold
        a lever with the cylinder against its stop (the pump would stand at its relief pressure)."""
        position = self._reference(f"{name}_cylinder_m", t_s)
        held = float(np.clip(position, STOP_MARGIN_M, stroke_m - STOP_MARGIN_M))
        speed = self._reference(f"{name}_cylinder_speed_m_s", t_s) if held == position else 0.0
        return speed / full_m_s + VALVE_PER_M * (held - states.get(f"{name}_cylinder_m", held))

    def __call__(self, t_s: float, states: dict[str, float], outputs: dict[str, float]) -> dict[str, float]:
        phase = self._phase(t_s)
        direction = self._direction[phase]
        dt = max(t_s - self._last_t, 0.0)
        self._last_t = t_s
        v_ref = self._reference("vehicle_speed_m_s", t_s)
        if self._position_gain_per_s and direction and phase in APPROACH_PHASES and "x_m" in states:
            heading = states["heading_rad"]
            behind_m = (self._reference("x_m", t_s) - states["x_m"]) * math.cos(heading) + (
                self._reference("y_m", t_s) - states["y_m"]
            ) * math.sin(heading)
            v_ref += self._position_gain_per_s * behind_m
        v = outputs.get("vehicle_speed_m_s", 0.0)
        error = direction * (v_ref - v) if direction else -abs(v)
        if direction and abs(v_ref) > STANDING_M_S:
            self._speed_integral = float(np.clip(self._speed_integral + error * dt, -1.0, 2.0))
        else:
            self._speed_integral = 0.0
        throttle = THROTTLE_PER_M_S * error + THROTTLE_INTEGRAL_PER_M * self._speed_integral
        brake = BRAKE_PER_M_S * max(-error - 0.05, 0.0) if abs(v_ref) > STANDING_M_S else min(1.0, 5.0 * abs(v) + 0.3)
        if self._pedals is not None:
            throttle += float(np.interp(t_s, self.profile.time_s, self._pedals[0]))
            brake += float(np.interp(t_s, self.profile.time_s, self._pedals[1]))
        else:
            if direction and abs(v_ref) > STANDING_M_S:
                throttle += 0.25 * abs(v_ref)  # feed-forward: more speed wants more pedal
            w_ref = float(np.interp(t_s, self.profile.time_s, self.estimate.engine_speed_rad_s))
            w = states.get("engine_speed_rad_s", w_ref)
            throttle = max(
                throttle,
                THROTTLE_PER_RAD_S_ENGINE * (w_ref - w)
                + (w_ref - self.machine.engine.low_idle_speed_rad_s)
                / (self.machine.engine.high_idle_speed_rad_s - self.machine.engine.low_idle_speed_rad_s),
            )
        gear = 0 if direction == 0 else direction * (1 if phase == PHASE_NAMES[0] else 2)
        if self._stopped_for_phase[self._sample(t_s)]:
            gear = 0  # stopped for the rest of the phase: declutched on the brake (transmission cut-off)
        lift = self._valve("lift", t_s, states, self._lift_full_m_s, self._lift_stroke_m)
        tilt = self._valve("tilt", t_s, states, self._tilt_full_m_s, self._tilt_stroke_m)
        articulation = outputs.get("articulation_rad", 0.0)
        wheel = (
            self._reference("articulation_rate_rad_s", t_s)
            + ARTICULATION_GAIN_PER_S * (self._reference("articulation_rad", t_s) - articulation)
        ) / self._articulation_per_wheel_rad
        return {
            "throttle": float(np.clip(throttle, 0.0, 1.0)),
            "brake": float(np.clip(brake, 0.0, 1.0)),
            "gear": float(gear),
            "lift_valve": float(np.clip(lift, -1.0, 1.0)),
            "tilt_valve": float(np.clip(tilt, -1.0, 1.0)),
            "steering_wheel_speed_rad_s": float(wheel),
            "bucket_thrust_n": 0.0,
            "soil_force_x_n": 0.0,
            "soil_force_y_n": 0.0,
            "payload_kg": self._reference("payload_kg", t_s),
        }


def _stopped_for_rest_of_phase(profile: BaselineProfile) -> np.ndarray:
    """Per sample: the reference stands from here to the end of its phase (the operator then declutches)."""
    standing = np.abs(profile.vehicle_speed_m_s) <= STANDING_M_S
    out = np.zeros(standing.shape, dtype=bool)
    for k in range(len(standing) - 1, -1, -1):
        same_phase = k + 1 < len(standing) and profile.phase[k + 1] == profile.phase[k]
        out[k] = standing[k] and (out[k + 1] if same_phase else True)
    return out


def rmse_percent(measured: np.ndarray, reference: np.ndarray) -> float:
    """RMS error in percent of the reference's range; NaN for a reference that does not move."""
    span = float(np.ptp(reference))
    if span < 1e-9:
        return math.nan
    return float(100.0 * np.sqrt(np.mean((measured - reference) ** 2)) / span)


def start_state_at(model: MachineModel, profile: BaselineProfile, commands: dict[str, float]) -> np.ndarray:
    """The model's rest state, placed where the profile starts: pose and both cylinders (a pile is met there)."""
    state = model.initial_state(commands)
    for name, values in (
        ("x_m", profile.x_m),
        ("y_m", profile.y_m),
        ("heading_rad", profile.heading_rad),
        ("lift_cylinder_m", profile.lift_cylinder_m),
        ("tilt_cylinder_m", profile.tilt_cylinder_m),
    ):
        state[model.state_names.index(name)] = float(values[0])
    return state


def simulate_baseline(
    machine: MachineParams,
    profile: BaselineProfile,
    order: Order = "full",
    pile: PilePlacement | None = None,
    payload_kg: float = math.inf,
) -> BaselineRun:
    """Track the baseline profiles on the ``order`` model; RMSE, fuel and mean torques per phase.

    With a ``pile`` the machine meets it: its resistance and the payload dug (at most
    ``payload_kg``) come from the machine's own state (:mod:`worksite_engine.vehicle.pile_contact`),
    and the operator watches where the machine is as well as how fast it goes
    (``APPROACH_POSITION_GAIN_PER_S``).
    """
    estimate = estimate_engine_speed(machine, profile)
    model = machine_model(machine, order)
    operator: Controller = BaselineOperator(machine, profile, estimate)
    start = None
    if pile is not None:
        operator = PileContactOperator(
            BaselineOperator(machine, profile, estimate, position_gain_per_s=APPROACH_POSITION_GAIN_PER_S),
            PileContact(machine, pile),
            payload_kg,
        )
        start = start_state_at(model, profile, operator.initial_commands())
    trace = simulate_machine(model, operator, initial_state=start)
    return BaselineRun.from_trace(profile, estimate, trace)
