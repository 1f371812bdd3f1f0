"""What a cycle scenario fixes before any stage is built: the machine on its ground, the pile (profile,
resistance, material) and the layout (the pile's frame, the approach pose, the fill area needed), and
the site's position bounds.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from functools import cache

import numpy as np

from api_schemas.cycle_scenario import CycleScenario
from worksite_engine.errors import ScenarioError
from worksite_engine.optimal_control.scenario_bounds import position_bounds
from worksite_engine.optimal_control.stage import Interval
from worksite_engine.soil.errors import SoilInputError
from worksite_engine.soil.materials import load_material
from worksite_engine.soil.pile_profiles import PileProfile, pile_profile_from_spec
from worksite_engine.soil.resistance import PileResistance, pile_resistance
from worksite_engine.vehicle.loading_cycle_model import PileSetting
from worksite_engine.vehicle.params import MachineParams, load_machine

# The bucket's cutting face at entry, for the FEE: 45 deg above the horizontal with the floor level
# (a GP bucket's back-wall-to-edge chord is 40-50 deg); see docs/model-decisions.md.
FEE_RAKE_ANGLE_RAD = math.pi / 4


@dataclass(frozen=True)
class CycleLayout:
    """Where the scene puts the machine: the pile frame, the approach pose, the fill area needed."""

    pile_x_m: float
    pile_y_m: float
    pile_heading_rad: float
    approach_x_m: float
    approach_y_m: float
    required_fill_area_m2: float


def pile_profile(scenario: CycleScenario) -> PileProfile:
    try:
        return pile_profile_from_spec(scenario.pile.profile_spec())
    except SoilInputError as exc:
        raise ScenarioError(f"pile: {exc}") from exc


def pile_heights_m(scenario: CycleScenario, depths_m: np.ndarray) -> np.ndarray:
    """The scenario's pile surface height (m) at ``depths_m`` into the pile from its toe."""
    return np.asarray(pile_profile(scenario).height_m(depths_m), dtype=float)


def pile_setting(scenario: CycleScenario, machine: MachineParams) -> PileSetting:
    """The pile's profile, resistance and bulk density, refusing with a sentence what the soil model cannot take."""
    try:
        resistance, bulk_density = _resistance(scenario.material, scenario.moisture, scenario.resistance, machine)
    except SoilInputError as exc:
        raise ScenarioError(str(exc)) from exc
    return PileSetting(pile_profile(scenario), resistance, bulk_density)


@cache
def _resistance(material_id: str, moisture: str, model: str, machine: MachineParams) -> tuple[PileResistance, float]:
    """The pile's resistance and the material's bulk density, kg/m^3, memoized: the FEE fit costs about
    20 ms, which a warm re-solve of the same pile should not pay again."""
    material = load_material(material_id, moisture)
    resistance = pile_resistance(
        model, material=material, width_m=machine.geometry.bucket_width_m, rake_angle_rad=FEE_RAKE_ANGLE_RAD
    )
    return resistance, material.bulk_density_kg_m3


def layout(scenario: CycleScenario, machine: MachineParams, setting: PileSetting) -> CycleLayout:
    """The pile frame, the approach pose a bucket's reach short of the toe, and the fill area the payload needs."""
    heading = scenario.pile.heading_rad
    reach = machine.geometry.bucket_reach_m
    area = scenario.payload_kg / (setting.bulk_density_kg_m3 * machine.geometry.bucket_width_m)
    return CycleLayout(
        pile_x_m=scenario.pile.x_m,
        pile_y_m=scenario.pile.y_m,
        pile_heading_rad=heading,
        approach_x_m=scenario.pile.x_m - reach * math.cos(heading),
        approach_y_m=scenario.pile.y_m - reach * math.sin(heading),
        required_fill_area_m2=area,
    )


def scenario_machine(scenario: CycleScenario) -> MachineParams:
    """The scenario's machine, on the scenario's ground (its rolling resistance, where it gives one)."""
    machine = load_machine(scenario.machine)
    if scenario.rolling_resistance is None:
        return machine
    ground = dataclasses.replace(machine.driveline, rolling_resistance_coefficient=scenario.rolling_resistance)
    return dataclasses.replace(machine, driveline=ground)


def site_bounds(scenario: CycleScenario) -> tuple[Interval, Interval]:
    """The position bounds: as given, or (null) POSITION_MARGIN_M around the pile and the dump."""
    points = ((scenario.pile.x_m, scenario.pile.y_m), (scenario.dump.x_m, scenario.dump.y_m))
    return position_bounds(scenario.bounds.x_m, scenario.bounds.y_m, points)
