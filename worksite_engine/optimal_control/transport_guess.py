"""A V the machine can drive, as stage values: the first guess of a transport problem's two stages.

Used by the transport problem and by the loading cycle's two transport phases; the arcs come
from :mod:`~worksite_engine.optimal_control.v_guess`.
"""

from __future__ import annotations

import math

import numpy as np

from worksite_engine.optimal_control.problem import StageValues
from worksite_engine.optimal_control.reachability import min_turning_radius_m
from worksite_engine.optimal_control.stage import Stage
from worksite_engine.optimal_control.v_guess import arc_positions, two_arc_v

# Guessed mean speed of the initial guess; real transport runs at 1.5-3 m/s.
GUESS_MEAN_SPEED_M_S = 2.0
GUESS_ENGINE_SPEED_RAD_S = 160.0
GUESS_FUEL_MG_PER_CYCLE = 40.0


def v_stage_guess(
    stages: list[Stage], start: dict[str, float], end: dict[str, float], min_leg_m: float = 1.5
) -> list[StageValues]:
    """A V the machine can drive: reverse along one arc out of the start pose, forward along another into
    the end pose (:func:`~worksite_engine.optimal_control.v_guess.two_arc_v`, each leg at least
    ``min_leg_m``), with the articulation each arc needs. Speeds follow half-sine profiles over the arcs'
    lengths at GUESS_MEAN_SPEED_M_S. Poses no two arcs join (on top of each other) get straight legs
    through a point backed out of both."""
    model = stages[0].model
    machine = model.machine
    wheelbase = machine.geometry.wheelbase_m
    stop = machine.steering.max_articulation_angle_rad
    pose0 = (start["x_m"], start["y_m"], start["heading_rad"])
    pose1 = (end["x_m"], end["y_m"], end["heading_rad"])
    plan = two_arc_v(pose0, pose1, min_turning_radius_m(wheelbase, stop), min_leg_m)
    if plan is None:
        legs = _straight_legs(pose0, pose1)
    else:
        x_mid, y_mid, h_mid = arc_positions(
            *pose0, plan.reverse_turn_rad / plan.reverse_length_m, -1.0, np.array([plan.reverse_length_m])
        )
        legs = [
            (pose0, plan.reverse_length_m, plan.reverse_turn_rad, -1.0),
            ((float(x_mid[0]), float(y_mid[0]), float(h_mid[0])), plan.forward_length_m, plan.forward_turn_rad, 1.0),
        ]
    meters_per_rad = machine.wheel_radius_per_final_drive_m
    durations = [max(length / GUESS_MEAN_SPEED_M_S, 1.5) for _, length, _, _ in legs]
    total = sum(durations)
    lift0, lift1 = start["lift_cylinder_m"], end["lift_cylinder_m"]
    guess, t_offset = [], 0.0
    for stage, (pose, length, turn, direction), duration in zip(stages, legs, durations, strict=True):
        tau = np.linspace(0.0, 1.0, stage.intervals + 1)
        travelled = length * 0.5 * (1.0 - np.cos(math.pi * tau))
        x, y, heading = arc_positions(*pose, turn / length, direction, travelled)
        final_drive = direction * 0.5 * math.pi * length / duration * np.sin(math.pi * tau) / meters_per_rad
        # The articulation that turns the heading by turn / length per metre (eq. 43), eased in and out.
        articulation = 2.0 * math.atan(direction * turn / length * wheelbase / 2.0)
        articulation = float(np.clip(articulation, -0.95 * stop, 0.95 * stop))
        steering = articulation * np.sqrt(np.sin(math.pi * tau))
        low_f, high_f = stage.state_interval("final_drive_speed_rad_s")
        columns = {
            "engine_speed_rad_s": np.full(tau.size, GUESS_ENGINE_SPEED_RAD_S),
            "final_drive_speed_rad_s": np.clip(final_drive, low_f, high_f),
            "x_m": x,
            "y_m": y,
            "heading_rad": heading,
            "steering_rad": steering,
            "lift_cylinder_m": lift0 + (lift1 - lift0) * (t_offset + tau * duration) / total,
            "lift_cylinder_speed_m_s": np.full(tau.size, (lift1 - lift0) / total),
        }
        states = np.zeros((tau.size, model.state_count))
        for i, name in enumerate(model.state_names):
            if name in columns:  # a model with more states (the loading cycle's) fills the rest itself
                states[:, i] = columns[name]
        controls = np.zeros((stage.intervals, model.control_count))
        controls[:, model.control_names.index("fuel_injection_mg_per_cycle")] = GUESS_FUEL_MG_PER_CYCLE
        controls[:, model.control_names.index("steering_rate_rad_s")] = np.diff(steering) / (duration / stage.intervals)
        guess.append(StageValues(states=states, controls=controls, duration_s=duration))
        t_offset += duration
    return guess


def _straight_legs(
    pose0: tuple[float, float, float], pose1: tuple[float, float, float]
) -> list[tuple[tuple[float, float, float], float, float, float]]:
    """Two straight legs through a point backed out of both poses, for poses no two arcs join."""
    (x0, y0, h0), (x1, y1, h1) = pose0, pose1
    span = max(math.hypot(x1 - x0, y1 - y0), 2.0)
    mid_x = 0.5 * ((x0 - 0.5 * span * math.cos(h0)) + (x1 - 0.5 * span * math.cos(h1)))
    mid_y = 0.5 * ((y0 - 0.5 * span * math.sin(h0)) + (y1 - 0.5 * span * math.sin(h1)))
    back = max(math.hypot(mid_x - x0, mid_y - y0), 0.5)
    ahead = max(math.hypot(x1 - mid_x, y1 - mid_y), 0.5)
    return [(pose0, back, 0.0, -1.0), ((mid_x, mid_y, h0), ahead, h1 - h0, 1.0)]
