"""Bounds in a generated JSON Schema under their JSON Schema names (decision #641).

Where pydantic cannot put a bound on the number schema itself, because a validator wraps that schema
(``WireInt | None = Field(None, ge=1)``: the bound reaches the ``AsNumber`` before-validator inside the
nullable), it checks the bound in an after-validator and writes the bound into the JSON Schema under
its Python name: ``{"type": "integer", "ge": 1}``, a keyword JSON Schema ignores (pydantic issue
#11576). The service's document then said nothing about the bound at all. This module renames those
keywords, so the document states every bound the service checks.
"""

from __future__ import annotations

from typing import Any

# pydantic's constraint name -> the JSON Schema keyword with the same meaning (JSON Schema 2020-12,
# sec. 6.2), and how two bounds of one kind combine (both are checked, so the tighter one holds).
PYDANTIC_TO_JSON_SCHEMA = {"gt": "exclusiveMinimum", "ge": "minimum", "lt": "exclusiveMaximum", "le": "maximum"}
_TIGHTER = {"exclusiveMinimum": max, "minimum": max, "exclusiveMaximum": min, "maximum": min}
# Keywords whose value is one subschema, a list of them, or a name -> subschema map.
_ONE_SUBSCHEMA = ("items", "additionalProperties", "not", "contains", "if", "then", "else", "propertyNames")
_LIST_OF_SUBSCHEMAS = ("anyOf", "oneOf", "allOf", "prefixItems")
_MAP_OF_SUBSCHEMAS = ("properties", "patternProperties", "$defs", "dependentSchemas")


def with_json_schema_bounds(schema: dict[str, Any]) -> None:
    """Rename pydantic's bound keywords (``gt``, ``ge``, ``lt``, ``le``, ``multiple_of``) in place.

    Walks the schema's subschemas (properties, items, anyOf, ...) but never its data (``default``,
    ``examples``, ``enum``, ``const``), so a property or a default that happens to be called ``gt``
    stays as it is. ``$ref`` targets are other models' schemas, renamed where they are generated.
    """
    _rename_bounds(schema)
    for keyword in _ONE_SUBSCHEMA:
        if isinstance(subschema := schema.get(keyword), dict):
            with_json_schema_bounds(subschema)
    for keyword in _LIST_OF_SUBSCHEMAS:
        for subschema in schema.get(keyword, ()):
            if isinstance(subschema, dict):
                with_json_schema_bounds(subschema)
    for keyword in _MAP_OF_SUBSCHEMAS:
        if isinstance(subschemas := schema.get(keyword), dict):
            for subschema in subschemas.values():
                if isinstance(subschema, dict):
                    with_json_schema_bounds(subschema)


def _rename_bounds(schema: dict[str, Any]) -> None:
    for pydantic_name, keyword in PYDANTIC_TO_JSON_SCHEMA.items():
        if pydantic_name in schema:
            value = schema.pop(pydantic_name)
            schema[keyword] = _TIGHTER[keyword](schema[keyword], value) if keyword in schema else value
    if "multiple_of" in schema:
        value = schema.pop("multiple_of")
        if schema.setdefault("multipleOf", value) != value:
            raise ValueError(f"two different multipleOf bounds in one schema: {schema['multipleOf']} and {value}")
