"""Machine-model parameters: frozen dataclasses loaded from ``models/*.toml``.

One TOML file per machine model. Each section of the file maps onto one
dataclass below and each key onto one field, in SI units named in the key.
Every field declares its physical range next to it; loading refuses a missing,
unknown, non-numeric or out-of-range value with a message naming the file and
the field (``reference-midsize.toml: engine.indicated_efficiency = 1.2 ...``).

Derived quantities (the Kotwicki coefficients in N*m/(rad/s)^2, the vehicle
inertia referred to the final drive) are properties, so they cannot drift from
the values they derive from.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache
from pathlib import Path
from typing import Any

from worksite_engine.errors import MachineModelError, UnknownMachineError
from worksite_engine.vehicle.linkage import LinkageParams, check_linkage
from worksite_engine.vehicle.param_fields import _array, _positive, _range, read_parameter_file
from worksite_engine.vehicle.steering import SteeringParams

MODELS_DIR = Path(__file__).with_name("models")


@dataclass(frozen=True)
class MassParams:
    operating_mass_kg: float = _positive(200_000.0)
    bucket_mass_kg: float = _positive(20_000.0)
    rated_payload_kg: float = _positive(50_000.0)


@dataclass(frozen=True)
class GeometryParams:
    wheelbase_m: float = _positive(10.0)
    tyre_loaded_radius_m: float = _positive(3.0)
    # The digging model's bucket (report eq. 65-69, 112-117): cutting-edge width, tip radius about
    # the bucket pivot (the report's R), and how far ahead of the vehicle's reference point (the
    # x, y the transport model moves) the tip touches the ground with the bucket flat.
    bucket_width_m: float = _positive(6.0)
    bucket_tip_radius_m: float = _positive(4.0)
    bucket_reach_m: float = _positive(15.0)


@dataclass(frozen=True)
class EngineParams:
    cylinder_count: float = _range(1.0, 20.0)
    displacement_m3: float = _positive(0.1)
    low_idle_speed_rad_s: float = _positive(500.0)
    high_idle_speed_rad_s: float = _positive(500.0)
    # Lowest engine speed a plan may use (the default lower engine-speed bound of a scenario).
    min_operating_speed_rad_s: float = _positive(500.0)
    indicated_efficiency: float = _range(0.0, 1.0, low_open=True)
    fuel_lower_heating_value_j_kg: float = _positive(1.0e8)
    max_fuel_injection_mg_per_cycle: float = _positive(1000.0)
    # Friction mean effective pressure FMEP = c2*w^2 + c1*w + c0 in bar (eq. 32).
    friction_c2_bar_per_rad_s2: float = _range(0.0, 1.0)
    friction_c1_bar_per_rad_s: float = _range(0.0, 1.0)
    friction_c0_bar: float = _range(0.0, 10.0)
    lumped_inertia_kg_m2: float = _positive(100.0)
    brake_pump_torque_n_m: float = _range(0.0, 1000.0)


@dataclass(frozen=True)
class TorqueConverterParams:
    """Kotwicki form, dimensionless, scaled by rho * D^5 (see the TOML comments)."""

    diameter_m: float = _positive(2.0)
    oil_density_kg_m3: float = _range(500.0, 1200.0)
    coupling_speed_ratio: float = _range(0.5, 1.0, low_open=True)
    # Dimensionless capacity coefficients pi_k: T = rho*D^5*(pi0*wp^2 + pi1*wp*wt + pi2*wt^2).
    pump_converter_0: float = _range(0.0, 1.0, low_open=True)
    pump_converter_1: float = _range(-1.0, 1.0)
    pump_converter_2: float = _range(-1.0, 1.0)
    turbine_converter_0: float = _range(0.0, 1.0, low_open=True)
    turbine_converter_1: float = _range(-1.0, 1.0)
    turbine_converter_2: float = _range(-1.0, 1.0)
    coupling_0: float = _range(0.0, 1.0, low_open=True)
    coupling_1: float = _range(-1.0, 1.0)
    coupling_2: float = _range(-1.0, 1.0)
    # K-factor method (eq. 5): speed ratio -> K = w_p / sqrt(T_p) in (rad/s)/sqrt(N*m), and torque ratio.
    k_factor_speed_ratios: tuple[float, ...] = _array(0.0, 1.0, increasing=True)
    k_factor_rad_s_per_sqrt_n_m: tuple[float, ...] = _array(0.0, 1000.0, low_open=True)
    k_factor_torque_ratios: tuple[float, ...] = _array(0.0, 10.0)

    @property
    def capacity_scale_kg_m2(self) -> float:
        """rho * D^5: the similarity scaling of a hydrodynamic converter's torque."""
        return self.oil_density_kg_m3 * self.diameter_m**5

    def coefficients_n_m_per_rad_s2(self, name: str) -> tuple[float, float, float]:
        """Kotwicki coefficients (c0, c1, c2) in N*m/(rad/s)^2 for ``pump_converter`` etc."""
        scale = self.capacity_scale_kg_m2
        return tuple(scale * getattr(self, f"{name}_{k}") for k in range(3))  # type: ignore[return-value]

    @property
    def stall_torque_ratio(self) -> float:
        return self.turbine_converter_0 / self.pump_converter_0


@dataclass(frozen=True)
class DrivelineParams:
    turbine_to_final_drive_ratio: float = _positive(20.0)
    final_drive_ratio: float = _positive(100.0)
    driveshaft_inertia_kg_m2: float = _range(0.0, 100.0)
    wheel_inertia_total_kg_m2: float = _range(0.0, 10_000.0)
    rolling_resistance_coefficient: float = _range(0.0, 0.5)
    # Brake torque plans may use, at the final-drive input shaft (u_b of eq. 37): the optimizer's bound.
    service_brake_max_torque_n_m: float = _positive(1.0e6)
    # What the service brakes can actually hold, at the same shaft: the simulation models' full pedal.
    service_brake_capacity_n_m: float = _positive(1.0e6)


@dataclass(frozen=True)
class EngineMapParams:
    """Full-load torque curve and governors from which the engine map (throttle, speed) -> torque is built."""

    full_load_speeds_rad_s: tuple[float, ...] = _array(0.0, 500.0, low_open=True, increasing=True)
    full_load_torques_n_m: tuple[float, ...] = _array(0.0, 20_000.0)
    # Below low idle the idle governor adds fuel, reaching full load this far below idle.
    idle_governor_droop_rad_s: float = _positive(100.0)
    # Viscous shaft friction b of eq. 1 (on top of the engine's FMEP friction).
    shaft_viscous_friction_n_m_s: float = _range(0.0, 10.0)


@dataclass(frozen=True)
class TransmissionParams:
    """Powershift transmission: gear ratios (turbine to final-drive input) and the shift schedule."""

    forward_gear_ratios: tuple[float, ...] = _array(0.0, 20.0, low_open=True)
    reverse_gear_ratios: tuple[float, ...] = _array(0.0, 20.0, low_open=True)
    # Vehicle speed above which gear k shifts up to k+1 (one value per gear but the top), per direction.
    forward_upshift_speeds_m_s: tuple[float, ...] = _array(0.0, 50.0, low_open=True, increasing=True)
    reverse_upshift_speeds_m_s: tuple[float, ...] = _array(0.0, 50.0, low_open=True, increasing=True)
    # Vehicle speed below which gear k+1 shifts down to k.
    forward_downshift_speeds_m_s: tuple[float, ...] = _array(0.0, 50.0, low_open=True, increasing=True)
    reverse_downshift_speeds_m_s: tuple[float, ...] = _array(0.0, 50.0, low_open=True, increasing=True)
    # First-order time constant of the ratio change; 4 time constants settle a shift (report: ~0.5 s).
    shift_time_constant_s: float = _positive(5.0)
    # No new shift within this time of the last one (lock-out during shift transience).
    shift_lockout_s: float = _range(0.0, 10.0)


@dataclass(frozen=True)
class BodyParams:
    """Aerodynamic drag (eq. 7)."""

    drag_coefficient: float = _range(0.0, 3.0)
    frontal_area_m2: float = _positive(50.0)
    air_density_kg_m3: float = _range(0.5, 2.0)


@dataclass(frozen=True)
class MainPumpParams:
    """Load-sensing variable-displacement main pump (eq. 8-11)."""

    displacement_m3_per_rad: float = _positive(1.0e-3)
    mechanical_efficiency: float = _range(0.0, 1.0, low_open=True)
    volumetric_efficiency: float = _range(0.0, 1.0, low_open=True)
    load_sensing_margin_pa: float = _positive(1.0e7)
    # Pressure error over which the flow regulator swings from zero to full displacement.
    regulator_band_pa: float = _positive(1.0e7)
    # Pressure compensator: displacement falls to zero as outlet pressure reaches this.
    max_pressure_pa: float = _positive(1.0e8)
    outlet_volume_m3: float = _positive(1.0)
    # Effective bulk modulus of oil with hoses and entrained air.
    bulk_modulus_pa: float = _positive(1.0e10)
    # Standby pressure in the tank line (return filter, cooler).
    tank_pressure_pa: float = _range(0.0, 1.0e6)
    # Laminar leakage from the outlet to the case (and the LS line's bleed), per Pa of outlet pressure.
    leakage_m3_s_pa: float = _range(0.0, 1.0e-9)


@dataclass(frozen=True)
class PriorityValveParams:
    """Pilot-operated priority valve spool (eq. 12): steering (CF) first, excess (EF) to the work circuit."""

    spool_mass_kg: float = _positive(5.0)
    spool_area_m2: float = _positive(1.0e-2)
    viscous_damping_n_s_m: float = _range(0.0, 1.0e4)
    transient_flow_damping_n_s_m: float = _range(0.0, 1.0e4)
    steady_flow_stiffness_n_m: float = _range(0.0, 1.0e6)
    spring_stiffness_n_m: float = _positive(1.0e6)
    spring_preload_m: float = _positive(0.1)
    spool_stroke_m: float = _positive(0.1)
    # Stiffness of the end stops, the mechanical stop force F_nl of eq. 12.
    end_stop_stiffness_n_m: float = _positive(1.0e9)
    port_area_max_m2: float = _positive(1.0e-2)


@dataclass(frozen=True)
class WorkHydraulicsParams:
    """Lift and tilt valves (eq. 13) and cylinders (eq. 14-15)."""

    discharge_coefficient: float = _range(0.0, 1.0, low_open=True)
    oil_density_kg_m3: float = _range(500.0, 1200.0)
    lift_cylinder_count: float = _range(1.0, 4.0)
    lift_bore_m: float = _positive(1.0)
    lift_rod_m: float = _positive(1.0)
    lift_valve_area_max_m2: float = _positive(1.0e-2)
    tilt_bore_m: float = _positive(1.0)
    tilt_rod_m: float = _positive(1.0)
    tilt_valve_area_max_m2: float = _positive(1.0e-2)
    # Hose and end-of-stroke volume of each chamber.
    dead_volume_m3: float = _positive(0.1)
    piston_mass_kg: float = _positive(1000.0)
    coulomb_friction_n: float = _range(0.0, 1.0e5)
    viscous_friction_n_s_m: float = _range(0.0, 1.0e6)
    # Valve underlap area at neutral, as a fraction of the maximum: keeps chambers connected and smooth.
    valve_leakage_fraction: float = _range(0.0, 0.1)
    # End-of-stroke cushions: stiffness and damping of the stop a piston meets at either end.
    end_stop_stiffness_n_m: float = _positive(1.0e12)
    end_stop_damping_n_s_m: float = _range(0.0, 1.0e9)
    # Anti-cavitation check valves: make-up flow from tank per Pa a chamber falls below tank pressure.
    anti_cavitation_flow_gain_m3_s_pa: float = _positive(1.0e-3)


@dataclass(frozen=True)
class LiftParams:
    lift_system_efficiency: float = _range(0.0, 1.0, low_open=True)
    lift_linkage_ratio: float = _positive(20.0)
    lift_cylinder_stroke_m: float = _positive(5.0)


@dataclass(frozen=True)
class MachineParams:
    """All parameters of one machine model, SI units throughout."""

    model_id: str
    description: str
    source_file: str
    mass: MassParams
    geometry: GeometryParams
    engine: EngineParams
    torque_converter: TorqueConverterParams
    driveline: DrivelineParams
    lift: LiftParams
    engine_map: EngineMapParams
    transmission: TransmissionParams
    body: BodyParams
    main_pump: MainPumpParams
    priority_valve: PriorityValveParams
    work_hydraulics: WorkHydraulicsParams
    linkage: LinkageParams
    steering: SteeringParams

    def vehicle_mass_kg(self, payload_kg: float) -> float:
        return self.mass.operating_mass_kg + payload_kg

    @property
    def wheel_radius_per_final_drive_m(self) -> float:
        """R_wh / k_f: vehicle speed per final-drive speed (m per rad)."""
        return self.geometry.tyre_loaded_radius_m / self.driveline.final_drive_ratio


SECTIONS: dict[str, type] = {
    "mass": MassParams,
    "geometry": GeometryParams,
    "engine": EngineParams,
    "torque_converter": TorqueConverterParams,
    "driveline": DrivelineParams,
    "lift": LiftParams,
    "engine_map": EngineMapParams,
    "transmission": TransmissionParams,
    "body": BodyParams,
    "main_pump": MainPumpParams,
    "priority_valve": PriorityValveParams,
    "work_hydraulics": WorkHydraulicsParams,
    "linkage": LinkageParams,
    "steering": SteeringParams,
}


def _check_consistency(file_name: str, params: MachineParams) -> None:
    """Relations between fields that single-field ranges cannot express."""
    e, tc = params.engine, params.torque_converter
    if e.high_idle_speed_rad_s <= e.low_idle_speed_rad_s:
        raise MachineModelError(f"{file_name}: engine.high_idle_speed_rad_s must exceed engine.low_idle_speed_rad_s")
    creep_n_m = (
        params.driveline.turbine_to_final_drive_ratio
        * tc.coefficients_n_m_per_rad_s2("turbine_converter")[0]
        * e.min_operating_speed_rad_s**2
    )
    first_gear = params.transmission.forward_gear_ratios[0]
    first_gear_creep_n_m = (
        first_gear * tc.coefficients_n_m_per_rad_s2("turbine_converter")[0] * e.low_idle_speed_rad_s**2
    )
    if params.driveline.service_brake_capacity_n_m <= first_gear_creep_n_m:
        raise MachineModelError(
            f"{file_name}: driveline.service_brake_capacity_n_m = {params.driveline.service_brake_capacity_n_m:g} "
            f"cannot hold the machine at idle in first gear: the converter pushes with {first_gear_creep_n_m:.0f} N*m"
        )
    if params.driveline.service_brake_max_torque_n_m <= creep_n_m:
        raise MachineModelError(
            f"{file_name}: driveline.service_brake_max_torque_n_m = "
            f"{params.driveline.service_brake_max_torque_n_m:g} cannot hold the machine still: in gear at "
            f"engine.min_operating_speed_rad_s the converter pushes with {creep_n_m:.0f} N*m at the final drive"
        )
    _check_same_length(
        file_name,
        "torque_converter",
        ("k_factor_speed_ratios", "k_factor_rad_s_per_sqrt_n_m", "k_factor_torque_ratios"),
        tc,
    )
    _check_same_length(file_name, "engine_map", ("full_load_speeds_rad_s", "full_load_torques_n_m"), params.engine_map)
    gears = params.transmission
    for direction in ("forward", "reverse"):
        ratios = getattr(gears, f"{direction}_gear_ratios")
        if any(b >= a for a, b in zip(ratios, ratios[1:], strict=False)):
            raise MachineModelError(f"{file_name}: transmission.{direction}_gear_ratios must fall from gear 1 upwards")
        shifts = len(ratios) - 1
        up, down = (
            getattr(gears, f"{direction}_upshift_speeds_m_s"),
            getattr(gears, f"{direction}_downshift_speeds_m_s"),
        )
        for name, table in (("upshift", up), ("downshift", down)):
            if len(table) != shifts:
                raise MachineModelError(
                    f"{file_name}: transmission.{direction}_{name}_speeds_m_s needs one value per "
                    f"{direction} gear but the top ({shifts})"
                )
        if any(d >= u for d, u in zip(down, up, strict=True)):
            raise MachineModelError(
                f"{file_name}: each {direction} downshift speed must be below the matching upshift speed"
            )
    link = params.linkage
    stroke = link.lift_cylinder_max_length_m - link.lift_cylinder_min_length_m
    if abs(stroke - params.lift.lift_cylinder_stroke_m) > 1e-6:
        raise MachineModelError(
            f"{file_name}: linkage lift-cylinder lengths give a {stroke:.3f} m stroke, but "
            f"lift.lift_cylinder_stroke_m is {params.lift.lift_cylinder_stroke_m:g}"
        )
    if abs(link.bucket_mass_kg - params.mass.bucket_mass_kg) > 1e-6:
        raise MachineModelError(f"{file_name}: linkage.bucket_mass_kg must equal mass.bucket_mass_kg")
    check_linkage(link, file_name)
    work = params.work_hydraulics
    if work.lift_rod_m >= work.lift_bore_m or work.tilt_rod_m >= work.tilt_bore_m:
        raise MachineModelError(f"{file_name}: work_hydraulics rod diameters must be smaller than the bores")
    pump = tc.coefficients_n_m_per_rad_s2("pump_converter")
    turbine = tc.coefficients_n_m_per_rad_s2("turbine_converter")
    coupling = tc.coefficients_n_m_per_rad_s2("coupling")
    s = tc.coupling_speed_ratio
    at = lambda c: c[0] + c[1] * s + c[2] * s * s  # noqa: E731 - torque per wp^2 at ratio s
    if abs(at(pump) - at(turbine)) > 0.02 * at(pump) or abs(at(pump) - at(coupling)) > 0.02 * at(pump):
        raise MachineModelError(
            f"{file_name}: torque_converter coefficients must meet at coupling_speed_ratio "
            f"(torque ratio 1, pump = turbine = coupling torque within 2 %)"
        )


def _check_same_length(file_name: str, section: str, names: tuple[str, ...], params: Any) -> None:
    lengths = {len(getattr(params, name)) for name in names}
    if len(lengths) != 1:
        raise MachineModelError(f"{file_name}: {section}.{', '.join(names)} must have the same length")


def load_machine_file(path: Path) -> MachineParams:
    """Load and validate one machine-model TOML file."""
    file_name = path.name
    document, sections = read_parameter_file(path, SECTIONS, MachineModelError, header_sections=("machine",))
    header = document.get("machine")
    if not isinstance(header, dict) or not isinstance(header.get("model_id"), str):
        raise MachineModelError(f"{file_name}: machine.model_id is missing")
    params = MachineParams(
        model_id=header["model_id"],
        description=str(header.get("description", "")),
        source_file=str(path),
        **sections,
    )
    if params.model_id != path.stem:
        raise MachineModelError(f"{file_name}: machine.model_id {params.model_id!r} must match the file name")
    _check_consistency(file_name, params)
    return params


def available_machines() -> list[str]:
    return sorted(p.stem for p in MODELS_DIR.glob("*.toml"))


def require_known_machine(model_id: str, field: str | None = None) -> None:
    """Refuse a model id with no parameter file, naming the known ones and the request ``field`` at fault."""
    known = available_machines()
    if model_id not in known:
        raise UnknownMachineError(
            f"unknown machine model {model_id!r}; available models are: {', '.join(known)}", field=field
        )


@cache
def load_machine(model_id: str) -> MachineParams:
    """Load a bundled machine model by id, e.g. ``reference-midsize``."""
    require_known_machine(model_id)
    return load_machine_file(MODELS_DIR / f"{model_id}.toml")
