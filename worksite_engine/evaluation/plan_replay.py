"""What every replay of an optimizer's plan on the full-order model shares (decision #37).

The plan's fuelling and braking become the operator's pedal feed-forward: fuel over the
full-load fuel at that engine speed, brake torque over the brakes' capacity. The plan's own
engine speed stands in for the operator's engine-speed estimate (only the tracking error is read
from it: with pedals given, the operator does not chase it).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from worksite_engine.baseline.engine_speed import EngineSpeedEstimate
from worksite_engine.vehicle.machine_simulation import MachineTrace
from worksite_engine.vehicle.params import MachineParams
from worksite_engine.vehicle.powertrain import full_load_fuel_mg_per_cycle


def plan_pedals(machine: MachineParams, trajectory: Mapping[str, Any]) -> tuple[np.ndarray, np.ndarray]:
    """(throttle, brake), each 0-1, on the plan's own time grid."""
    speed = np.asarray(trajectory["engine_speed_rad_s"], dtype=float)
    full_fuel = np.maximum(full_load_fuel_mg_per_cycle(machine.engine, machine.engine_map, speed), 1e-6)
    throttle = np.clip(np.asarray(trajectory["fuel_injection_mg_per_cycle"], dtype=float) / full_fuel, 0.0, 1.0)
    brake = np.asarray(trajectory["brake_torque_n_m"], dtype=float) / machine.driveline.service_brake_capacity_n_m
    return throttle, brake


def plan_engine_speed(trajectory: Mapping[str, Any]) -> EngineSpeedEstimate:
    """The plan's engine speed as the operator's estimate (its branches are not known: zeros)."""
    w = np.asarray(trajectory["engine_speed_rad_s"], dtype=float)
    zeros = np.zeros_like(w)
    return EngineSpeedEstimate(w, w, zeros, zeros, zeros, zeros, zeros)


def state_at(trace: MachineTrace, t_s: float) -> dict[str, float]:
    """The recorded machine state at the first record at or after ``t_s``."""
    k = int(np.searchsorted(trace.t_s, t_s))
    return {name: float(values[k]) for name, values in trace.states.items()}
