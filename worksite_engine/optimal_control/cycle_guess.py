"""The loading cycle's first guess, phase by phase: a V from the dump to the approach, a dig into the
pile, a V back to the dump.

Each phase's guess starts from the state the previous one hands on and hands on its own end (a
guess, not a solution: the approach pose exactly as pinned, say), so a phase's guess sees only its
own stages and their pinned ends. The digging phase alone has its own guess
(:mod:`~worksite_engine.optimal_control.digging`).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence

import numpy as np

from worksite_engine.optimal_control.cycle_scene import CycleLayout
from worksite_engine.optimal_control.cycle_stages import (
    CARRY_LIFT_CYLINDER_M,
    DUMP_CLEARANCE_M,
    PHASES,
    CyclePhase,
    phase_stages,
)
from worksite_engine.optimal_control.problem import EndValue, StageValues
from worksite_engine.optimal_control.stage import Stage
from worksite_engine.optimal_control.transport_guess import v_stage_guess
from worksite_engine.soil.pile_profiles import PileProfile
from worksite_engine.vehicle.bucket_pose import rack_back_limit, tip_reach_polynomial
from worksite_engine.vehicle.params import MachineParams

# The guessed dig (crowd path) curls the bucket up to this pitch, or to the rack-back stop if that comes first.
CURL_PITCH_RAD = 1.3
# The guessed Vs' legs are at least this long, so the guess already backs clear of the truck.
GUESS_MIN_LEG_M = DUMP_CLEARANCE_M + 1.0

# A phase's guess: (its stages, the state it starts from, its stages' end values, layout, pile profile)
# -> (its stages' values, the state it hands on).
PhaseGuess = Callable[
    [Sequence[Stage], dict[str, float], Sequence[Mapping[str, EndValue]], CycleLayout, PileProfile],
    tuple[list[StageValues], dict[str, float]],
]


def _pinned(ends: Mapping[str, EndValue]) -> dict[str, float]:
    """The end values pinned exactly (not to an interval)."""
    return {k: float(v) for k, v in ends.items() if not isinstance(v, tuple)}


def _transport_empty(
    stages: Sequence[Stage],
    start: dict[str, float],
    ends: Sequence[Mapping[str, EndValue]],
    where: CycleLayout,
    profile: PileProfile,
) -> tuple[list[StageValues], dict[str, float]]:
    """A V from the dump to the approach pose, the bucket lowered to carry height."""
    approach = {**start, **_pinned(ends[-1]), "lift_cylinder_m": CARRY_LIFT_CYLINDER_M}
    return v_stage_guess(list(stages), start, approach, min_leg_m=GUESS_MIN_LEG_M), approach


def _bucket_loading(
    stages: Sequence[Stage],
    approach: dict[str, float],
    ends: Sequence[Mapping[str, EndValue]],
    where: CycleLayout,
    profile: PileProfile,
) -> tuple[list[StageValues], dict[str, float]]:
    """The crowd path: driving in with the bucket flat, then curling it up to the surface standing."""
    model = stages[0].model
    machine = model.machine
    out: list[StageValues] = []
    heading = float(approach["heading_rad"])
    meters_per_rad = machine.wheel_radius_per_final_drive_m
    index = {name: i for i, name in enumerate(model.state_names)}
    path = _crowd_path(machine, profile, where.required_fill_area_m2)
    durations = (1.5, 3.0)  # driving in, standing: the converged digs drive in briefly and lift out longer
    for k, (stage, duration) in enumerate(zip(stages, durations, strict=True)):
        n = stage.intervals
        tau = np.linspace(0.0, 1.0, n + 1)
        part = {name: np.interp(tau, np.linspace(0.0, 1.0, len(values)), values) for name, values in path[k].items()}
        moved = part["moved_m"]
        speed = np.gradient(moved, tau * duration) if k == 0 else np.zeros(n + 1)
        speed[[0, -1]] = 0.0
        states = np.zeros((n + 1, model.state_count))
        rate = np.gradient(part["angle_rad"], tau * duration)
        columns = {
            "engine_speed_rad_s": np.full(n + 1, 150.0),
            "final_drive_speed_rad_s": speed / meters_per_rad,
            "x_m": approach["x_m"] + moved * math.cos(heading),
            "y_m": approach["y_m"] + moved * math.sin(heading),
            "heading_rad": np.full(n + 1, heading),
            "lift_cylinder_m": np.full(n + 1, CARRY_LIFT_CYLINDER_M),
            "tip_x_m": part["x_m"],
            "tip_z_m": part["z_m"],
            "bucket_angle_rad": part["angle_rad"],
            "bucket_speed_m_s": np.full(n + 1, 0.1),
            "bucket_rate_rad_s": rate,
            "fill_area_m2": part["fill_m2"],
        }
        if k == 1:
            columns["bucket_speed_m_s"][-1] = 0.0
            columns["bucket_rate_rad_s"][-1] = 0.0
        for name, values in columns.items():
            states[:, index[name]] = values
        controls = np.zeros((n, model.control_count))
        controls[:, model.control_names.index("fuel_injection_mg_per_cycle")] = 60.0
        out.append(StageValues(states=states, controls=controls, duration_s=duration))
    dug = out[-1].states[-1]
    leave = {name: float(dug[i]) for name, i in index.items()}
    leave.update(final_drive_speed_rad_s=0.0, engine_speed_rad_s=120.0)
    return out, leave


def _transport_loaded(
    stages: Sequence[Stage],
    leave: dict[str, float],
    ends: Sequence[Mapping[str, EndValue]],
    where: CycleLayout,
    profile: PileProfile,
) -> tuple[list[StageValues], dict[str, float]]:
    """A V from where the dig ended to the dump pose, the bucket's digging states held."""
    index = {name: i for i, name in enumerate(stages[0].model.state_names)}
    dump = {**leave, **_pinned(ends[-1])}
    back = v_stage_guess(list(stages), leave, dump, min_leg_m=GUESS_MIN_LEG_M)
    for values in back:
        for name in ("tip_x_m", "tip_z_m", "bucket_angle_rad", "fill_area_m2"):
            values.states[:, index[name]] = leave[name]
    return back, dump


PHASE_GUESSES: dict[CyclePhase, PhaseGuess] = {
    CyclePhase.TRANSPORT_EMPTY: _transport_empty,
    CyclePhase.BUCKET_LOADING: _bucket_loading,
    CyclePhase.TRANSPORT_LOADED: _transport_loaded,
}


def initial_guess(
    stages: list[Stage],
    start: dict[str, float],
    ends: list[dict[str, EndValue]],
    where: CycleLayout,
    profile: PileProfile,
) -> list[StageValues]:
    """A geometric cycle: each phase's guess (PHASE_GUESSES) from where the previous one's ended."""
    out: list[StageValues] = []
    state = start
    for phase in PHASES:
        part = phase_stages(phase)
        values, state = PHASE_GUESSES[phase](stages[part], state, ends[part], where, profile)
        out += values
    return out


def cut_area_m2(profile: PileProfile, x_m: np.ndarray, z_m: np.ndarray) -> np.ndarray:
    """Cumulative cross-section a tip path cuts below the pile's surface (trapezoids of max(h - z, 0) over x)."""
    depth = np.maximum(np.asarray(profile.height_m(x_m), dtype=float) - z_m, 0.0)
    return np.concatenate([[0.0], np.cumsum(0.5 * (depth[1:] + depth[:-1]) * np.diff(x_m))])


def _crowd_path(
    machine: MachineParams, profile: PileProfile, required_area_m2: float
) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray]]:
    """A guessed dig for the linkage-coupled stages: (driving in, standing), each with the tip's x, z,
    pitch and fill and the machine's travel. Driving in, the bucket lies flat on the ground until its
    edge has cut ~10 % more than the payload's cross-section; standing, it curls up to the surface
    within the rack-back stop. The tip is where the linkage puts it: travel + reach(z, p) - reach(0, 0).
    (Riding the edge a fixed depth below the surface instead climbed steep piles past the reach fit's
    2 m and left a 3.7 t silty-sand cycle unsolved in 500 iterations.)"""
    reach, stop = tip_reach_polynomial(machine), rack_back_limit(machine)
    start_reach = float(reach(0.0, 0.0))
    x = np.linspace(0.0, machine.geometry.bucket_reach_m, 801)
    cut = cut_area_m2(profile, x, np.zeros_like(x))
    # Within the reach, or the whole reach when the pile holds less than 10 % over the payload there (a low
    # dome's face: check_cycle_scenario lets any pile through that holds the payload itself).
    end = min(max(int(np.searchsorted(cut, 1.1 * required_area_m2)), 10), x.size - 1)
    flat = np.zeros(end + 1)
    driving = {"x_m": x[: end + 1], "z_m": flat, "angle_rad": flat, "fill_m2": cut[: end + 1], "moved_m": x[: end + 1]}
    moved = np.full(50, x[end])
    end_z = 0.0
    for _ in range(20):  # where the curled tip meets the surface
        end_pitch = min(CURL_PITCH_RAD, 0.9 * float(stop(end_z)))
        end_z = float(profile.height_m(moved[-1] + float(reach(end_z, end_pitch)) - start_reach))
    z = np.linspace(0.0, end_z, 50)
    pitch = np.maximum.accumulate(np.clip(np.minimum(np.linspace(0.0, CURL_PITCH_RAD, 50), 0.9 * stop(z)), 0.0, None))
    x_curl = moved + reach(z, pitch) - start_reach
    standing = {
        "x_m": x_curl,
        "z_m": z,
        "angle_rad": pitch,
        "fill_m2": float(cut[end]) + cut_area_m2(profile, x_curl, z),
        "moved_m": moved,
    }
    return driving, standing
