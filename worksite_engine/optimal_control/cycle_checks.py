"""Refusing, with a sentence, loading cycles that are impossible before any solve."""

from __future__ import annotations

import math

import numpy as np

from api_schemas.cycle_scenario import CycleScenario
from worksite_engine.errors import ScenarioError
from worksite_engine.optimal_control.cycle_scene import CycleLayout, layout, pile_setting, scenario_machine, site_bounds
from worksite_engine.optimal_control.cycle_stages import (
    FORWARD_FINAL_DRIVE_RAD_S,
    MAX_FILL_AREA_M2,
    REVERSE_FINAL_DRIVE_RAD_S,
)
from worksite_engine.optimal_control.reachability import (
    Leg,
    MotionLimits,
    PlanarPose,
    check_reachable,
    min_turning_radius_m,
)
from worksite_engine.optimal_control.scenario_bounds import interval_from_bound
from worksite_engine.optimal_control.stage import Interval
from worksite_engine.soil.pile_profiles import PileProfile
from worksite_engine.vehicle.loading_cycle_model import PileSetting
from worksite_engine.vehicle.params import MachineParams


def check_cycle_scenario(scenario: CycleScenario) -> tuple[MachineParams, PileSetting, CycleLayout]:
    """Refuse, with a sentence, cycles that are impossible before any solve."""
    machine = scenario_machine(scenario)
    setting = pile_setting(scenario, machine)
    where = layout(scenario, machine, setting)
    rated = machine.mass.rated_payload_kg
    if scenario.payload_kg > rated:
        raise ScenarioError(
            f"payload {scenario.payload_kg:g} kg is more than the bucket of {machine.model_id} holds "
            f"({rated:g} kg rated); split the load or choose a larger machine"
        )
    if where.required_fill_area_m2 > MAX_FILL_AREA_M2:
        raise ScenarioError(
            f"payload {scenario.payload_kg:g} kg of {scenario.material} needs a cross-section of "
            f"{where.required_fill_area_m2:.2f} m^2 across the {machine.geometry.bucket_width_m:g} m bucket, more than "
            f"its {MAX_FILL_AREA_M2:g} m^2; lower the payload"
        )
    # The bucket must be able to cut the needed area out of the pile within its reach.
    reachable = _fill_area_within_m2(setting.profile, machine.geometry.bucket_reach_m)
    if reachable < where.required_fill_area_m2:
        raise ScenarioError(
            f"the pile's cross-section within the bucket's reach ({machine.geometry.bucket_reach_m:g} m into it) is "
            f"{reachable:.2f} m^2, less than the {where.required_fill_area_m2:.2f} m^2 the payload needs; "
            "the pile is too small for this payload"
        )
    x_bounds, y_bounds = site_bounds(scenario)
    for label, x, y in (
        ("dump", scenario.dump.x_m, scenario.dump.y_m),
        ("pile approach", where.approach_x_m, where.approach_y_m),
    ):
        if not (x_bounds[0] <= x <= x_bounds[1] and y_bounds[0] <= y <= y_bounds[1]):
            raise ScenarioError(
                f"the {label} point ({x:.1f}, {y:.1f}) m is outside the site bounds; widen bounds.x_m / bounds.y_m"
            )
    if math.hypot(scenario.dump.x_m - where.approach_x_m, scenario.dump.y_m - where.approach_y_m) < 2.0:
        raise ScenarioError("the dump pose is on top of the pile's approach; move the truck away from the pile")
    _check_transport_reach(scenario, machine, where, (x_bounds, y_bounds))
    return machine, setting, where


def _check_transport_reach(
    scenario: CycleScenario, machine: MachineParams, where: CycleLayout, box: tuple[Interval, Interval]
) -> None:
    """Both Vs of the cycle (dump to the pile's approach, approach to the dump) pass the reachability check."""
    longest_s = interval_from_bound(scenario.bounds.transport_stage_duration_s)[1]
    top_speed_m_s = FORWARD_FINAL_DRIVE_RAD_S[1] * machine.wheel_radius_per_final_drive_m
    reverse_speed_m_s = -REVERSE_FINAL_DRIVE_RAD_S[0] * machine.wheel_radius_per_final_drive_m
    limits = MotionLimits(
        min_turning_radius_m(machine.geometry.wheelbase_m, machine.steering.max_articulation_angle_rad),
        (Leg("reverse", longest_s, reverse_speed_m_s), Leg("forward", longest_s, top_speed_m_s)),
        *box,
    )
    dump = PlanarPose(scenario.dump.x_m, scenario.dump.y_m, scenario.dump.heading_rad)
    approach = PlanarPose(where.approach_x_m, where.approach_y_m, where.pile_heading_rad)
    check_reachable(dump, approach, limits, label="pile's approach pose")
    check_reachable(approach, dump, limits, label="dump pose")


def _fill_area_within_m2(profile: PileProfile, depth_m: float) -> float:
    x = np.linspace(0.0, depth_m, 400)
    heights = np.asarray(profile.height_m(x), dtype=float)
    return float(np.sum(0.5 * (heights[1:] + heights[:-1]) * np.diff(x)))
