"""Linear units that terrain files declare, and their size in metres.

These conversions belong in :mod:`worksite_engine.units` (the project's one
home for conversions); they live here until that module takes them.
"""

from __future__ import annotations

from worksite_engine.site.errors import TerrainFileError

M_PER_FOOT = 0.3048  # international foot, exact by definition (1959)
M_PER_US_SURVEY_FOOT = 1200.0 / 3937.0  # US survey foot, exact by definition

# Spellings seen in LandXML (<Metric>/<Imperial linearUnit=...>) and in upload forms.
_M_PER_UNIT = {
    "meter": 1.0,
    "metre": 1.0,
    "m": 1.0,
    "millimeter": 1.0e-3,
    "millimetre": 1.0e-3,
    "mm": 1.0e-3,
    "centimeter": 1.0e-2,
    "centimetre": 1.0e-2,
    "cm": 1.0e-2,
    "kilometer": 1.0e3,
    "kilometre": 1.0e3,
    "km": 1.0e3,
    "foot": M_PER_FOOT,
    "feet": M_PER_FOOT,
    "ft": M_PER_FOOT,
    "internationalfoot": M_PER_FOOT,
    "ussurveyfoot": M_PER_US_SURVEY_FOOT,
    "us_survey_foot": M_PER_US_SURVEY_FOOT,
    "usft": M_PER_US_SURVEY_FOOT,
    "us_ft": M_PER_US_SURVEY_FOOT,
    "inch": 0.0254,
    "in": 0.0254,
}

CANONICAL_UNIT_NAMES = ("meter", "millimeter", "centimeter", "kilometer", "foot", "USSurveyFoot", "inch")


def metres_per_unit(unit: str, *, field: str = "linear_unit") -> float:
    """Size of one ``unit`` in metres.

    Parameters
    ----------
    unit
        A unit name as LandXML spells it (``meter``, ``foot``, ``USSurveyFoot`` ...)
        or a common abbreviation (``m``, ``ft``, ``usft``); case-insensitive.
    field
        Option or file field the name came from, for the error.

    Returns
    -------
    float
        Metres per unit (1 US survey foot = 1200/3937 m, 1 foot = 0.3048 m).

    Raises
    ------
    TerrainFileError
        If the unit is not known.
    """
    factor = _M_PER_UNIT.get(unit.strip().lower())
    if factor is None:
        raise TerrainFileError(
            f"The linear unit {unit!r} is not one the planner knows; use one of {', '.join(CANONICAL_UNIT_NAMES)}.",
            field=field,
        )
    return factor


def conversion_notes(xy_unit: str, z_unit: str) -> list[str]:
    """What converting a file's x, y from ``xy_unit`` and its elevations from ``z_unit`` to metres did, as notes
    (none when both are metres). Parsers and placement word it alike, so placement can replace a parser's note."""
    xy_factor, z_factor = metres_per_unit(xy_unit), metres_per_unit(z_unit)
    if xy_factor == z_factor != 1.0:
        return [f"Converted coordinates and elevations from {z_unit} to metres (1 {z_unit} = {z_factor!r} m)."]
    notes = []
    if xy_factor != 1.0:
        notes.append(f"Converted coordinates from {xy_unit} to metres (1 {xy_unit} = {xy_factor!r} m).")
    if z_factor != 1.0:
        notes.append(f"Converted elevations from {z_unit} to metres (1 {z_unit} = {z_factor!r} m).")
    return notes


def elevation_clause(z_unit: str) -> str:
    """How a file's elevations were read, as the end of a sentence."""
    factor = metres_per_unit(z_unit)
    if factor == 1.0:
        return "its elevations were read as metres"
    return f"its elevations were converted from {z_unit} to metres (1 {z_unit} = {factor!r} m)"
