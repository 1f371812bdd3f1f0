"""A received plan driven on the reduced-order model through the existing simulator (the vehicle's stand-in)."""

from __future__ import annotations

import numpy as np

from tests.bridge.transfer_harness import reference_trajectory
from worksite_engine.bridge.plan_drive import drive_plan, setpoint_profile, trace_sample
from worksite_engine.bridge.setpoints import reconstruct, resample
from worksite_engine.vehicle.bucket_pose import bucket_pitch_rad
from worksite_engine.vehicle.params import load_machine


def test_the_operator_follows_the_reference_cycle_on_the_reduced_model() -> None:
    machine = load_machine("reference-midsize")
    setpoints = resample(reference_trajectory(), 10)
    profile = setpoint_profile(machine, setpoints, 10)
    # The tilt reference reproduces the plan's bucket angle through the linkage.
    pitch = [
        bucket_pitch_rad(machine, lift, tilt)
        for lift, tilt in zip(profile.lift_cylinder_m, profile.tilt_cylinder_m, strict=True)
    ]
    assert np.max(np.abs(np.array(pitch) - [sp.bucket_angle_rad for sp in setpoints])) < 1e-3
    trace = drive_plan(machine, setpoints, 10)
    assert abs(trace.t_s[-1] - setpoints[-1].sample_index / 10) < 0.05
    plan = reconstruct(setpoints, 10, trace.t_s)
    position_error = np.hypot(trace.signal("x_m") - plan["x_m"], trace.signal("y_m") - plan["y_m"])
    # Measured in this session: RMS 0.27 m, worst 0.68 m (the operator's loops, not the optimizer's controls);
    # the bounds guard against a regression, they are not the reconstruction limits.
    assert np.sqrt(np.mean(position_error**2)) < 0.4 and position_error.max() < 1.2
    assert np.max(np.abs(np.unwrap(trace.signal("heading_rad")) - plan["heading_rad"])) < 0.3
    assert trace.signal("fuel_g")[-1] > 10.0
    end = trace_sample(trace, machine, 1e9)
    assert end["fuel_rate_l_h"] >= 0.0 and abs(end["x_m"] - setpoints[-1].x_m) < 1.0
