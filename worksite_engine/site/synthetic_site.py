"""Generated sites for the demo, the tests and the planning benchmark: terrain with spoil mounds, and a design pad.

Each mound is a flat-topped heap with straight side slopes, the shape a bulldozer leaves a spoil
heap in: its faces are ``straight`` piles to a loader. The design is the ground the mounds stand on,
so every mound is a cut region and its whole volume is the cut. Shapes are closed-form, so a test
knows the volumes without the code under test: a frustum of a square pyramid.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from worksite_engine.site.terrain_surface import TerrainSurface

# Side slope of a loose spoil heap: 1 : 1.5 (34 deg), about the angle of repose of loose earth and
# gravel (Caterpillar Performance Handbook, material tables: 30-40 deg for loose granular soils).
SPOIL_SIDE_SLOPE_RAD = math.atan(1.0 / 1.5)


@dataclass(frozen=True)
class Mound:
    """A square flat-topped heap: centre, top half-width, height (m); sides at ``SPOIL_SIDE_SLOPE_RAD``."""

    centre_x_m: float
    centre_y_m: float
    top_half_width_m: float
    height_m: float

    @property
    def base_half_width_m(self) -> float:
        return self.top_half_width_m + self.height_m / math.tan(SPOIL_SIDE_SLOPE_RAD)

    @property
    def volume_m3(self) -> float:
        """Frustum of a square pyramid: h / 3 (A1 + A2 + sqrt(A1 A2))."""
        top, base = (2 * self.top_half_width_m) ** 2, (2 * self.base_half_width_m) ** 2
        return self.height_m / 3.0 * (top + base + math.sqrt(top * base))

    def height_over(self, x_m: np.ndarray, y_m: np.ndarray) -> np.ndarray:
        distance = np.maximum(np.abs(x_m - self.centre_x_m), np.abs(y_m - self.centre_y_m))
        return np.clip((self.base_half_width_m - distance) * math.tan(SPOIL_SIDE_SLOPE_RAD), 0.0, self.height_m)


@dataclass(frozen=True)
class SyntheticSite:
    """A rectangle of ground sloping gently east, with mounds on it; origin at (x0_m, y0_m)."""

    width_m: float
    length_m: float
    mounds: tuple[Mound, ...]
    x0_m: float = 0.0
    y0_m: float = 0.0
    base_elevation_m: float = 100.0
    ground_slope: float = 0.01  # 1 % fall to the east: drainage for a pad
    cell_size_m: float = 1.0

    def _ground(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        cols, rows = int(round(self.width_m / self.cell_size_m)), int(round(self.length_m / self.cell_size_m))
        xs = self.x0_m + (np.arange(cols) + 0.5) * self.cell_size_m
        ys = self.y0_m + (rows - 0.5 - np.arange(rows)) * self.cell_size_m
        x, y = np.meshgrid(xs, ys)
        return x, y, self.base_elevation_m - self.ground_slope * (x - self.x0_m)

    def terrain(self) -> TerrainSurface:
        x, y, ground = self._ground()
        heaps = sum((m.height_over(x, y) for m in self.mounds), np.zeros_like(x))
        return self._grid(ground + heaps, "the generated terrain: ground with spoil mounds")

    def design(self) -> TerrainSurface:
        _, _, ground = self._ground()
        return self._grid(ground, "the generated design: the ground under the mounds")

    def _grid(self, elevation_m: np.ndarray, note: str) -> TerrainSurface:
        return TerrainSurface(
            "synthetic",
            "meter",
            elevation_m=elevation_m,
            cell_size_m=self.cell_size_m,
            x0_m=self.x0_m,
            y0_m=self.y0_m,
            notes=(note,),
        )


def demo_site() -> SyntheticSite:
    """The demo's site: 160 x 120 m with two mounds, 3 and 3.5 m high."""
    return SyntheticSite(
        width_m=160.0,
        length_m=120.0,
        mounds=(Mound(50.0, 80.0, 8.0, 3.0), Mound(110.0, 40.0, 10.0, 3.5)),
    )


def esri_ascii_text(surface: TerrainSurface, nodata: float = -9999.0) -> str:
    """A grid surface as an ESRI ASCII grid (the format the terrain upload reads), elevations to the millimetre."""
    if surface.elevation_m is None or surface.cell_size_m is None:
        raise ValueError("only a grid surface can be written as an ESRI ASCII grid")
    rows, cols = surface.elevation_m.shape
    header = (
        f"ncols {cols}\nnrows {rows}\nxllcorner {surface.x0_m}\nyllcorner {surface.y0_m}\n"
        f"cellsize {surface.cell_size_m}\nNODATA_value {nodata:g}\n"
    )
    values = np.where(np.isfinite(surface.elevation_m), surface.elevation_m, nodata)
    return header + "\n".join(" ".join(f"{v:.3f}" for v in row) for row in values) + "\n"
