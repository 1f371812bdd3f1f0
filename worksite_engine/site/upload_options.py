"""Refusing an upload option its format does not use, so that a user learns it had no effect."""

from __future__ import annotations

from collections.abc import Collection, Mapping

from worksite_engine.site.errors import ErrorType


def refuse_unused_options(
    subject: str, given: Mapping[str, object], accepted: Collection[str], error: ErrorType
) -> None:
    """Raise ``error`` naming every option in ``given`` that is set (not None) and not ``accepted``.

    ``subject`` starts the sentence: "A LandXML file does not use cell_size_m; leave it empty."
    """
    unused = sorted(name for name, value in given.items() if value is not None and name not in accepted)
    if unused:
        pronoun = "it" if len(unused) == 1 else "them"
        raise error(f"{subject} does not use {', '.join(unused)}; leave {pronoun} empty.", field=unused[0])
