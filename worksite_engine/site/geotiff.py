"""GeoTIFF DEMs: one band of elevations, georeferenced by the GeoTIFF tags.

Placement comes from ModelPixelScale + ModelTiepoint (or a rotation-free
ModelTransformation) and the CRS from the GeoKey directory. Cells equal to
``GDAL_NODATA`` (or within float32 rounding of it: GDAL writes float32's
lowest value with more digits than float32 holds) and cells <= -1e30 (the
float fill values DEM tools use) are nodata.

CRS handling (decisions #84-#86):

- The CRS is the GeoKeys' ProjectedCSTypeGeoKey (a projected CRS) or GeographicTypeGeoKey
  (a lon/lat raster), as an EPSG code; a user-defined CRS (32767) counts as undeclared, and the
  upload's ``crs`` must say it. :mod:`.site_placement` takes the raster into the site's frame:
  a raster in the site's own CRS keeps its cells; any other (another projection, EPSG:3857 web
  maps, EPSG:4326 and other geographic rasters) is resampled onto square site metres by
  :mod:`.grid_resampling` (bilinear, nearest at edges and holes).
- Elevations: VerticalUnitsGeoKey, else the upload's ``linear_unit``, else the unit of a
  projected CRS's axes (a state-plane DEM in US survey feet has its heights in them too),
  else metres; a note says which.
- No georeferencing: read only if ``cell_size_m`` is given (origin 0, 0), in site coordinates.
"""

from __future__ import annotations

import io
import math
import re
from typing import Any

import numpy as np
import tifffile

from worksite_engine.site.decoded_size import UNBOUNDED, DecodedSizeLimits
from worksite_engine.site.errors import SiteFileError, TerrainFileError
from worksite_engine.site.grid_resampling import PlacedGrid, SourceGrid, place_grid
from worksite_engine.site.linear_units import M_PER_FOOT, M_PER_US_SURVEY_FOOT, metres_per_unit
from worksite_engine.site.site_crs import SITE_COORDINATES, axis_metres_per_unit
from worksite_engine.site.site_placement import Placement, SourceCrs, resolve_source_crs
from worksite_engine.site.terrain_checks import check_grid
from worksite_engine.site.terrain_surface import TerrainSurface

_MODEL_PIXEL_SCALE = 33550
_MODEL_TIEPOINT = 33922
_MODEL_TRANSFORMATION = 34264
_GEO_KEY_DIRECTORY = 34735
_GEO_DOUBLE_PARAMS = 34736
_GEO_ASCII_PARAMS = 34737
_GDAL_METADATA = 42112
_GDAL_NODATA = 42113

_GT_MODEL_TYPE = 1024
_GT_RASTER_TYPE = 1025
_GT_CITATION = 1026
_GEOGRAPHIC_TYPE = 2048
_PROJECTED_CS_TYPE = 3072
_PROJ_LINEAR_UNITS = 3076
_VERTICAL_UNITS = 4099

_MODEL_TYPE_GEOGRAPHIC = 2
_MODEL_TYPE_GEOCENTRIC = 3
_RASTER_PIXEL_IS_POINT = 2
_USER_DEFINED = 32767
_EPSG_LINEAR_UNITS = {9001: ("meter", 1.0), 9002: ("foot", M_PER_FOOT), 9003: ("USSurveyFoot", M_PER_US_SURVEY_FOOT)}
_EPSG_UNIT_NAME_OF_FACTOR = {factor: name for name, factor in _EPSG_LINEAR_UNITS.values()}
_FILL_VALUE_LIMIT = -1.0e30  # float DEM fill values (-3.4e38, -1e38, ...) are all below this


def parse_geotiff(
    data: bytes,
    *,
    nodata: float | None = None,
    linear_unit: str | None = None,
    cell_size_m: float | None = None,
    x0_m: float | None = None,
    y0_m: float | None = None,
    placement: Placement | None = None,
    limits: DecodedSizeLimits | None = None,
) -> TerrainSurface:
    """Read a single-band GeoTIFF DEM into a terrain grid in site metres.

    Parameters
    ----------
    data
        The file's bytes.
    nodata
        A further value meaning "no data" besides the file's ``GDAL_NODATA``.
    linear_unit
        Unit of the elevations when the file does not declare one (VerticalUnitsGeoKey); default metre.
    cell_size_m
        Cell size in m for a TIFF without georeferencing; refused when the file is georeferenced.
    x0_m, y0_m
        Lower-left corner in site metres for a TIFF without georeferencing (default 0, 0); likewise refused
        when the file is georeferenced.
    placement
        The site's CRS and the upload's ``crs``; default an unreferenced site, no ``crs``.
    limits
        The most cells the raster may hold, checked from its tags before it is decompressed, and again
        on the grid it is resampled onto; default unbounded.

    Returns
    -------
    TerrainSurface
        A grid in site metres, row 0 north, NaN for nodata; resampled when the raster's CRS is not the
        site's (see the module docstring).

    Raises
    ------
    TerrainFileError
        Not a readable TIFF, several bands, a rotated raster, an unsupported unit, or no valid cell.
    CrsError
        An unknown CRS, or one the site cannot place (see :mod:`.site_placement`).
    DecodedSizeError
        More cells than ``limits`` allow.
    """
    limits = limits or UNBOUNDED
    try:
        with tifffile.TiffFile(io.BytesIO(data)) as tif:
            page = tif.pages[0]
            if not isinstance(page, tifffile.TiffPage):
                raise ValueError("the first image is not a full TIFF page")
            tags = {tag.code: tag.value for tag in page.tags.values()}
            samples = int(page.samplesperpixel)
            if samples != 1:
                raise TerrainFileError(
                    f"The GeoTIFF has {samples} bands; a DEM has one band of elevations "
                    "(is this an image rather than a DEM?)."
                )
            # The shape and type come from the page's tags: nothing is decompressed before they are checked.
            shape, dtype = tuple(int(n) for n in page.shape), page.dtype
            if len(shape) != 2 or dtype is None or dtype.kind not in "iuf":
                raise TerrainFileError(
                    f"The GeoTIFF holds {dtype} values in shape {shape}; a DEM is one 2D band of numbers."
                )
            limits.check_cells(shape[0], shape[1], "The GeoTIFF")
            raster = page.asarray()
    except SiteFileError:
        raise
    except Exception as error:  # tifffile raises many types for damaged or unsupported files
        raise TerrainFileError(
            f"The file could not be read as a TIFF ({type(error).__name__}: {error}); export the DEM again "
            "as an uncompressed or Deflate-compressed GeoTIFF."
        ) from None
    if raster.shape != shape or raster.dtype.kind not in "iuf":
        raise TerrainFileError(
            f"The GeoTIFF holds {raster.dtype} values in shape {raster.shape}; a DEM is one 2D band of numbers."
        )
    notes: list[str] = []
    keys = _geo_keys(tags)
    elevation = _elevations(raster, tags, nodata, notes)
    placement = placement or Placement()
    placing_notes: list[str] = []
    given = (cell_size_m, x0_m, y0_m)
    source, placed = _placement(tags, keys, elevation, given, placement, placing_notes, limits)
    z_unit, z_factor = _vertical_unit(keys, linear_unit, source, notes)
    notes.extend(placing_notes)
    notes.append(source.note)
    if placed.note:
        notes.append(placed.note)
    notes.extend(source.operation_notes())
    elevation_m = placed.elevation_m * z_factor
    check_grid(elevation_m, placed.cell_size_m, "The GeoTIFF")
    return TerrainSurface(
        source_format="geotiff",
        source_linear_unit=z_unit,
        elevation_m=elevation_m,
        cell_size_m=placed.cell_size_m,
        x0_m=placed.x0_m,
        y0_m=placed.y0_m,
        crs=source.label,
        notes=tuple(notes),
    )


def _geo_keys(tags: dict[int, Any]) -> dict[int, Any]:
    """GeoKey id -> value (int, float, tuple of floats or str) from the GeoKey directory tag."""
    directory = tags.get(_GEO_KEY_DIRECTORY)
    if directory is None:
        return {}
    directory = tuple(int(value) for value in directory)
    doubles = tuple(tags.get(_GEO_DOUBLE_PARAMS, ()))
    text = str(tags.get(_GEO_ASCII_PARAMS, ""))
    keys: dict[int, Any] = {}
    count = directory[3] if len(directory) >= 4 else 0
    for entry in range(count):
        key, location, n, offset = directory[4 + 4 * entry : 8 + 4 * entry]
        if location == 0:
            keys[key] = offset
        elif location == _GEO_DOUBLE_PARAMS:
            values = doubles[offset : offset + n]
            keys[key] = values[0] if n == 1 and values else values
        elif location == _GEO_ASCII_PARAMS:
            keys[key] = text[offset : offset + n].rstrip("|\x00")
    return keys


def _elevations(raster: np.ndarray, tags: dict[int, Any], nodata: float | None, notes: list[str]) -> np.ndarray:
    elevation = raster.astype(np.float64)
    missing = ~np.isfinite(elevation)
    nodata_values = [value for value in (_gdal_nodata(tags, notes), nodata) if value is not None]
    for value in nodata_values:
        if math.isnan(value):
            continue  # NaN cells are nodata already
        # float32 rasters hold the nodata rounded to float32, while the tag may hold it with more digits.
        tolerance = abs(value) * 1.0e-7 if raster.dtype == np.float32 else 0.0
        missing |= np.abs(elevation - value) <= tolerance
    if raster.dtype.kind == "f":
        missing |= elevation <= _FILL_VALUE_LIMIT
    elevation[missing] = np.nan
    scale, offset = _gdal_scale_offset(tags)
    if (scale, offset) != (1.0, 0.0):
        elevation = elevation * scale + offset
        notes.append(f"Applied the file's value scale {scale:g} and offset {offset:g} to the elevations.")
    return elevation


def _gdal_nodata(tags: dict[int, Any], notes: list[str]) -> float | None:
    text = tags.get(_GDAL_NODATA)
    if text is None:
        return None
    try:
        return float(str(text).strip().rstrip("\x00"))
    except ValueError:
        notes.append(f"Ignored the file's GDAL_NODATA value {text!r}, which is not a number.")
        return None


def _gdal_scale_offset(tags: dict[int, Any]) -> tuple[float, float]:
    metadata = str(tags.get(_GDAL_METADATA, ""))
    found = {}
    for role in ("scale", "offset"):
        match = re.search(rf'<Item[^>]*role="{role}"[^>]*>\s*([^<\s]+)\s*</Item>', metadata)
        found[role] = float(match.group(1)) if match else (1.0 if role == "scale" else 0.0)
    return found["scale"], found["offset"]


def _vertical_unit(
    keys: dict[int, Any], linear_unit: str | None, source: SourceCrs, notes: list[str]
) -> tuple[str, float]:
    code = keys.get(_VERTICAL_UNITS)
    if code is None:
        if linear_unit is not None:
            return linear_unit, metres_per_unit(linear_unit)
        transform = source.transform
        if transform is not None and not transform.source.is_geographic:
            unit, factor = axis_metres_per_unit(transform.source, what="The GeoTIFF's CRS")
            if factor != 1.0:
                notes.append(
                    f"The GeoTIFF does not state the unit of its elevations; they were read in its CRS's unit, "
                    f"{unit} (1 {unit} = {factor!r} m)."
                )
                return _EPSG_UNIT_NAME_OF_FACTOR.get(factor, unit), factor
        notes.append("The GeoTIFF does not state the unit of its elevations; they were read as metres.")
        return "meter", 1.0
    if code not in _EPSG_LINEAR_UNITS:
        raise TerrainFileError(f"The GeoTIFF's elevation unit is EPSG unit {code}; only metres and feet are read.")
    unit, factor = _EPSG_LINEAR_UNITS[code]
    if linear_unit is not None and metres_per_unit(linear_unit) != factor:
        raise TerrainFileError(
            f"The GeoTIFF declares its elevations in {unit} but the upload says {linear_unit!r}; "
            "leave the unit choice empty or correct the file.",
            field="linear_unit",
        )
    if factor != 1.0:
        notes.append(f"Converted elevations from {unit} to metres.")
    return unit, factor


def _placement(
    tags: dict[int, Any],
    keys: dict[int, Any],
    elevation_m: np.ndarray,
    given: tuple[float | None, float | None, float | None],
    placement: Placement,
    notes: list[str],
    limits: DecodedSizeLimits,
) -> tuple[SourceCrs, PlacedGrid]:
    """The source CRS and the grid in site metres; ``given`` is the caller's cell size and origin."""
    cell_size_m, x0_m, y0_m = given
    corner = _upper_left_and_scale(tags, keys)
    if corner is None:
        if cell_size_m is None or not (math.isfinite(cell_size_m) and cell_size_m > 0.0):
            raise TerrainFileError(
                "The TIFF has no georeferencing (no ModelPixelScale/ModelTiepoint tags); "
                "give the cell size in metres (> 0), or upload a GeoTIFF.",
                field="cell_size_m",
            )
        requested = placement.requested_crs
        if requested is not None and requested.strip().lower() != SITE_COORDINATES:
            raise TerrainFileError(
                "The TIFF has no georeferencing, so it is placed by its cell size and origin in site metres; "
                "leave crs empty.",
                field="crs",
            )
        x0, y0 = x0_m or 0.0, y0_m or 0.0
        notes.append(f"The TIFF has no georeferencing; placed with its lower-left corner at ({x0:g}, {y0:g}) m.")
        source = SourceCrs(None, "The TIFF's cells were placed in site coordinates.")
        return source, PlacedGrid(elevation_m, float(cell_size_m), float(x0), float(y0), None)
    for name, value in (("cell_size_m", cell_size_m), ("x0_m", x0_m), ("y0_m", y0_m)):
        if value is not None:
            raise TerrainFileError(
                f"The GeoTIFF states its own cell size and position; leave {name} empty.", field=name
            )
    declared = _declared_crs(keys, notes)
    source = resolve_source_crs(placement, declared, label="The GeoTIFF")
    factor = _coordinate_factor(keys, source, notes)
    x_ul, y_ul, scale_x, scale_y = corner
    grid = SourceGrid(elevation_m, x_ul, y_ul, scale_x, scale_y)
    return source, place_grid(grid, source.transform, factor, "The GeoTIFF", limits)


def _declared_crs(keys: dict[int, Any], notes: list[str]) -> str | None:
    """``EPSG:<code>`` of the raster's projected or geographic CRS, or None (none, or user-defined)."""
    model_type = keys.get(_GT_MODEL_TYPE)
    if model_type == _MODEL_TYPE_GEOCENTRIC:
        raise TerrainFileError(
            "The GeoTIFF is in a geocentric CRS (x, y, z from the Earth's centre); export it in a projected CRS."
        )
    projected = keys.get(_PROJECTED_CS_TYPE)
    geographic = keys.get(_GEOGRAPHIC_TYPE)
    # Some writers omit the model type; a geographic CRS key without a projected one still means degrees.
    is_geographic = model_type == _MODEL_TYPE_GEOGRAPHIC or (model_type is None and projected is None)
    code = geographic if is_geographic else projected
    if isinstance(code, int) and code != _USER_DEFINED:
        return f"EPSG:{code}"
    citation = str(keys.get(_GT_CITATION, "")).strip()
    if code is not None or citation:
        notes.append(
            f"The GeoTIFF's CRS is user-defined ({citation or 'no citation'}), which the planner cannot read; "
            "its CRS was taken from the upload, if given."
        )
    return None


def _coordinate_factor(keys: dict[int, Any], source: SourceCrs, notes: list[str]) -> float:
    """Metres per coordinate unit for a raster in site coordinates (with a CRS, the CRS's unit governs)."""
    unit_code = keys.get(_PROJ_LINEAR_UNITS)
    if source.transform is not None:
        factor = source.transform.source_m_per_unit
        if unit_code in _EPSG_LINEAR_UNITS and factor is not None and _EPSG_LINEAR_UNITS[unit_code][1] != factor:
            notes.append(
                f"The GeoTIFF's ProjLinearUnits ({_EPSG_LINEAR_UNITS[unit_code][0]}) differ from its CRS's unit; "
                "the CRS's unit was used."
            )
        return 1.0
    if unit_code is None:
        notes.append("The GeoTIFF does not state its coordinate unit; read as metres.")
        return 1.0
    if unit_code not in _EPSG_LINEAR_UNITS:
        raise TerrainFileError(
            f"The GeoTIFF's coordinates are in EPSG unit {unit_code}; only metres and feet are read."
        )
    unit, factor = _EPSG_LINEAR_UNITS[unit_code]
    if factor != 1.0:
        notes.append(f"Converted coordinates from {unit} to metres.")
    return factor


def _upper_left_and_scale(tags: dict[int, Any], keys: dict[int, Any]) -> tuple[float, float, float, float] | None:
    """Upper-left corner of the upper-left cell and the cell width and height (model units), or None."""
    if _MODEL_TRANSFORMATION in tags:
        matrix = [float(value) for value in tags[_MODEL_TRANSFORMATION]]
        if matrix[1] != 0.0 or matrix[4] != 0.0:
            raise TerrainFileError("The GeoTIFF is rotated; export it north-up (no rotation) and upload it again.")
        scale_x, scale_y, x_origin, y_origin = matrix[0], -matrix[5], matrix[3], matrix[7]
        raster_i = raster_j = 0.0
    elif _MODEL_PIXEL_SCALE in tags and _MODEL_TIEPOINT in tags:
        scale_x, scale_y = (float(value) for value in tags[_MODEL_PIXEL_SCALE][:2])
        raster_i, raster_j, _, x_origin, y_origin, _ = (float(value) for value in tags[_MODEL_TIEPOINT][:6])
    else:
        return None
    if not (scale_x > 0.0 and scale_y > 0.0):
        raise TerrainFileError(
            f"The GeoTIFF's pixel size is {scale_x:g} x {scale_y:g}; export it north-up with a positive pixel size."
        )
    if keys.get(_GT_RASTER_TYPE) == _RASTER_PIXEL_IS_POINT:
        # The tie point is a cell centre, not a cell corner.
        raster_i, raster_j = raster_i + 0.5, raster_j + 0.5
    return x_origin - raster_i * scale_x, y_origin + raster_j * scale_y, scale_x, scale_y
