"""Bounds on what an upload decodes to (cells, points, faces), checked before the bulk is decoded.

The bytes sent say little about the memory a file needs once read: a Deflate-compressed GeoTIFF of
constant values inflates a thousandfold, and a LandXML, mesh or CSV turns each few bytes into Python
objects of tens of bytes. Each parser therefore counts what it is about to build from the file's
header (GeoTIFF tags, the ESRI ASCII header, the .npy header, a PLY/STL header, the CSV's lines)
or while it streams (LandXML), and refuses with :class:`DecodedSizeError` before it allocates.

The limits are plain numbers the caller passes in (the service's settings); ``None`` (the default
of every parser) means unbounded, for files already accepted or read from the local disk.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

from worksite_engine.site.errors import SiteFileError

DecodedUnit = Literal["cells", "points", "faces"]

# What the site manager can do about each kind of excess.
_REMEDY: dict[DecodedUnit, str] = {
    "cells": "resample it to a coarser cell or clip it to the site",
    "points": "thin the points or clip the surface to the site",
    "faces": "decimate the mesh or clip it to the site",
}


class DecodedSizeError(SiteFileError):
    """An upload would decode to more cells, points or faces than the caller allows.

    ``unit`` is ``"cells"``, ``"points"`` or ``"faces"``; ``count`` what the file declares (or the
    count at which reading stopped, with ``at_least`` True); ``limit`` the bound it exceeds.
    """

    def __init__(self, message: str, *, unit: DecodedUnit, count: int, limit: int, at_least: bool = False) -> None:
        super().__init__(message, field="file")
        self.unit = unit
        self.count = count
        self.limit = limit
        self.at_least = at_least


@dataclass(frozen=True)
class DecodedSizeLimits:
    """The most cells (grids), points and faces (TINs, meshes) one upload may decode to; None: no bound."""

    max_cells: int | None = None
    max_points: int | None = None
    max_faces: int | None = None

    def limit(self, unit: DecodedUnit) -> int | None:
        return {"cells": self.max_cells, "points": self.max_points, "faces": self.max_faces}[unit]

    def check(
        self,
        unit: DecodedUnit,
        count: int,
        subject: str,
        *,
        shape: tuple[int, int] | None = None,
        at_least: bool = False,
    ) -> None:
        """Refuse ``count`` ``unit`` over the limit.

        ``subject`` names what holds them ("The GeoTIFF", "LandXML surface 'EG'"); ``shape`` is a grid's
        (rows, columns); ``at_least`` says reading stopped at ``count``, so the file holds more.
        """
        limit = self.limit(unit)
        if limit is None or count <= limit:
            return
        if shape is not None:
            found = f"{subject} is {shape[0]:,} x {shape[1]:,} = {count:,} {unit}"
        elif at_least:
            found = f"{subject} holds more than {limit:,} {unit}"
        else:
            found = f"{subject} holds {count:,} {unit}"
        raise DecodedSizeError(
            f"{found}; the service takes at most {limit:,} {unit} in one upload: {_REMEDY[unit]}.",
            unit=unit,
            count=count,
            limit=limit,
            at_least=at_least,
        )

    def check_cells(self, nrows: int, ncols: int, subject: str) -> None:
        """Refuse a grid of ``nrows`` x ``ncols`` over the cell limit; ``subject`` names it ("The GeoTIFF")."""
        self.check("cells", nrows * ncols, subject, shape=(nrows, ncols))


UNBOUNDED = DecodedSizeLimits()
