"""Cut and fill by soil class: bank, loose and compacted volumes, and tonnes.

The material map says which soil lies in each cut cell; the material library gives each class its
bank and loose densities at the site's moisture state and its compaction factor (all cited in
``soil/materials.toml``). A bank cubic metre of class k weighs its bank density, occupies
bank / loose density (the swell factor) in a bucket or truck, and fills its compaction factor
of compacted volume. Cut cells no map covers are counted as ``unmapped``: their bank volume is
known, their weight is not.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
import shapely

from worksite_engine.site.cut_fill import CutFillGrid, EarthworkRegion
from worksite_engine.site.material_map import MaterialMap
from worksite_engine.site.soil_classes import SOIL_CLASS_IDS
from worksite_engine.site.surface_sampling import CellGrid
from worksite_engine.soil.materials import load_material

UNMAPPED = "unmapped"


@dataclass(frozen=True)
class ClassEarthwork:
    """One soil class's share of the cut: bank m^3, loose m^3, tonnes, and the fill it makes when compacted."""

    material_id: str
    moisture: str | None
    cut_bank_m3: float
    cut_loose_m3: float | None
    cut_tonnes: float | None
    compacted_m3: float | None  # the fill volume this cut makes once placed and compacted

    def as_dict(self) -> dict[str, Any]:
        return dict(self.__dict__)


@dataclass(frozen=True)
class EarthworkBalance:
    """The site's (or a region's) cut by class, its fill, and what is left over or short."""

    by_class: tuple[ClassEarthwork, ...]
    fill_compacted_m3: float
    surplus_compacted_m3: float | None  # cut once compacted minus fill; None when some cut is unmapped

    def as_dict(self) -> dict[str, Any]:
        return {
            "by_class": [c.as_dict() for c in self.by_class],
            "fill_compacted_m3": self.fill_compacted_m3,
            "surplus_compacted_m3": self.surplus_compacted_m3,
            "factors_source": "worksite_engine/soil/materials.toml (CAT densities, SHRINK compaction factors)",
        }


def soil_class_codes_on(grid: CellGrid, material: MaterialMap | None) -> np.ndarray:
    """The soil class (index into SOIL_CLASS_IDS) at every cell centre of ``grid``; -1 where the map is silent."""
    codes = np.full((grid.row_count, grid.column_count), -1, dtype=np.int16)
    if material is None:
        return codes
    xs, ys = np.meshgrid(grid.centres_x_m(), grid.centres_y_m())
    if material.class_codes is not None:
        assert material.cell_size_m is not None
        rows, cols = material.class_codes.shape
        col = np.floor((xs - material.x0_m) / material.cell_size_m).astype(int)
        row = rows - 1 - np.floor((ys - material.y0_m) / material.cell_size_m).astype(int)
        inside = (col >= 0) & (col < cols) & (row >= 0) & (row < rows)
        codes[inside] = material.class_codes[row[inside], col[inside]]
        return codes
    assert material.regions_m is not None
    for class_id, geometry in material.regions_m.items():
        codes[shapely.contains_xy(geometry, xs, ys)] = SOIL_CLASS_IDS.index(class_id)
    return codes


def earthwork_balance(
    cut_fill: CutFillGrid,
    material: MaterialMap | None,
    moisture_by_class: Mapping[str, str] | None = None,
    *,
    within: EarthworkRegion | None = None,
) -> EarthworkBalance:
    """Cut by soil class and the fill, over the whole grid or one region; moisture defaults to ``moist``."""
    moisture_by_class = dict(moisture_by_class or {})
    depth = np.nan_to_num(cut_fill.depth_m, nan=0.0)
    if within is not None:
        depth = np.where(within.cells, depth, 0.0)
    area = cut_fill.cell_areas_m2  # each cell's compared area: a cell on the survey's edge counts its share
    cut_m = np.maximum(depth, 0.0)
    codes = soil_class_codes_on(cut_fill.grid, material)
    by_class = []
    for code in sorted(set(np.unique(codes[cut_m > 0]).tolist())):
        bank = float((cut_m * area)[codes == code].sum())
        if code < 0:
            by_class.append(ClassEarthwork(UNMAPPED, None, bank, None, None, None))
            continue
        class_id = SOIL_CLASS_IDS[code]
        moisture = moisture_by_class.get(class_id, "moist")
        soil = load_material(class_id, moisture)
        by_class.append(
            ClassEarthwork(
                material_id=class_id,
                moisture=soil.moisture_state,
                cut_bank_m3=bank,
                cut_loose_m3=bank * soil.swell_factor,
                cut_tonnes=bank * soil.bank_density_kg_m3 / 1000.0,
                compacted_m3=bank * soil.compaction_factor,
            )
        )
    fill = float((np.maximum(-depth, 0.0) * area).sum())
    compacted = [c.compacted_m3 for c in by_class]
    surplus = None if any(c is None for c in compacted) else sum(c for c in compacted if c is not None) - fill
    return EarthworkBalance(tuple(by_class), fill, surplus)
