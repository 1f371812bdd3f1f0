"""Material maps as GeoJSON: a FeatureCollection of Polygon/MultiPolygon soil zones.

Each feature's soil class is its ``class_property`` (default ``soil_class``),
either a soil-class id (case, blanks and hyphens forgiven), an integer code
(index into ``SOIL_CLASS_IDS``), or a value that ``class_mapping`` maps to an
id; mapping a value to None leaves those features out (water, buildings).

Coordinates: the CRS is the file's ``crs`` member (GeoJSON 2008's named CRS,
``{"type": "name", "properties": {"name": "urn:ogc:def:crs:EPSG::32632"}}``), else the upload's
``crs`` option (``"site"``: already site metres), else RFC 7946's WGS 84 longitude/latitude
(``OGC:CRS84``). The polygons are transformed into the site's CRS with PROJ
(:mod:`.site_placement`); an unreferenced site takes only site coordinates.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from typing import Any

import numpy as np
import shapely
from shapely.geometry import shape
from shapely.geometry.base import BaseGeometry

from worksite_engine.site.errors import MaterialMapError, UnknownSoilClassError
from worksite_engine.site.material_map import MaterialMap
from worksite_engine.site.site_crs import SiteTransform
from worksite_engine.site.site_placement import RFC_7946_CRS, Placement, resolve_source_crs
from worksite_engine.site.soil_classes import SOIL_CLASS_IDS, normalise_soil_class

# Classes may touch but not overlap; slivers below this fraction of the mapped area are digitising noise.
_OVERLAP_TOLERANCE_FRACTION = 1.0e-3
_FEATURES_SHOWN = 8


def parse_material_geojson(
    data: bytes,
    *,
    class_property: str = "soil_class",
    class_mapping: Mapping[str, str | None] | None = None,
    placement: Placement | None = None,
) -> MaterialMap:
    """Read a GeoJSON FeatureCollection of soil zones into per-class regions in site metres.

    Parameters
    ----------
    data
        The file's bytes (UTF-8 JSON).
    class_property
        Feature property that holds the soil class.
    class_mapping
        File value (as text) -> soil-class id, or None to leave such features out.
    placement
        The site's CRS and the upload's ``crs``; default an unreferenced site and no ``crs``.

    Returns
    -------
    MaterialMap
        Polygon form: soil-class id -> region in site metres.

    Raises
    ------
    UnknownSoilClassError
        Features whose class is no soil class, naming the values and feature indexes (0-based).
    MaterialMapError
        Not JSON (with its line), not a FeatureCollection of polygons, a self-intersecting or
        otherwise invalid polygon, a missing class property, a bad mapping, or classes that overlap.
    CrsError
        An unknown CRS, or one the site cannot place (see :mod:`.site_placement`).
    """
    document = _load_json(data)
    features = _features(document)
    mapping = _checked_mapping(class_mapping)
    geometries = [_polygonal(feature, index) for index, feature in enumerate(features)]
    classes, skipped = _classes(features, class_property, mapping)
    source = resolve_source_crs(
        placement or Placement(), _declared_crs(document), label="The GeoJSON", default=RFC_7946_CRS
    )
    notes: list[str] = [source.note]
    if skipped:
        notes.append(f"Left out {len(skipped)} feature(s) whose class maps to nothing (features {_list(skipped)}).")
    kept = [index for index in range(len(features)) if index not in skipped]
    if not kept:
        raise MaterialMapError("The GeoJSON holds no feature with a soil class.")
    if source.transform is not None:
        geometries = [_transformed(geometry, source.transform) for geometry in geometries]
        notes.extend(source.operation_notes())
    regions: dict[str, BaseGeometry] = {}
    for class_id in SOIL_CLASS_IDS:
        members = [geometries[index] for index in kept if classes[index] == class_id]
        if members:
            regions[class_id] = shapely.union_all(members)
    _check_overlaps(regions, notes)
    return MaterialMap(source_format="geojson", regions_m=regions, crs=source.label, notes=tuple(notes))


def _transformed(geometry: BaseGeometry, transform: SiteTransform) -> BaseGeometry:
    def to_site(points: np.ndarray) -> np.ndarray:
        x_m, y_m = transform.forward(points[:, 0], points[:, 1])
        return np.column_stack([x_m, y_m])

    return shapely.transform(geometry, to_site)


def _load_json(data: bytes) -> Any:
    try:
        return json.loads(data.decode("utf-8-sig"))
    except UnicodeDecodeError as error:
        raise MaterialMapError(f"The GeoJSON is not UTF-8 text (byte {error.start}); save it as UTF-8.") from None
    except json.JSONDecodeError as error:
        raise MaterialMapError(
            f"GeoJSON line {error.lineno}, column {error.colno}: the file is not valid JSON ({error.msg}).",
            line=error.lineno,
            column=error.colno,
        ) from None


def _features(document: Any) -> list[dict[str, Any]]:
    if not isinstance(document, dict) or document.get("type") != "FeatureCollection":
        kind = document.get("type") if isinstance(document, dict) else type(document).__name__
        raise MaterialMapError(f"The GeoJSON is a {kind!r}; a material map is a FeatureCollection of polygons.")
    features = document.get("features")
    if not isinstance(features, list) or not features:
        raise MaterialMapError("The GeoJSON FeatureCollection holds no features.")
    for index, feature in enumerate(features):
        if not isinstance(feature, dict) or feature.get("type") != "Feature":
            raise MaterialMapError(f"GeoJSON feature {index} is not a Feature object.", field="features")
    return features


def _polygonal(feature: dict[str, Any], index: int) -> BaseGeometry:
    geometry = feature.get("geometry")
    kind = geometry.get("type") if isinstance(geometry, dict) else None
    if kind not in ("Polygon", "MultiPolygon"):
        raise MaterialMapError(
            f"GeoJSON feature {index} is a {kind or 'feature without geometry'}; a material zone must be a "
            "Polygon or MultiPolygon.",
            field="features",
        )
    try:
        polygon = shape(geometry)
    except Exception as error:  # shapely raises ValueError/TypeError/GEOSException on bad coordinate nesting
        raise MaterialMapError(
            f"GeoJSON feature {index}: its {kind} coordinates are malformed ({error}).", field="features"
        ) from None
    coordinates = shapely.get_coordinates(polygon)
    if polygon.is_empty or not np.isfinite(coordinates).all():
        raise MaterialMapError(f"GeoJSON feature {index}: its {kind} is empty or has non-finite coordinates.")
    if not polygon.is_valid:
        # A bowtie's two lobes, or a ring that crosses itself, have no one reading: guessing the zone
        # (shapely.make_valid) would put soil where the surveyor did not (decision #504).
        raise MaterialMapError(
            f"GeoJSON feature {index}: its {kind} outline is not a valid polygon ({shapely.is_valid_reason(polygon)}, "
            "in the file's coordinates). Redraw it so its edges do not cross and its holes lie inside it; "
            "nothing was stored.",
            field="file",
        )
    return polygon


def _checked_mapping(class_mapping: Mapping[str, str | None] | None) -> dict[str, str | None]:
    mapping: dict[str, str | None] = {}
    for key, target in (class_mapping or {}).items():
        class_id = None if target is None else normalise_soil_class(str(target))
        if target is not None and class_id is None:
            raise MaterialMapError(
                f"The class mapping sends {key!r} to {target!r}, which is not a soil class; "
                f"use one of {', '.join(SOIL_CLASS_IDS)} (or nothing, to leave those features out).",
                field="class_mapping",
            )
        mapping[str(key)] = class_id
    return mapping


def _classes(
    features: list[dict[str, Any]], class_property: str, mapping: dict[str, str | None]
) -> tuple[list[str | None], set[int]]:
    """Soil-class id per feature (None where mapped to nothing), and the indexes mapped to nothing."""
    classes: list[str | None] = []
    skipped: set[int] = set()
    missing: list[int] = []
    unknown: dict[str, list[int]] = {}
    for index, feature in enumerate(features):
        properties = feature.get("properties") or {}
        if class_property not in properties:
            missing.append(index)
            classes.append(None)
            continue
        value = properties[class_property]
        text = str(value)
        if text in mapping:
            class_id = mapping[text]
            if class_id is None:
                skipped.add(index)
        elif isinstance(value, int) and not isinstance(value, bool) and 0 <= value < len(SOIL_CLASS_IDS):
            class_id = SOIL_CLASS_IDS[value]
        else:
            class_id = normalise_soil_class(text) if value is not None else None
            if class_id is None:
                unknown.setdefault(text, []).append(index)
        classes.append(class_id)
    if missing:
        names = sorted({name for feature in features for name in (feature.get("properties") or {})})
        raise MaterialMapError(
            f"GeoJSON feature(s) {_list(missing)} have no {class_property!r} property, which should hold the soil "
            f"class; the features' properties are {', '.join(names) or 'none'}. Choose the property that holds it.",
            field="class_property",
        )
    if unknown:
        found = "; ".join(f"{value!r} (feature(s) {_list(indexes)})" for value, indexes in unknown.items())
        raise UnknownSoilClassError(
            f"The GeoJSON's {class_property!r} values are not soil classes: {found}. Use one of "
            f"{', '.join(SOIL_CLASS_IDS)}, or map the file's values to them.",
            values=tuple(unknown),
            locations=tuple(tuple(str(index) for index in indexes) for indexes in unknown.values()),
            field="class_mapping",
        )
    return classes, skipped


def _declared_crs(document: dict[str, Any]) -> str | None:
    crs = document.get("crs")
    if not isinstance(crs, dict):
        return None
    properties = crs.get("properties")
    name = properties.get("name") if isinstance(properties, dict) else None
    return str(name) if name is not None else None


def _check_overlaps(regions: dict[str, BaseGeometry], notes: list[str]) -> None:
    total_m2 = sum(region.area for region in regions.values())
    ids = list(regions)
    overlaps = [
        (regions[a].intersection(regions[b]).area, a, b)
        for position, a in enumerate(ids)
        for b in ids[position + 1 :]
        if regions[a].intersects(regions[b])
    ]
    overlap_m2 = sum(area for area, _, _ in overlaps)
    if overlap_m2 > _OVERLAP_TOLERANCE_FRACTION * total_m2:
        area, a, b = max(overlaps)
        raise MaterialMapError(
            f"The GeoJSON's soil zones overlap by {overlap_m2:,.0f} m^2 in total ({a} and {b} by {area:,.0f} m^2); "
            "each place on the site must have one soil class, so fix the zones where they overlap."
        )
    if overlap_m2 > 0.0:
        notes.append(f"Soil zones of different classes overlap by {overlap_m2:,.1f} m^2 (counted in both).")


def _list(indexes: list[int] | set[int]) -> str:
    ordered = sorted(indexes)
    shown = ", ".join(str(index) for index in ordered[:_FEATURES_SHOWN])
    return shown + (f" and {len(ordered) - _FEATURES_SHOWN} more" if len(ordered) > _FEATURES_SHOWN else "")
