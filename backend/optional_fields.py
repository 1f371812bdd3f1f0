"""Optional form fields and query parameters: they may be left out, and are never null (decision #642).

A multipart form part and a query parameter are text: neither can carry JSON's ``null``. FastAPI
declared every ``float | None = None`` there as ``anyOf: [number, null]``, so a client (or
Schemathesis) reading the document sent ``null``, and the service refused it as not a number. Here
such a field is declared as its own type and not required: leaving it out gives the route ``None``.
(FastAPI reads an empty form field as left out too.) Validation is unchanged; only the document is.
"""

from __future__ import annotations

from typing import Any

from fastapi import Form, Query

NULL_SCHEMA = {"type": "null"}


def without_null_branch(schema: dict[str, Any]) -> None:
    """A field's JSON Schema ``anyOf: [X, {"type": "null"}]`` becomes X (in place); its other keys stay."""
    branches = schema.pop("anyOf", None)
    if branches is None:
        return
    kept = [branch for branch in branches if branch != NULL_SCHEMA]
    if len(kept) == 1:
        schema.update(kept[0])
    else:
        schema["anyOf"] = kept


def optional_form(**field: Any) -> Any:
    """``Form(...)`` for a field with a ``None`` default: documented as its type, omitted when not given."""
    return Form(json_schema_extra=without_null_branch, **field)


def optional_query(**field: Any) -> Any:
    """``Query(...)`` for a parameter with a ``None`` default: documented as its type, omitted when not given."""
    return Query(json_schema_extra=without_null_branch, **field)
