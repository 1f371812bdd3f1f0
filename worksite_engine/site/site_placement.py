"""Placing an upload on its site: which CRS its coordinates are in, and taking them into site metres.

The source CRS of an upload is, in this order of authority:

1. the CRS the file declares (GeoTIFF geokeys, LandXML ``<CoordinateSystem>``, GeoJSON ``crs``);
2. the upload's ``crs`` option (an EPSG code or other CRS name, or ``"site"``: already site
   coordinates); when the file declares one too, the two must be the same CRS;
3. for GeoJSON, RFC 7946's default, WGS 84 longitude/latitude (``OGC:CRS84``);
4. otherwise: site coordinates on an unreferenced site; refused on a site with a CRS, since the
   planner cannot tell survey coordinates from site coordinates.

An unreferenced site (a local engineering grid) cannot place a file in a geodetic CRS; the upload
is refused with a sentence saying to give the site a CRS, or to upload the file with ``crs=site``.

Grids whose source is the site's own base CRS (and an unrotated site) keep their cells, shifted
and scaled. Any other grid is resampled (:mod:`.grid_resampling`).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np
from pyproj import CRS

from worksite_engine.site.decoded_size import UNBOUNDED, DecodedSizeLimits
from worksite_engine.site.errors import CrsError
from worksite_engine.site.grid_resampling import SourceGrid, place_grid
from worksite_engine.site.linear_units import elevation_clause, metres_per_unit
from worksite_engine.site.site_crs import (
    SITE_COORDINATES,
    UNREFERENCED_SITE,
    SiteCrs,
    SiteTransform,
    crs_label,
    parse_crs,
)
from worksite_engine.site.terrain_surface import TerrainSurface

RFC_7946_CRS = "OGC:CRS84"


@dataclass(frozen=True)
class Placement:
    """Where an upload goes: the site's CRS, and the CRS the upload form gave (None: not given)."""

    site: SiteCrs = UNREFERENCED_SITE
    requested_crs: str | None = None


@dataclass(frozen=True)
class SourceCrs:
    """The CRS an upload's coordinates are in, resolved: a transform into site metres, or None (site coordinates).

    ``note`` says where the CRS came from; ``label`` names it for the summary (``None`` for site coordinates).
    """

    transform: SiteTransform | None
    note: str

    @property
    def label(self) -> str | None:
        return None if self.transform is None else crs_label(self.transform.source)

    def operation_notes(self) -> list[str]:
        """After placing: which operation PROJ used and how accurate it is, and whether the upload lies outside
        the site CRS's area of use (nothing for site coordinates)."""
        if self.transform is None:
            return []
        notes = (self.transform.operation_note(), self.transform.area_of_use_note())
        return [note for note in notes if note is not None]


def resolve_source_crs(
    placement: Placement, declared: str | None, *, label: str, default: str | None = None
) -> SourceCrs:
    """The source CRS of an upload, by the rules of the module docstring.

    Parameters
    ----------
    placement
        The site's CRS and the upload's ``crs`` option.
    declared
        The CRS the file declares, as written (None: it declares none).
    label
        The file's kind for sentences ("The GeoTIFF", "The LandXML file").
    default
        The format's own default CRS when it declares none (GeoJSON: ``OGC:CRS84``).

    Raises
    ------
    CrsError
        An unknown CRS, a file and a form that disagree, a geodetic CRS on an unreferenced site,
        or no CRS for a file on a site that has one.
    """
    requested = placement.requested_crs.strip() if placement.requested_crs else None
    site_coordinates = requested is not None and requested.lower() == SITE_COORDINATES
    requested_crs = None if requested is None or site_coordinates else parse_crs(requested, what="The upload's crs")
    declared_crs, unreadable_note = _declared(declared, label, requested_crs)
    if declared_crs is not None and site_coordinates:
        raise CrsError(
            f"{label} declares {crs_label(declared_crs)}, but the upload says its coordinates are site coordinates; "
            "leave crs empty to transform it from the CRS it declares.",
            field="crs",
        )
    if (
        declared_crs is not None
        and requested_crs is not None
        and not declared_crs.equals(requested_crs, ignore_axis_order=True)
    ):
        raise CrsError(
            f"{label} declares {crs_label(declared_crs)} but the upload says {crs_label(requested_crs)}; "
            "leave crs empty, or correct the file.",
            field="crs",
        )
    source: CRS | None = declared_crs or requested_crs
    if declared_crs is not None:
        how = f"{label} declares {crs_label(declared_crs)}"
    elif requested_crs is not None:
        how = unreadable_note or f"{label} declares no CRS"
        how += f"; read in {crs_label(requested_crs)}, as the upload says"
    elif default is not None and not site_coordinates:
        source = parse_crs(default, what="The format's default CRS", field=None)
        how = f"{label} declares no CRS, so it is in {crs_label(source)} (the format's default)"
    else:
        source = None
        how = ""
    if source is None:
        if placement.site.epsg is not None and not site_coordinates:
            raise CrsError(
                f"{label} does not say which coordinate reference system its coordinates are in, and the site is on "
                f"{placement.site.describe()}; give the file's CRS in the upload's crs (for example EPSG:32632), "
                "or crs=site if its coordinates are already site coordinates.",
                field="crs",
            )
        said = "as the upload says" if site_coordinates else "as the file declares no CRS"
        return SourceCrs(None, f"{label}'s coordinates were taken as site coordinates ({said}).")
    if placement.site.epsg is None:
        remedy = (
            ""
            if declared_crs is not None
            else ", or upload the file with crs=site if its coordinates are already site coordinates"
        )
        raise CrsError(
            f"{label} is in {crs_label(source)}, but this site has no coordinate reference system (an unreferenced "
            f"local grid), so it cannot be placed; give the site a CRS (an EPSG code, or a local grid on one){remedy}.",
            field="crs",
        )
    source, horizontal_note = _horizontal(source, label)
    transform = SiteTransform(source, placement.site)
    return SourceCrs(transform, f"{how}.{horizontal_note} {transform.describe()}")


def _declared(declared: str | None, label: str, requested: CRS | None) -> tuple[CRS | None, str | None]:
    """The file's declared CRS, or None; a declaration PROJ cannot read gives way to the upload's crs, if any."""
    if not declared:
        return None, None
    try:
        return parse_crs(declared, what=f"{label}'s declared CRS", field=None), None
    except CrsError as error:
        if requested is None:
            raise CrsError(f"{error} Or give the file's CRS in the upload's crs.", field="crs") from None
        shown = declared if len(declared) <= 60 else declared[:57] + "..."
        return None, f"{label} declares a CRS PROJ cannot read ({shown!r})"


def _horizontal(source: CRS, label: str) -> tuple[CRS, str]:
    """The horizontal part of a compound CRS (heights are not transformed); refuses a CRS with no map position."""
    if source.is_compound:
        horizontal = source.sub_crs_list[0]
        return (
            horizontal,
            f" Its heights were read as given (vertical datums are not transformed); x, y are {horizontal.name}.",
        )
    if not (source.is_projected or source.is_geographic):
        raise CrsError(
            f"{label}'s CRS {crs_label(source)} gives no map position (it is vertical, geocentric or engineering); "
            "give the CRS of its eastings and northings, or longitudes and latitudes, in the upload's crs.",
            field="crs",
        )
    return source, ""


def place_terrain(
    surface: TerrainSurface, source: SourceCrs, label: str, limits: DecodedSizeLimits = UNBOUNDED
) -> TerrainSurface:
    """``surface`` (as its parser read it: x, y in its file unit times that unit's metres) in site metres.

    A TIN's points are transformed one by one; a grid is placed by :func:`~.grid_resampling.place_grid`
    (a resampled grid bounded by ``limits``' cells).
    With a CRS, the CRS's axis unit governs x and y (the file's unit still governs elevations); the parser's
    notes on its units then give way to one sentence saying both (decision #816).
    """
    notes = [*surface.notes, source.note]
    transform = source.transform
    if transform is None:
        return dataclasses.replace(surface, crs=None, notes=tuple(notes))
    file_m_per_unit = metres_per_unit(surface.source_linear_unit)
    crs_m_per_unit = transform.source_m_per_unit
    if crs_m_per_unit is not None and crs_m_per_unit != file_m_per_unit:
        notes = [note for note in notes if note not in surface.unit_notes]
        z_unit = surface.elevation_linear_unit or surface.source_linear_unit
        notes.append(
            f"{label}'s x and y were read in its CRS's unit (1 unit = {crs_m_per_unit!r} m), not in "
            f"{surface.source_linear_unit}; {elevation_clause(z_unit)}."
        )
    if surface.kind == "tin":
        assert surface.vertices_m is not None
        vertices = np.array(surface.vertices_m)
        x_m, y_m = transform.forward(vertices[:, 0] / file_m_per_unit, vertices[:, 1] / file_m_per_unit)
        vertices[:, 0], vertices[:, 1] = x_m, y_m
        notes.extend(source.operation_notes())
        return dataclasses.replace(surface, vertices_m=vertices, crs=source.label, notes=tuple(notes))
    assert surface.elevation_m is not None and surface.cell_size_m is not None
    nrows = surface.elevation_m.shape[0]
    cell = surface.cell_size_m / file_m_per_unit
    grid = SourceGrid(
        surface.elevation_m,
        surface.x0_m / file_m_per_unit,
        surface.y0_m / file_m_per_unit + nrows * cell,
        cell,
        cell,
    )
    placed = place_grid(grid, transform, file_m_per_unit, label, limits)
    if placed.note:
        notes.append(placed.note)
    notes.extend(source.operation_notes())
    return dataclasses.replace(
        surface,
        elevation_m=placed.elevation_m,
        cell_size_m=placed.cell_size_m,
        x0_m=placed.x0_m,
        y0_m=placed.y0_m,
        crs=source.label,
        notes=tuple(notes),
    )
