"""An upload's file type from its name or a bare type: ``"stl"`` from ``"site.STL"``, ``".stl"`` or ``"stl"``."""

from __future__ import annotations

from pathlib import PurePath

from worksite_engine.site.errors import ErrorType


def file_type_of(filename_or_type: str, allowed: tuple[str, ...], kind: str, error: ErrorType) -> str:
    """The lower-case type; refuses one not in ``allowed`` with "'x.3ds' is not a <kind>; use one of ..."."""
    suffix = PurePath(filename_or_type).suffix
    file_type = (suffix[1:] if suffix else filename_or_type).lower().lstrip(".")
    if file_type not in allowed:
        raise error(f"{filename_or_type!r} is not a {kind}; use one of {', '.join(allowed)}.")
    return file_type
