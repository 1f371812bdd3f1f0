"""LandXML 1.x TIN surfaces (``<Surfaces><Surface><Definition surfType="TIN">``).

Elements are matched on their local names, so LandXML 1.0, 1.1 and 1.2
namespaces (or none) all read. Everything that is not a surface (CgPoints,
Parcels, Alignments, PipeNetworks ...) is passed over.

- ``<P id="..">`` holds "northing easting elevation" (the LandXML order); the
  surface keeps x = easting, y = northing.
- ``<F>`` lists three point ids; ``<F i="1">`` marks an invisible face (a hole
  or outside the boundary), which is left out and counted.
- ``<Units><Metric|Imperial linearUnit=..>`` gives the unit (``elevationUnit``,
  when present, the unit of elevations); values are converted to metres.

The reader runs on expat (``xml.parsers.expat``), the parser under
``xml.etree.ElementTree``, directly: ElementTree does not report the line an
element starts on, and the error messages need it ("LandXML line 7762: ...").
Documents that declare entities are refused: a terrain export never needs
them, and refusing them closes the entity-expansion attacks on an upload form.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal
from xml.parsers import expat

import numpy as np

from worksite_engine.site.decoded_size import UNBOUNDED, DecodedSizeLimits
from worksite_engine.site.errors import SurfaceChoiceRequiredError, TerrainFileError
from worksite_engine.site.linear_units import conversion_notes, metres_per_unit
from worksite_engine.site.terrain_checks import check_tin
from worksite_engine.site.terrain_surface import TerrainSurface
from worksite_engine.site.tin_geometry import drop_unused_vertices


@dataclass
class _SurfaceData:
    """Raw text of one surface's points and faces, with the line each came from."""

    name: str
    line: int
    surf_type: str | None = None
    point_ids: list[str] = field(default_factory=list)
    point_texts: list[str] = field(default_factory=list)
    point_lines: list[int] = field(default_factory=list)
    face_texts: list[str] = field(default_factory=list)
    face_lines: list[int] = field(default_factory=list)
    invisible_face_count: int = 0


class _LandXmlReader:
    """Expat handlers that collect the units, CRS, surface names and the one surface wanted."""

    def __init__(
        self, parser: expat.XMLParserType, surface_name: str | None, limits: DecodedSizeLimits = UNBOUNDED
    ) -> None:
        self.parser = parser
        self.wanted_name = surface_name
        self.limits = limits
        self.stack: list[str] = []
        self.root: str | None = None
        self.linear_unit: str | None = None
        self.elevation_unit: str | None = None
        self.units_line: int | None = None
        self.crs: str | None = None  # epsgCode as EPSG:<code>, or ogcWktCode
        self.crs_name: str | None = None  # a <CoordinateSystem> without either: its name, for a note
        self.crs_seen = False
        self.surface_names: list[str] = []
        self.kept: list[_SurfaceData] = []
        self.current: _SurfaceData | None = None  # the surface being collected, if any
        self.text: list[str] | None = None  # text of the <P>/<F> being read
        self.element_line = 0
        self.element_id: str | None = None

    def start(self, name: str, attrs: dict[str, str]) -> None:
        local = name.rsplit(" ", 1)[-1]
        line = self.parser.CurrentLineNumber
        parent = self.stack[-1] if self.stack else None
        self.stack.append(local)
        if self.root is None:
            self.root = local
            return
        if local in ("Metric", "Imperial") and parent == "Units":
            self.linear_unit = attrs.get("linearUnit")
            self.elevation_unit = attrs.get("elevationUnit")
            self.units_line = line
        elif local == "CoordinateSystem" and not self.crs_seen:
            self.crs_seen = True
            epsg = (attrs.get("epsgCode") or "").strip()
            wkt = (attrs.get("ogcWktCode") or "").strip()
            if epsg and not epsg.upper().startswith("EPSG:"):
                epsg = f"EPSG:{epsg}"
            self.crs = epsg or wkt or None
            self.crs_name = attrs.get("name") or attrs.get("desc") or attrs.get("horizontalDatum")
        elif local == "Surface" and parent == "Surfaces":
            name_attr = attrs.get("name", f"surface {len(self.surface_names) + 1}")
            self.surface_names.append(name_attr)
            # Without a name only the first surface is kept: a second one means the caller must choose.
            keep = name_attr == self.wanted_name if self.wanted_name is not None else len(self.surface_names) == 1
            self.current = _SurfaceData(name_attr, line) if keep else None
            if self.current is not None:
                self.kept.append(self.current)
        elif self.current is not None:
            if local == "Definition" and parent == "Surface":
                self.current.surf_type = attrs.get("surfType")
            elif local == "P" and parent == "Pnts":
                self.text, self.element_line, self.element_id = [], line, attrs.get("id")
            elif local == "F" and parent == "Faces":
                if attrs.get("i", "0").strip() == "1":
                    self.current.invisible_face_count += 1  # invisible: not read, so not checked either
                else:
                    self.text, self.element_line = [], line

    def end(self, name: str) -> None:
        local = self.stack.pop()
        if local == "Surface" and self.stack and self.stack[-1] == "Surfaces":
            self.current = None
        elif self.text is not None and local in ("P", "F") and self.current is not None:
            text = "".join(self.text)
            if local == "P":
                if self.element_id is None:
                    raise TerrainFileError(
                        f"LandXML line {self.element_line}: point has no id, so no face can refer to it.",
                        line=self.element_line,
                    )
                self.current.point_ids.append(self.element_id.strip())
                self.current.point_texts.append(text)
                self.current.point_lines.append(self.element_line)
                self._check_count("points", len(self.current.point_ids))
            else:
                self.current.face_texts.append(text)
                self.current.face_lines.append(self.element_line)
                self._check_count("faces", len(self.current.face_texts))
            self.text = None

    def _check_count(self, unit: Literal["points", "faces"], count: int) -> None:
        """Stop reading as soon as the surface holds one more point or face than the limit allows."""
        limit = self.limits.limit(unit)
        if limit is not None and count > limit and self.current is not None:
            subject = f"LandXML surface {self.current.name!r} (line {self.current.line})"
            self.limits.check(unit, count, subject, at_least=True)

    def characters(self, data: str) -> None:
        if self.text is not None:
            self.text.append(data)


def parse_landxml(
    data: bytes,
    *,
    surface_name: str | None = None,
    linear_unit: str | None = None,
    limits: DecodedSizeLimits = UNBOUNDED,
) -> TerrainSurface:
    """Read one TIN surface from a LandXML file, in metres.

    Parameters
    ----------
    data
        The file's bytes.
    surface_name
        Surface to read when the file holds several (the ``name`` attribute).
    linear_unit
        Unit of the coordinates if the file has no ``<Units>`` element; if the
        file declares one, this must agree with it.
    limits
        The most points and faces the surface may hold; counted while the file is read, which stops
        at the first one over.

    Returns
    -------
    TerrainSurface
        A TIN with vertices in m (x = easting, y = northing, z = elevation).

    Raises
    ------
    SurfaceChoiceRequiredError
        The file holds several surfaces and ``surface_name`` is None.
    TerrainFileError
        Malformed XML (with its line), no or unknown surface, undefined points,
        non-finite coordinates, unknown or conflicting units, no faces, or a
        surface with no plan extent.
    DecodedSizeError
        The surface holds more points or faces than ``limits`` allow.
    """
    parser = expat.ParserCreate(namespace_separator=" ")
    parser.buffer_text = True
    parser.buffer_size = 1 << 16
    reader = _LandXmlReader(parser, surface_name, limits)
    parser.StartElementHandler = reader.start
    parser.EndElementHandler = reader.end
    parser.CharacterDataHandler = reader.characters

    def refuse_entities(*_args: object) -> None:
        line = parser.CurrentLineNumber
        raise TerrainFileError(
            f"LandXML line {line}: the file declares XML entities, which terrain exports never need; "
            "export the surface again without a DOCTYPE.",
            line=line,
        )

    parser.EntityDeclHandler = refuse_entities
    try:
        parser.Parse(data, True)
    except expat.ExpatError as error:
        reason = expat.errors.messages[error.code]
        raise TerrainFileError(
            f"LandXML line {error.lineno}: the file is not well-formed XML ({reason}, column {error.offset + 1}); "
            "it may be truncated or damaged, so export it again.",
            line=error.lineno,
            column=error.offset + 1,
        ) from None
    if reader.root != "LandXML":
        raise TerrainFileError(
            f"The file is XML but not LandXML: its root element is <{reader.root}>, not <LandXML>.", line=1
        )
    surface = _chosen_surface(reader, surface_name)
    unit, z_unit, xy_factor, z_factor, unit_notes = _units(reader, linear_unit)
    vertices_m, line_of_point = _points(surface, xy_factor, z_factor)
    faces, face_notes = _faces(surface, line_of_point)
    label = f"LandXML surface {surface.name!r}"
    if len(faces) == 0:
        raise TerrainFileError(
            f"{label} (line {surface.line}) has no visible faces; export it as a TIN with its triangles.",
            line=surface.line,
        )
    vertices_m, faces, unused = drop_unused_vertices(vertices_m, faces)
    check_tin(vertices_m, faces, label)
    notes = ["Points read as northing, easting, elevation (the LandXML order).", *unit_notes, *face_notes]
    if reader.crs is None and reader.crs_seen:
        notes.append(
            f"The file's <CoordinateSystem> ({reader.crs_name or 'unnamed'}) gives no epsgCode or ogcWktCode, "
            "so its CRS counts as undeclared."
        )
    if surface.invisible_face_count:
        notes.append(f'Skipped {surface.invisible_face_count} face(s) marked invisible (i="1").')
    if unused:
        notes.append(f"Dropped {unused} point(s) that no face uses.")
    return TerrainSurface(
        source_format="landxml",
        source_linear_unit=unit,
        vertices_m=vertices_m,
        faces=faces,
        surface_name=surface.name,
        crs=reader.crs,
        notes=tuple(notes),
        skipped_invisible_face_count=surface.invisible_face_count,
        unit_notes=tuple(unit_notes),
        elevation_linear_unit=None if z_unit == unit else z_unit,
    )


def _chosen_surface(reader: _LandXmlReader, surface_name: str | None) -> _SurfaceData:
    names = tuple(reader.surface_names)
    if not names:
        raise TerrainFileError(
            "The LandXML file holds no <Surface> (only points, parcels, alignments or the like); "
            "export the terrain as a TIN surface."
        )
    listed = ", ".join(repr(name) for name in names)
    if surface_name is None and len(names) > 1:
        raise SurfaceChoiceRequiredError(
            f"The LandXML file holds {len(names)} surfaces ({listed}); choose which one to use.",
            surface_names=names,
        )
    if not reader.kept:
        raise TerrainFileError(
            f"The LandXML file has no surface named {surface_name!r}; its surfaces are {listed}.",
            field="surface_name",
        )
    if len(reader.kept) > 1:
        raise TerrainFileError(
            f"The LandXML file has {len(reader.kept)} surfaces named {surface_name!r} (lines "
            f"{', '.join(str(s.line) for s in reader.kept)}); rename them so each name is unique.",
            field="surface_name",
        )
    surface = reader.kept[0]
    if surface.surf_type is not None and surface.surf_type.strip().upper() != "TIN":
        raise TerrainFileError(
            f"LandXML line {surface.line}: surface {surface.name!r} is a {surface.surf_type!r} surface; "
            "only TIN surfaces can be read, so export it as a TIN.",
            line=surface.line,
        )
    return surface


def _units(reader: _LandXmlReader, linear_unit: str | None) -> tuple[str, str, float, float, list[str]]:
    """Unit names for x/y and for z, metres per unit for each, and the notes on how they were read."""
    if reader.linear_unit is None:
        if linear_unit is None:
            raise TerrainFileError(
                "The LandXML file does not declare its units (no <Units> element); "
                "say which linear unit its coordinates are in.",
                field="linear_unit",
            )
        factor = metres_per_unit(linear_unit)
        notes = [f"Units not declared in the file; read as {linear_unit}, as chosen."]
        return linear_unit, linear_unit, factor, factor, notes
    line = reader.units_line
    try:
        xy_factor = metres_per_unit(reader.linear_unit, field="linearUnit")
        z_unit = reader.elevation_unit or reader.linear_unit
        z_factor = metres_per_unit(z_unit, field="elevationUnit")
    except TerrainFileError as error:
        raise TerrainFileError(f"LandXML line {line}: {error}", line=line, field=error.field) from None
    if linear_unit is not None and metres_per_unit(linear_unit) != xy_factor:
        raise TerrainFileError(
            f"The LandXML file declares its unit as {reader.linear_unit!r} (line {line}) but the upload says "
            f"{linear_unit!r}; leave the unit choice empty or correct the file.",
            line=line,
            field="linear_unit",
        )
    return reader.linear_unit, z_unit, xy_factor, z_factor, conversion_notes(reader.linear_unit, z_unit)


def _points(surface: _SurfaceData, xy_factor: float, z_factor: float) -> tuple[np.ndarray, dict[str, int]]:
    """Vertices in m (easting, northing, elevation) and the index of each point id."""
    coordinates = np.empty((len(surface.point_texts), 3), dtype=np.float64)
    for index, (text, line) in enumerate(zip(surface.point_texts, surface.point_lines, strict=True)):
        values = text.split()
        if len(values) != 3:
            raise TerrainFileError(
                f"LandXML line {line}: point holds {len(values)} number(s); a TIN point needs three "
                "(northing easting elevation).",
                line=line,
            )
        try:
            northing, easting, elevation = (float(value) for value in values)
        except ValueError:
            raise TerrainFileError(
                f"LandXML line {line}: point {text.strip()!r} is not three numbers (northing easting elevation).",
                line=line,
            ) from None
        coordinates[index] = (easting, northing, elevation)
    bad = np.flatnonzero(~np.isfinite(coordinates).all(axis=1))
    if bad.size:
        line = surface.point_lines[int(bad[0])]
        raise TerrainFileError(
            f"LandXML line {line}: point {surface.point_ids[int(bad[0])]} has a non-finite coordinate "
            f"({surface.point_texts[int(bad[0])].strip()}); {bad.size} point(s) are affected.",
            line=line,
        )
    index_of_id: dict[str, int] = {}
    for index, point_id in enumerate(surface.point_ids):
        if index_of_id.setdefault(point_id, index) != index:
            line = surface.point_lines[index]
            first = surface.point_lines[index_of_id[point_id]]
            raise TerrainFileError(
                f"LandXML line {line}: point id {point_id} is defined twice (first on line {first}); ids must be "
                "unique.",
                line=line,
            )
    coordinates[:, :2] *= xy_factor
    coordinates[:, 2] *= z_factor
    return coordinates, index_of_id


def _faces(surface: _SurfaceData, index_of_id: dict[str, int]) -> tuple[np.ndarray, list[str]]:
    """Visible faces as vertex indexes, with faces that repeat a point dropped."""
    faces = np.empty((len(surface.face_texts), 3), dtype=np.int64)
    for row, (text, line) in enumerate(zip(surface.face_texts, surface.face_lines, strict=True)):
        ids = text.split()
        if len(ids) != 3:
            raise TerrainFileError(
                f"LandXML line {line}: face lists {len(ids)} point(s); a TIN face lists exactly three.", line=line
            )
        for column, point_id in enumerate(ids):
            index = index_of_id.get(point_id)
            if index is None:
                raise TerrainFileError(
                    f"LandXML line {line}: face refers to point {point_id}, which the file does not define.",
                    line=line,
                )
            faces[row, column] = index
    repeated = (faces[:, 0] == faces[:, 1]) | (faces[:, 1] == faces[:, 2]) | (faces[:, 0] == faces[:, 2])
    notes = []
    if repeated.any():
        notes.append(f"Dropped {int(repeated.sum())} face(s) that name the same point twice (they have no area).")
        faces = faces[~repeated]
    return faces, notes
