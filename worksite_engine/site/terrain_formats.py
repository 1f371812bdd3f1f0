"""One entry point for terrain uploads: pick the parser by the file's extension.

- ``.xml``, ``.landxml``: :mod:`.landxml`; surface_name, linear_unit, crs.
- ``.asc``: :mod:`.esri_ascii_grid`; nodata, linear_unit, crs.
- ``.tif``, ``.tiff``: :mod:`.geotiff`; nodata, linear_unit (of elevations), crs, and for a
  TIFF without georeferencing cell_size_m, x0_m, y0_m.
- ``.stl``, ``.obj``, ``.ply``, ``.glb``: :mod:`.mesh_file`; linear_unit, crs.
- ``.csv``, ``.npy``: :mod:`.height_grid`; cell_size_m (required), x0_m, y0_m, nodata, linear_unit
  (always in site coordinates).

Every upload is placed on the site's CRS (``site_crs``) by :mod:`.site_placement`, from the CRS
the file declares or the ``crs`` option.

An option the format does not use is refused rather than ignored, so a
user who typed a cell size for a LandXML file learns that it had no effect.
"""

from __future__ import annotations

from pathlib import PurePath

from worksite_engine.site.decoded_size import UNBOUNDED, DecodedSizeLimits
from worksite_engine.site.errors import TerrainFileError
from worksite_engine.site.esri_ascii_grid import parse_esri_ascii_grid
from worksite_engine.site.geotiff import parse_geotiff
from worksite_engine.site.height_grid import parse_height_grid
from worksite_engine.site.landxml import parse_landxml
from worksite_engine.site.mesh_file import parse_mesh
from worksite_engine.site.site_crs import UNREFERENCED_SITE, SiteCrs
from worksite_engine.site.site_placement import Placement, place_terrain, resolve_source_crs
from worksite_engine.site.terrain_surface import TerrainSurface
from worksite_engine.site.upload_options import refuse_unused_options

_FORMAT_OF_EXTENSION = {
    ".xml": "LandXML",
    ".landxml": "LandXML",
    ".asc": "ESRI ASCII grid",
    ".tif": "GeoTIFF",
    ".tiff": "GeoTIFF",
    ".stl": "mesh",
    ".obj": "mesh",
    ".ply": "mesh",
    ".glb": "mesh",
    ".csv": "height grid",
    ".npy": "height grid",
}
_OPTIONS_OF_FORMAT = {
    "LandXML": {"surface_name", "linear_unit", "crs"},
    "ESRI ASCII grid": {"nodata", "linear_unit", "crs"},
    "GeoTIFF": {"nodata", "linear_unit", "cell_size_m", "x0_m", "y0_m", "crs"},
    "mesh": {"linear_unit", "crs"},
    "height grid": {"cell_size_m", "nodata", "linear_unit", "x0_m", "y0_m"},
}
SUPPORTED_TERRAIN_EXTENSIONS = tuple(_FORMAT_OF_EXTENSION)


def parse_terrain(
    filename: str,
    data: bytes,
    *,
    surface_name: str | None = None,
    cell_size_m: float | None = None,
    nodata: float | None = None,
    linear_unit: str | None = None,
    x0_m: float | None = None,
    y0_m: float | None = None,
    crs: str | None = None,
    site_crs: SiteCrs = UNREFERENCED_SITE,
    limits: DecodedSizeLimits = UNBOUNDED,
) -> TerrainSurface:
    """Parse an uploaded terrain file into a surface in site metres.

    Parameters
    ----------
    filename
        The upload's file name; its extension chooses the format.
    data
        The file's bytes.
    surface_name
        LandXML: the surface to read when the file holds several.
    cell_size_m
        Height grids (required) and un-georeferenced TIFFs: cell size in m.
    nodata
        Grids: a value that marks cells without data.
    linear_unit
        Unit of the file's numbers where the format does not declare one (``meter``, ``foot``, ``USSurveyFoot``).
    x0_m, y0_m
        Height grids and un-georeferenced TIFFs: lower-left corner in site metres (default 0, 0).
    crs
        The file's CRS where it declares none (``EPSG:32632``, ...), or ``"site"``: already site coordinates.
    site_crs
        The site's CRS, into which the upload is transformed; default an unreferenced local grid.
    limits
        The most cells, points and faces the file may decode to, checked from its header (or while it is
        read) before the bulk of it is decoded; default unbounded (a file already accepted, or a local one).

    Returns
    -------
    TerrainSurface
        The terrain in site metres; see :func:`~worksite_engine.site.terrain_surface.summarize`.

    Raises
    ------
    SurfaceChoiceRequiredError
        A LandXML file holds several surfaces and no ``surface_name`` was given.
    TerrainFileError
        Unknown extension, an option the format does not take, or any problem with the file.
    CrsError
        An unknown CRS, or one that cannot be placed on the site (see :mod:`.site_placement`).
    DecodedSizeError
        The file declares or holds more cells, points or faces than ``limits`` allow.
    """
    extension = PurePath(filename).suffix.lower()
    file_format = _FORMAT_OF_EXTENSION.get(extension)
    if file_format is None:
        raise TerrainFileError(
            f"{filename!r} is not a terrain format the planner reads; upload one of "
            f"{', '.join(SUPPORTED_TERRAIN_EXTENSIONS)}.",
            field="filename",
        )
    given = {
        "surface_name": surface_name,
        "cell_size_m": cell_size_m,
        "nodata": nodata,
        "linear_unit": linear_unit,
        "x0_m": x0_m,
        "y0_m": y0_m,
        "crs": crs,
    }
    refuse_unused_options(f"A {file_format} file", given, _OPTIONS_OF_FORMAT[file_format], TerrainFileError)
    placement = Placement(site_crs, crs)
    if file_format == "GeoTIFF":
        return parse_geotiff(
            data,
            nodata=nodata,
            linear_unit=linear_unit,
            cell_size_m=cell_size_m,
            x0_m=x0_m,
            y0_m=y0_m,
            placement=placement,
            limits=limits,
        )
    if file_format in ("LandXML", "ESRI ASCII grid", "mesh"):
        if file_format == "LandXML":
            label = "The LandXML file"
            surface = parse_landxml(data, surface_name=surface_name, linear_unit=linear_unit, limits=limits)
        elif file_format == "ESRI ASCII grid":
            label = "The ESRI ASCII grid"
            surface = parse_esri_ascii_grid(data, nodata=nodata, linear_unit=linear_unit, limits=limits)
        else:
            surface, label = parse_mesh(data, extension, linear_unit=linear_unit, limits=limits), "The mesh"
        return place_terrain(surface, resolve_source_crs(placement, surface.crs, label=label), label, limits)
    return parse_height_grid(
        data,
        extension,
        cell_size_m=cell_size_m,
        x0_m=0.0 if x0_m is None else x0_m,
        y0_m=0.0 if y0_m is None else y0_m,
        nodata=nodata,
        linear_unit=linear_unit,
        limits=limits,
    )
