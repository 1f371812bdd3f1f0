"""A site's coordinate reference system, and the transforms of uploads into the site's frame.

A site's frame is one of three (:class:`SiteCrs`):

- **projected**: an EPSG projected CRS (a UTM zone, a national grid, a state plane in
  metres or feet). Site x, y are its easting and northing converted to metres.
- **local grid**: a projected EPSG CRS plus an origin (easting, northing on that CRS, in
  metres) and a rotation: site x, y are metres from the origin, with site +y turned
  ``rotation_deg`` clockwise from the base CRS's grid north.
- **unreferenced**: a local engineering grid with no geodetic reference (the default of sites
  created before issue 15, and of the demo site). Files in site coordinates are read as
  they are; a file that declares a geodetic CRS cannot be placed and is refused.

A geographic CRS (lon/lat) and EPSG:3857 (web-map Pseudo-Mercator, whose metres are not
ground metres) are refused as a site's CRS. Transforms are pyproj's (PROJ), always with
``always_xy=True``: x = easting or longitude, y = northing or latitude. Units are named
through :mod:`~worksite_engine.site.linear_units`, the one table of linear units.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np
import pyproj
from numpy.typing import NDArray
from pyproj import CRS, Transformer
from pyproj.exceptions import CRSError, ProjError

from worksite_engine.site.errors import CrsError, TerrainFileError
from worksite_engine.site.linear_units import metres_per_unit

# The upload option's value for "these coordinates are already site coordinates".
SITE_COORDINATES = "site"
_PSEUDO_MERCATOR_CODES = (3857, 3785, 900913, 102100, 102113)
_UNIT_MATCH_RELATIVE = 1.0e-12
AREA_OF_USE_MARGIN_DEG = 1.0  # sites just past a zone's edge are common (a UTM zone used 50 km beyond it)


def parse_crs(text: str, *, what: str, field: str | None = "crs") -> CRS:
    """The pyproj CRS that ``text`` names (``EPSG:32632``, ``32632``, a URN, ``OGC:CRS84``, WKT).

    ``what`` says where the text came from ("the upload's crs", "the GeoJSON's crs member").
    Refuses, with :class:`CrsError`, a name PROJ does not know.
    """
    cleaned = text.strip()
    try:
        return CRS.from_user_input(int(cleaned) if cleaned.isdigit() else cleaned)
    except CRSError:
        shown = cleaned if len(cleaned) <= 80 else cleaned[:77] + "..."
        raise CrsError(
            f"{what} is {shown!r}, which is not a coordinate reference system the planner knows; "
            "give an EPSG code such as EPSG:32632 (UTM zone 32N) or EPSG:2278 (Texas South Central, US feet).",
            field=field,
        ) from None


def crs_label(crs: CRS) -> str:
    """``"EPSG:32632 (WGS 84 / UTM zone 32N)"``, or the CRS's name when it has no EPSG code."""
    authority = crs.to_authority(min_confidence=90)
    return f"{authority[0]}:{authority[1]} ({crs.name})" if authority else crs.name


def axis_metres_per_unit(crs: CRS, *, what: str) -> tuple[str, float]:
    """The unit name and metres per unit of a projected CRS's horizontal axes (from linear_units' table)."""
    axes = crs.axis_info[:2]
    names = {axis.unit_name for axis in axes}
    if len(names) != 1:
        raise CrsError(f"{what} has axes in different units ({', '.join(sorted(names))}); the planner cannot use it.")
    name = names.pop()
    try:
        factor = metres_per_unit(name.replace(" ", ""), field="crs")
    except TerrainFileError:
        raise CrsError(f"{what} is in {name}s, a unit the planner does not read; use one in metres or feet.") from None
    if abs(factor - axes[0].unit_conversion_factor) > _UNIT_MATCH_RELATIVE * factor:
        raise CrsError(f"{what}'s unit {name} is not the size the planner takes for it; use one in metres or feet.")
    return name, factor


@dataclass(frozen=True)
class SiteCrs:
    """A site's frame: unreferenced (``epsg`` None), a projected EPSG CRS, or a local grid on one.

    Parameters
    ----------
    epsg
        EPSG code of a projected CRS, or None for an unreferenced local engineering grid.
    origin_easting_m, origin_northing_m
        Local grid: the site origin on the base CRS, in metres (a CRS in feet: its feet times the foot).
    rotation_deg
        Local grid: the bearing of site +y, clockwise from the base CRS's grid north, in degrees.
    """

    epsg: int | None = None
    origin_easting_m: float = 0.0
    origin_northing_m: float = 0.0
    rotation_deg: float = 0.0

    def __post_init__(self) -> None:
        placement = (self.origin_easting_m, self.origin_northing_m, self.rotation_deg)
        if not all(math.isfinite(value) for value in placement):
            raise CrsError("The site's grid origin and rotation must be finite numbers.", field="crs")
        if self.epsg is None:
            if placement != (0.0, 0.0, 0.0):
                raise CrsError(
                    "A local grid's origin and rotation are on a base CRS; give its EPSG code as well.", field="crs"
                )
            return
        if self.epsg in _PSEUDO_MERCATOR_CODES:
            raise CrsError(
                f"EPSG:{self.epsg} (web-map Pseudo-Mercator) cannot be a site's CRS: its metres are not ground "
                "metres (1.3 of them to a ground metre at 40 degrees latitude). Use the site's UTM zone or "
                "state plane.",
                field="crs",
            )
        crs = self.base_crs
        if not crs.is_projected:
            kind = "geographic (longitude/latitude in degrees)" if crs.is_geographic else "not a projected map grid"
            raise CrsError(
                f"EPSG:{self.epsg} ({crs.name}) is {kind}, so it cannot be a site's CRS; use a projected CRS in "
                "metres or feet, such as the site's UTM zone or state plane.",
                field="crs",
            )
        if crs.is_compound:
            raise CrsError(
                f"EPSG:{self.epsg} ({crs.name}) is a compound CRS (a map grid with heights); give the code of its "
                "horizontal CRS: heights are read as the files give them, and vertical datums are not transformed.",
                field="crs",
            )
        directions = sorted(axis.direction.lower() for axis in crs.axis_info[:2])
        if directions != ["east", "north"]:
            raise CrsError(
                f"EPSG:{self.epsg} ({crs.name}) has axes pointing {' and '.join(directions)}, not east and north, so "
                "site x and y cannot be its coordinates; use a CRS with east and north axes (for Krovak, EPSG:5514).",
                field="crs",
            )
        axis_metres_per_unit(crs, what=f"The site's CRS EPSG:{self.epsg}")

    @property
    def kind(self) -> str:
        """``"unreferenced"``, ``"projected"`` or ``"local_grid"``."""
        if self.epsg is None:
            return "unreferenced"
        is_plain = (self.origin_easting_m, self.origin_northing_m, self.rotation_deg) == (0.0, 0.0, 0.0)
        return "projected" if is_plain else "local_grid"

    @cached_property
    def base_crs(self) -> CRS:
        """The EPSG CRS the site's frame is on (not for an unreferenced site)."""
        if self.epsg is None:
            raise CrsError("The site has no coordinate reference system.", field="crs")
        try:
            return CRS.from_epsg(self.epsg)
        except CRSError:
            raise CrsError(
                f"EPSG:{self.epsg} is not a coordinate reference system the planner knows (not in the EPSG "
                "database PROJ carries); check the code, for example 32632 for UTM zone 32N.",
                field="crs",
            ) from None

    def describe(self) -> str:
        """One line for summaries: what the site's x and y are."""
        if self.epsg is None:
            return "unreferenced local grid (site metres, no geodetic reference)"
        label = crs_label(self.base_crs)
        if self.kind == "projected":
            return f"{label}, in metres"
        return (
            f"local grid on {label}: origin E {self.origin_easting_m:.3f} m, N {self.origin_northing_m:.3f} m, "
            f"+y at {self.rotation_deg:g} deg clockwise from grid north"
        )

    def from_base_m(
        self, easting_m: NDArray[np.float64], northing_m: NDArray[np.float64]
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Base-CRS easting/northing in metres -> site x, y in metres."""
        east, north = easting_m - self.origin_easting_m, northing_m - self.origin_northing_m
        if self.rotation_deg == 0.0:
            return east, north
        theta = math.radians(self.rotation_deg)
        cos_t, sin_t = math.cos(theta), math.sin(theta)
        return cos_t * east - sin_t * north, sin_t * east + cos_t * north

    def to_base_m(
        self, x_m: NDArray[np.float64], y_m: NDArray[np.float64]
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Site x, y in metres -> base-CRS easting/northing in metres."""
        if self.rotation_deg == 0.0:
            return x_m + self.origin_easting_m, y_m + self.origin_northing_m
        theta = math.radians(self.rotation_deg)
        cos_t, sin_t = math.cos(theta), math.sin(theta)
        east = cos_t * x_m + sin_t * y_m
        north = -sin_t * x_m + cos_t * y_m
        return east + self.origin_easting_m, north + self.origin_northing_m


UNREFERENCED_SITE = SiteCrs()


@dataclass(frozen=True)
class SiteTransform:
    """From a source CRS's coordinates (its own units; degrees if geographic) to site metres, and back."""

    source: CRS
    site: SiteCrs

    @cached_property
    def _forward(self) -> Transformer:
        try:
            return Transformer.from_crs(self.source, self.site.base_crs, always_xy=True)
        except ProjError:
            raise CrsError(
                f"PROJ knows no way from {crs_label(self.source)} to the site's {crs_label(self.site.base_crs)} "
                "(another body or an engineering datum?); check the file's CRS.",
                field="crs",
            ) from None

    @cached_property
    def _base_m_per_unit(self) -> float:
        return axis_metres_per_unit(self.site.base_crs, what=f"The site's CRS EPSG:{self.site.epsg}")[1]

    @cached_property
    def source_m_per_unit(self) -> float | None:
        """Metres per unit of a projected source's axes; None for a geographic source (degrees)."""
        if self.source.is_geographic:
            return None
        return axis_metres_per_unit(self.source, what=f"The file's CRS {crs_label(self.source)}")[1]

    @cached_property
    def is_same_crs(self) -> bool:
        """True when the source is the site's base CRS: no reprojection, only the site's shift and turn."""
        return bool(self.source.equals(self.site.base_crs, ignore_axis_order=True))

    @property
    def is_similarity(self) -> bool:
        """True when source and site differ only by a unit scale and a shift (no reprojection, no rotation)."""
        return self.site.rotation_deg == 0.0 and self.is_same_crs

    def forward(
        self, x: NDArray[np.float64], y: NDArray[np.float64]
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Source coordinates -> site x, y in metres; refuses points PROJ cannot transform."""
        x_arr, y_arr = np.asarray(x, dtype=np.float64), np.asarray(y, dtype=np.float64)
        if self.is_same_crs:
            base_x, base_y = x_arr * self._base_m_per_unit, y_arr * self._base_m_per_unit
        else:
            east, north = self._forward.transform(x_arr, y_arr)
            # Kept for operation_note: an inverse transform (resampling) would replace the last used operation.
            self.__dict__["_forward_operation"] = self._forward.get_last_used_operation()
            base_x = np.asarray(east, dtype=np.float64) * self._base_m_per_unit
            base_y = np.asarray(north, dtype=np.float64) * self._base_m_per_unit
        if not (np.isfinite(base_x).all() and np.isfinite(base_y).all()):
            raise CrsError(
                f"Some coordinates could not be transformed from {crs_label(self.source)} to the site's "
                f"{crs_label(self.site.base_crs)} (outside the area either CRS covers); check the file's CRS.",
                field="crs",
            )
        if x_arr.size:  # where the upload lies, for outside_area_of_use
            self.__dict__["_source_centre"] = (float(np.median(x_arr)), float(np.median(y_arr)))
        return self.site.from_base_m(base_x, base_y)

    def inverse(
        self, x_m: NDArray[np.float64], y_m: NDArray[np.float64]
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Site x, y in metres -> source coordinates (non-finite where PROJ cannot transform)."""
        base_x, base_y = self.site.to_base_m(np.asarray(x_m, dtype=np.float64), np.asarray(y_m, dtype=np.float64))
        base_x, base_y = base_x / self._base_m_per_unit, base_y / self._base_m_per_unit
        if self.is_same_crs:
            return base_x, base_y
        x, y = self._forward.transform(base_x, base_y, direction="INVERSE")
        return np.asarray(x, dtype=np.float64), np.asarray(y, dtype=np.float64)

    def describe(self) -> str:
        return f"Transformed into the site's {self.site.describe()} with PROJ {pyproj.proj_version_str}."

    def area_of_use_note(self) -> str | None:
        """A warning when the last transformed points lie outside the site CRS's area of use (a wrong CRS?)."""
        outside = self.outside_area_of_use()
        return None if outside is None else f"The upload {outside}: check that the file's CRS is the right one."

    def outside_area_of_use(self) -> str | None:
        """Where the last transformed points lie, when outside the site CRS's area of use, as the end of a sentence
        ("lies at ... outside the area the site's EPSG:2056 (...) is defined for (...)"); None when inside."""
        centre = self.__dict__.get("_source_centre")
        area = self.site.base_crs.area_of_use
        geodetic = self.source.geodetic_crs
        if centre is None or area is None or geodetic is None:
            return None
        # Located through the file's own CRS: through the site's, a point far outside its area comes back
        # at a wrong longitude (an oblique projection's inverse, far from its centre).
        to_lonlat = Transformer.from_crs(self.source, geodetic, always_xy=True)
        lon, lat = (float(v) for v in to_lonlat.transform(*centre))
        west, south, east, north = area.bounds
        margin = AREA_OF_USE_MARGIN_DEG
        in_lat = south - margin <= lat <= north + margin
        if west <= east:
            in_lon = west - margin <= lon <= east + margin
        else:  # the area crosses the antimeridian
            in_lon = lon >= west - margin or lon <= east + margin
        if math.isfinite(lon) and math.isfinite(lat) and in_lat and in_lon:
            return None
        return (
            f"lies at {lat:.3f} deg latitude, {lon:.3f} deg longitude, outside the area the site's "
            f"{crs_label(self.site.base_crs)} is defined for ({west:g} to {east:g} E, {south:g} to {north:g} N)"
        )

    def operation_note(self) -> str | None:
        """The operation PROJ used (once points have been transformed) and its accuracy; None in the same CRS."""
        if self.is_same_crs:
            return None
        operation = self.__dict__.get("_forward_operation")
        if operation is None:  # no point transformed yet
            return None
        accuracy = f"{operation.accuracy:g} m" if operation.accuracy >= 0.0 else "not known"
        return (
            f"PROJ's operation: {operation.description} (accuracy {accuracy}; a datum shift's accuracy moves the "
            "whole upload, not its areas or volumes)."
        )
