"""Errors raised while reading site uploads (terrain files, material maps).

All derive from :class:`SiteFileError`, itself a
:class:`~worksite_engine.errors.WorksiteInputError`, so the web service turns
them into an HTTP 4xx. ``line``/``column`` say where in the file the problem
is (1-based, ``None`` when it is not one place) and ``field`` names the upload
option or file field at fault, so a form can highlight it.
"""

from __future__ import annotations

from collections.abc import Callable

from worksite_engine.errors import WorksiteInputError


class SiteFileError(WorksiteInputError):
    """An uploaded site file (terrain or material map) cannot be used as given."""

    def __init__(
        self, message: str, *, line: int | None = None, column: int | None = None, field: str | None = None
    ) -> None:
        super().__init__(message, field)
        self.line = line
        self.column = column


# The error a shared reader raises: the caller's own subclass, so a height grid and a material grid refuse alike.
ErrorType = Callable[..., SiteFileError]


class TerrainFileError(SiteFileError):
    """A terrain upload is malformed, inconsistent, or in a unit/CRS the engine cannot use."""


class SurfaceChoiceRequiredError(TerrainFileError):
    """A LandXML file holds several surfaces and the upload did not say which one to use.

    ``surface_names`` lists them, in file order, so the caller can ask.
    """

    def __init__(self, message: str, *, surface_names: tuple[str, ...]) -> None:
        super().__init__(message, field="surface_name")
        self.surface_names = surface_names


class MaterialMapError(SiteFileError):
    """A material (soil) map upload is malformed or cannot be placed on the site."""


class UnknownSoilClassError(MaterialMapError):
    """A material map names soil classes that are not in ``SOIL_CLASS_IDS``.

    ``values`` are the offending values as written in the file; ``locations``
    are, for each value, where it occurs (GeoJSON feature indexes, 0-based, or
    grid cells as ``"row r, column c"``).
    """

    def __init__(
        self, message: str, *, values: tuple[str, ...], locations: tuple[tuple[str, ...], ...], field: str | None
    ) -> None:
        super().__init__(message, field=field)
        self.values = values
        self.locations = locations


class ExtentMismatchError(MaterialMapError):
    """A material map does not cover the terrain's extent.

    Both extents are ``(min_x_m, min_y_m, max_x_m, max_y_m)`` in site metres.
    """

    def __init__(
        self,
        message: str,
        *,
        map_extent_m: tuple[float, float, float, float],
        terrain_extent_m: tuple[float, float, float, float],
    ) -> None:
        super().__init__(message)
        self.map_extent_m = map_extent_m
        self.terrain_extent_m = terrain_extent_m


class CrsError(SiteFileError):
    """A coordinate reference system (a site's, or an upload's) is unknown, missing, or cannot be used.

    ``field`` is ``"crs"`` (the upload option or the site's field) unless the file itself is at fault.
    """
