"""The served OpenAPI document states its bounds in JSON Schema, and declares nothing a client cannot send.

Issue 23, defect 5 (docs/model-decisions.md #641-#644): the document said ``{"type": "number", "gt": 0.0}``
(a keyword JSON Schema ignores) for 31 bounds, and ``number | null`` for form fields and query
parameters, which cannot carry null.
"""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

from api_schemas.json_schema_bounds import with_json_schema_bounds
from api_schemas.plan_request import MAX_GOAL_TONNES, MIN_GOAL_TONNES
from tests.service.conftest import Service

# pydantic's constraint names, none of which JSON Schema (2020-12) or OpenAPI 3.1 knows.
NOT_JSON_SCHEMA = {
    "gt",
    "ge",
    "lt",
    "le",
    "multiple_of",
    "min_length",
    "max_length",
    "allow_inf_nan",
    "max_digits",
    "decimal_places",
    "strict",
    "union_mode",
}
# Keys whose value maps names (a property, a path, a status code) to objects: their keys are names, not keywords.
NAME_MAPS = {"properties", "patternProperties", "$defs", "schemas", "paths", "responses", "content", "headers"}
# Keys whose value is data (an example, a default), never a schema.
DATA = {"example", "examples", "default", "enum", "const"}
TINY_TERRAIN = "ncols 4\nnrows 3\nxllcorner 0\nyllcorner 0\ncellsize 2\nNODATA_value -9999\n1 2 3 4\n2 3 4 5\n3 4 5 6\n"


def _keywords(node: Any, where: str = "#") -> Iterator[tuple[str, str]]:
    """Every (place, key) of the document that is a keyword, not a name or data."""
    if isinstance(node, list):
        for index, item in enumerate(node):
            yield from _keywords(item, f"{where}/{index}")
    elif isinstance(node, dict):
        for key, value in node.items():
            yield where, key
            if key in DATA:
                continue
            if key in NAME_MAPS and isinstance(value, dict):
                for name, item in value.items():
                    yield from _keywords(item, f"{where}/{key}/{name}")
            else:
                yield from _keywords(value, f"{where}/{key}")


def _document(service: Service) -> dict[str, Any]:
    response = service.client.get("/openapi.json")
    assert response.status_code == 200
    document: dict[str, Any] = response.json()
    return document


def test_the_served_document_has_no_keyword_json_schema_ignores(service: Service) -> None:
    document = _document(service)
    strays = [f"{where}: {key}" for where, key in _keywords(document) if key in NOT_JSON_SCHEMA]
    assert not strays, "keywords JSON Schema ignores:\n" + "\n".join(strays)
    schemas = document["components"]["schemas"]
    # Bounds a field adds to a number alias, bounds inside a shared alias (PositiveFloat), and bounds a
    # field adds to a nullable number.
    tonnes = schemas["GoalSpec"]["properties"]["tonnes"]
    assert tonnes["type"] == "number"
    assert (tonnes["minimum"], tonnes["maximum"]) == (MIN_GOAL_TONNES, MAX_GOAL_TONNES)
    (peak_height, _) = schemas["PileSpec"]["properties"]["peak_height_m"]["anyOf"]
    assert peak_height["type"] == "number" and peak_height["exclusiveMinimum"] == 0
    (resistance, null) = schemas["CycleScenario"]["properties"]["rolling_resistance"]["anyOf"]
    assert null == {"type": "null"}
    assert (resistance["minimum"], resistance["maximum"]) == (0.005, 0.3)
    truck_count = schemas["DumpPointSpec"]["properties"]["truck_count"]["anyOf"][0]
    assert truck_count["type"] == "integer" and truck_count["minimum"] >= 1 and "maximum" in truck_count
    duration = schemas["TransportBounds"]["properties"]["stage_duration_s"]["prefixItems"]
    assert duration[0]["exclusiveMinimum"] == 0 and duration[1]["type"] == "number"


def test_the_document_states_the_dump_kind_rule(service: Service) -> None:
    rules = _document(service)["components"]["schemas"]["DumpPointSpec"]["allOf"]
    needed = {rule["if"]["properties"]["kind"]["const"]: set(rule["then"]["required"]) for rule in rules}
    assert needed == {"truck": {"truck_count", "haul_rate_t_per_h"}, "fill": {"capacity_bank_m3"}}


def _text_parameters(document: dict[str, Any]) -> Iterator[tuple[str, dict[str, Any]]]:
    """Every query parameter and multipart form field: text on the wire, where null cannot be sent."""
    for path, operations in document["paths"].items():
        for method, operation in operations.items():
            for parameter in operation.get("parameters", []):
                yield f"{method.upper()} {path} ?{parameter['name']}", parameter["schema"]
            form = operation.get("requestBody", {}).get("content", {}).get("multipart/form-data")
            if form is not None:
                name = form["schema"]["$ref"].rsplit("/", 1)[-1]
                for field, schema in document["components"]["schemas"][name]["properties"].items():
                    yield f"{method.upper()} {path} form {field}", schema


def test_no_form_field_or_query_parameter_is_declared_nullable(service: Service) -> None:
    declared = list(_text_parameters(_document(service)))
    assert any("form cell_size_m" in where for where, _ in declared)
    nullable = [
        where
        for where, schema in declared
        if schema.get("type") == "null" or {"type": "null"} in schema.get("anyOf", [])
    ]
    assert not nullable, f"declared nullable, but null cannot be sent: {nullable}"


def test_an_optional_form_field_may_be_left_out_and_is_checked_when_given(service: Service) -> None:
    site = service.post("/api/v1/sites", json={"name": "forms"}).json()["id"]
    url = f"/api/v1/sites/{site}/terrain"
    files = {"file": ("tiny.asc", TINY_TERRAIN.encode())}
    assert service.post(url, files=files).status_code == 201
    # The document says number > 0: text that is no number, and 0, are refused with the field named.
    for text in ("null", "0"):
        refused = service.post(url, files=files, data={"cell_size_m": text})
        assert refused.status_code == 422 and refused.json()["field"] == "body.cell_size_m", refused.text
    listed = service.get("/api/v1/sites", params={"limit": 1})
    assert listed.status_code == 200 and listed.json()["count"] == 1


def test_renaming_bounds_leaves_names_and_data_alone() -> None:
    schema: dict[str, Any] = {
        "type": "object",
        "properties": {
            "gt": {"type": "integer", "default": 3, "ge": 1},
            "x": {
                "anyOf": [{"type": "number", "minimum": 0, "ge": 2, "le": 5}, {"type": "null"}],
                "default": {"le": 1},
            },
        },
    }
    with_json_schema_bounds(schema)
    assert schema["properties"]["gt"] == {"type": "integer", "default": 3, "minimum": 1}
    # Both bounds are checked, so the tighter one is the document's.
    assert schema["properties"]["x"]["anyOf"][0] == {"type": "number", "minimum": 2, "maximum": 5}
    assert schema["properties"]["x"]["default"] == {"le": 1}
