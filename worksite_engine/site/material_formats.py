"""One entry point for material-map uploads: pick the reader by the file's extension.

``.csv``/``.npy`` are grids of soil classes (:mod:`.material_grid`; they need
``cell_size_m`` and take an origin); ``.geojson``/``.json`` are polygon
zones (:mod:`.material_geojson`; they take ``class_property`` and
``crs``, and are transformed into the site's CRS). Both take ``class_mapping``. An option the format does not
use is refused rather than ignored.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import PurePath

from worksite_engine.site.decoded_size import UNBOUNDED, DecodedSizeLimits
from worksite_engine.site.errors import MaterialMapError
from worksite_engine.site.material_geojson import parse_material_geojson
from worksite_engine.site.material_grid import parse_material_grid
from worksite_engine.site.material_map import MaterialMap
from worksite_engine.site.site_crs import UNREFERENCED_SITE, SiteCrs
from worksite_engine.site.site_placement import Placement
from worksite_engine.site.upload_options import refuse_unused_options

SUPPORTED_MATERIAL_EXTENSIONS = (".csv", ".npy", ".geojson", ".json")


def parse_material_map(
    filename: str,
    data: bytes,
    *,
    cell_size_m: float | None = None,
    x0_m: float | None = None,
    y0_m: float | None = None,
    class_property: str | None = None,
    class_mapping: Mapping[str, str | None] | None = None,
    crs: str | None = None,
    site_crs: SiteCrs = UNREFERENCED_SITE,
    limits: DecodedSizeLimits = UNBOUNDED,
) -> MaterialMap:
    """Parse an uploaded material map into a :class:`MaterialMap` in site metres.

    Parameters
    ----------
    filename
        The upload's file name; its extension chooses the format.
    data
        The file's bytes.
    cell_size_m, x0_m, y0_m
        Grids: cell size (required) and lower-left corner (default 0, 0), in m.
    class_property
        GeoJSON: the feature property holding the soil class (default ``soil_class``).
    class_mapping
        File value -> soil-class id (GeoJSON also allows None: leave the feature out).
    crs
        GeoJSON: the file's CRS when it declares none (default RFC 7946 lon/lat), or ``"site"``.
    site_crs
        The site's CRS, into which polygons are transformed; default an unreferenced local grid.
    limits
        Grids: the most cells they may hold, checked before their cells are read; default unbounded.

    Raises
    ------
    MaterialMapError
        Unknown extension, an option the format does not take, or any problem with the file
        (:class:`~worksite_engine.site.errors.UnknownSoilClassError` for classes that are not soil classes).
    """
    extension = PurePath(filename).suffix.lower()
    if extension not in SUPPORTED_MATERIAL_EXTENSIONS:
        raise MaterialMapError(
            f"{filename!r} is not a material-map format the planner reads; upload one of "
            f"{', '.join(SUPPORTED_MATERIAL_EXTENSIONS)}.",
            field="filename",
        )
    is_grid = extension in (".csv", ".npy")
    given = {
        "cell_size_m": cell_size_m,
        "x0_m": x0_m,
        "y0_m": y0_m,
        "class_property": class_property,
        "crs": crs,
    }
    if is_grid:
        refuse_unused_options("A material grid", given, ("cell_size_m", "x0_m", "y0_m"), MaterialMapError)
    else:
        refuse_unused_options("A GeoJSON material map", given, ("class_property", "crs"), MaterialMapError)
    if is_grid:
        grid_mapping = {key: value for key, value in (class_mapping or {}).items() if value is not None}
        if class_mapping and len(grid_mapping) != len(class_mapping):
            raise MaterialMapError(
                "A material grid must give every cell a soil class; the class mapping cannot map values to nothing.",
                field="class_mapping",
            )
        return parse_material_grid(
            data,
            extension,
            cell_size_m=cell_size_m,
            x0_m=0.0 if x0_m is None else x0_m,
            y0_m=0.0 if y0_m is None else y0_m,
            class_mapping=grid_mapping,
            limits=limits,
        )
    return parse_material_geojson(
        data,
        class_property=class_property or "soil_class",
        class_mapping=class_mapping,
        placement=Placement(site_crs, crs),
    )
