"""The soil material library: properties by soil class, loaded from ``materials.toml``.

One ``[materials.<id>]`` table per USCS class holds the loose pile material's
dry densities and its moist-state strength (cohesion, internal friction,
soil-tool friction, adhesion), each value with its source in the file. Loading
refuses a missing, unknown, non-numeric or out-of-range value naming the file
and the field. :func:`load_material` applies a moisture state
(:mod:`worksite_engine.soil.moisture`) and returns a frozen
:class:`SoilMaterial`, the input of the earthmoving equation.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass
from functools import cache
from pathlib import Path
from typing import Any

from worksite_engine.soil.errors import SoilInputError, UnknownMaterialError
from worksite_engine.soil.moisture import (
    MOISTURE_STATES,
    MoistureResponse,
    MoistureTable,
    water_content,
    wet_density_kg_m3,
)
from worksite_engine.soil.param_fields import number_in, parse_table, text_in
from worksite_engine.units import STANDARD_GRAVITY_M_S2

MATERIALS_FILE = Path(__file__).with_name("materials.toml")
BEHAVIOURS = ("granular", "cohesive")


@dataclass(frozen=True)
class MaterialParams:
    """One material as the file gives it: dry densities and moist-state strength."""

    material_id: str
    uscs: str = text_in()
    behaviour: str = text_in(*BEHAVIOURS)
    description: str = text_in()
    dry_loose_density_kg_m3: float = number_in(500.0, 2600.0)
    dry_bank_density_kg_m3: float = number_in(500.0, 2600.0)
    specific_gravity: float = number_in(2.3, 3.2)
    cohesion_pa: float = number_in(0.0, 500_000.0)
    friction_angle_rad: float = number_in(0.0, math.radians(60.0))
    soil_tool_friction_angle_rad: float = number_in(0.0, math.radians(60.0))
    adhesion_pa: float = number_in(0.0, 500_000.0)
    # Compacted volume in a fill per bank volume cut (1 - shrinkage); rock, which bulks, would exceed 1.
    compaction_factor: float = number_in(0.5, 1.5)

    def __post_init__(self) -> None:
        if self.dry_bank_density_kg_m3 < self.dry_loose_density_kg_m3:
            raise SoilInputError("dry_bank_density_kg_m3 is below dry_loose_density_kg_m3: loose soil cannot be denser")
        if self.dry_bank_density_kg_m3 >= self.specific_gravity * 1000.0:
            raise SoilInputError("dry_bank_density_kg_m3 leaves no voids: it must be below specific_gravity * 1000")
        if self.soil_tool_friction_angle_rad > self.friction_angle_rad:
            raise SoilInputError(
                "soil_tool_friction_angle_rad exceeds friction_angle_rad: soil would shear before sliding on steel"
            )
        if self.adhesion_pa > self.cohesion_pa:
            raise SoilInputError("adhesion_pa exceeds cohesion_pa: the soil would fail before it slid on the tool")


@dataclass(frozen=True)
class SoilMaterial:
    """A soil at a moisture state: what the earthmoving equation needs.

    Attributes
    ----------
    material_id, uscs, behaviour, description : str
        Library id, USCS class(es), ``granular`` or ``cohesive``, and a sentence.
    moisture_state : str
        ``dry``, ``moist``, ``wet``, ``saturated``, or ``custom`` for a numeric S_r.
    degree_of_saturation : float
        Fraction of the voids filled with water (-).
    bulk_density_kg_m3 : float
        Loose (pile, in-bucket) density with its water, kg/m^3.
    bank_density_kg_m3 : float
        In-situ density with the same degree of saturation, kg/m^3.
    dry_loose_density_kg_m3 : float
        Loose density of the solids alone, kg/m^3.
    specific_gravity : float
        Specific gravity of the solids (-).
    cohesion_pa : float
        Cohesion c (Pa).
    friction_angle_rad : float
        Internal friction angle phi (rad).
    soil_tool_friction_angle_rad : float
        Soil-steel friction angle delta (rad), at most phi.
    adhesion_pa : float
        Soil-steel adhesion c_a (Pa), at most c.
    compaction_factor : float
        Compacted volume in a fill per bank volume cut (-).
    """

    material_id: str
    uscs: str
    behaviour: str
    description: str
    moisture_state: str
    degree_of_saturation: float
    bulk_density_kg_m3: float
    bank_density_kg_m3: float
    dry_loose_density_kg_m3: float
    specific_gravity: float
    cohesion_pa: float
    friction_angle_rad: float
    soil_tool_friction_angle_rad: float
    adhesion_pa: float
    compaction_factor: float

    @property
    def unit_weight_n_m3(self) -> float:
        """Loose unit weight gamma = rho g (N/m^3)."""
        return self.bulk_density_kg_m3 * STANDARD_GRAVITY_M_S2

    @property
    def water_content(self) -> float:
        """Gravimetric water content, mass of water per mass of solids (-)."""
        return water_content(self.dry_loose_density_kg_m3, self.specific_gravity, self.degree_of_saturation)

    @property
    def swell_factor(self) -> float:
        """Bank over loose density: loose volume per bank volume (-)."""
        return self.bank_density_kg_m3 / self.bulk_density_kg_m3


@dataclass(frozen=True)
class MaterialLibrary:
    """Every material of one file, in file order, and the file's moisture table."""

    source_file: str
    materials: tuple[MaterialParams, ...]
    moisture: MoistureTable

    def material_ids(self) -> tuple[str, ...]:
        return tuple(m.material_id for m in self.materials)

    def params(self, material_id: str) -> MaterialParams:
        """The file's values for one material; an unknown id is refused listing the known ones."""
        for material in self.materials:
            if material.material_id == material_id:
                return material
        raise UnknownMaterialError(
            f"unknown soil material {material_id!r}; known materials are {', '.join(self.material_ids())}"
        )

    def material(self, material_id: str, moisture: str | float = "moist") -> SoilMaterial:
        """One material at a moisture state (a state name or a degree of saturation in [0, 1])."""
        params = self.params(material_id)
        state, saturation = self.moisture.resolve(moisture)
        factor = self.moisture.cohesion_factor(params.behaviour, saturation)
        offset = self.moisture.friction_angle_offset_rad(params.behaviour, saturation)
        friction = max(params.friction_angle_rad + offset, 0.0)
        return SoilMaterial(
            material_id=params.material_id,
            uscs=params.uscs,
            behaviour=params.behaviour,
            description=params.description,
            moisture_state=state,
            degree_of_saturation=saturation,
            bulk_density_kg_m3=wet_density_kg_m3(params.dry_loose_density_kg_m3, params.specific_gravity, saturation),
            bank_density_kg_m3=wet_density_kg_m3(params.dry_bank_density_kg_m3, params.specific_gravity, saturation),
            dry_loose_density_kg_m3=params.dry_loose_density_kg_m3,
            specific_gravity=params.specific_gravity,
            cohesion_pa=params.cohesion_pa * factor,
            friction_angle_rad=friction,
            # Same offset as phi, and never above phi: steel cannot grip better than the soil shears.
            soil_tool_friction_angle_rad=min(max(params.soil_tool_friction_angle_rad + offset, 0.0), friction),
            adhesion_pa=params.adhesion_pa * factor,
            compaction_factor=params.compaction_factor,
        )


def _moisture_table(file_name: str, table: Any) -> MoistureTable:
    if not isinstance(table, dict):
        raise SoilInputError(f"{file_name}: [moisture] must be a table")
    expected = {"degree_of_saturation", *BEHAVIOURS}
    unknown = sorted(set(table) - expected)
    if unknown:
        raise SoilInputError(f"{file_name}: moisture.{unknown[0]} is not known; expected {', '.join(sorted(expected))}")
    missing = sorted(expected - set(table))
    if missing:
        raise SoilInputError(f"{file_name}: moisture.{missing[0]} is missing")
    raw = table["degree_of_saturation"]
    if not isinstance(raw, list) or any(isinstance(v, bool) or not isinstance(v, int | float) for v in raw):
        raise SoilInputError(f"{file_name}: moisture.degree_of_saturation must be a list of numbers")
    responses = {
        behaviour: parse_table(file_name, f"moisture.{behaviour}", MoistureResponse, table[behaviour], SoilInputError)
        for behaviour in BEHAVIOURS
    }
    try:
        return MoistureTable(degree_of_saturation=tuple(float(v) for v in raw), responses=responses)
    except SoilInputError as exc:
        raise SoilInputError(f"{file_name}: moisture.{exc}") from exc


def load_material_library(path: Path | str = MATERIALS_FILE) -> MaterialLibrary:
    """Read and validate a material file (the bundled ``materials.toml`` unless told otherwise)."""
    path = Path(path)
    file_name = path.name
    try:
        document = tomllib.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError as exc:
        raise SoilInputError(f"{file_name}: file not found at {path}") from exc
    except tomllib.TOMLDecodeError as exc:
        raise SoilInputError(f"{file_name}: not valid TOML ({exc})") from exc
    unknown = sorted(set(document) - {"moisture", "materials"})
    if unknown:
        raise SoilInputError(f"{file_name}: [{unknown[0]}] is not a known section; expected [moisture], [materials.*]")
    if "moisture" not in document:
        raise SoilInputError(f"{file_name}: section [moisture] is missing")
    materials_table = document.get("materials")
    if not isinstance(materials_table, dict) or not materials_table:
        raise SoilInputError(f"{file_name}: no [materials.<id>] tables")
    materials = tuple(
        parse_table(file_name, f"materials.{mid}", MaterialParams, table, SoilInputError, material_id=mid)
        for mid, table in materials_table.items()
    )
    return MaterialLibrary(
        source_file=str(path), materials=materials, moisture=_moisture_table(file_name, document["moisture"])
    )


@cache
def _bundled_library() -> MaterialLibrary:
    return load_material_library(MATERIALS_FILE)


def material_ids() -> tuple[str, ...]:
    """Ids of the bundled materials, in file order (gravel to fat clay)."""
    return _bundled_library().material_ids()


def load_material(material_id: str, moisture: str | float = "moist") -> SoilMaterial:
    """A bundled material at a moisture state.

    Parameters
    ----------
    material_id : str
        One of :func:`material_ids` (``gravel``, ``sand``, ``silty_sand``, ``clayey_sand``,
        ``lean_clay``, ``fat_clay``).
    moisture : str or float
        ``dry``, ``moist`` (``normal``, ``damp``), ``wet``, ``saturated``, or a degree of
        saturation S_r in [0, 1].

    Raises
    ------
    UnknownMaterialError
        For an id not in the library; the message lists the known ids.
    SoilInputError
        For an unknown moisture state or an S_r outside [0, 1].
    """
    return _bundled_library().material(material_id, moisture)


__all__ = [
    "BEHAVIOURS",
    "MATERIALS_FILE",
    "MOISTURE_STATES",
    "MaterialLibrary",
    "MaterialParams",
    "SoilMaterial",
    "load_material",
    "load_material_library",
    "material_ids",
]
