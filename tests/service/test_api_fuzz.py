"""Property-based fuzz of the whole OpenAPI document with Schemathesis.

Every operation gets a bounded, reproducible set of generated requests (Schemathesis' examples,
coverage and fuzzing phases; Hypothesis derandomized), each sent with the first admin key as
``Authorization: Bearer ...``, and every response is run through every check Schemathesis has
(the CLI's ``--checks all``): no 5xx, a documented status code, content type, headers and body
(for the event stream: each event), invalid data refused and valid data accepted, ``Allow`` on
OPTIONS and 405 answers matching the document, and no operation answering without its key
(docs/model-decisions.md #508).

The service is built once for the module on an SQLite file in a temporary folder, inside a
TestClient context, so its lifespan runs (migrations, first admin key, the job runner with one
worker). Before fuzzing, site 1 (with terrain file 1), scenario 1
(scenarios/transport_reference.json) and job 1 (solved, about 6 s) exist. Jobs the fuzzer
submits queue up behind the one worker and run in the background; those still running are
stopped when the module ends.

The *request* side of the fuzzed document carries hints, so generated requests reach the code
behind the seeded ids and not only the 404 path: ``example: 1`` on the id parameters, a valid
example body for scenario, job and upload requests, upload file names (``terrain.asc``,
``materials.csv``) so uploaded bytes reach a parser, and ids bounded to 1..2**31-1 (the range
of the INTEGER id columns). Ids beyond the id columns once got 500; the service now refuses
them (422), which a regression test below pins. Responses are checked against the document
exactly as the service serves it.

The bugs this fuzz found (ids beyond the columns, undocumented 400s for unparseable bodies, a
guessed download content type, the event stream's schema) each keep a deterministic test below.

The schema is read at import time from an app that is built and thrown away without starting it
(the document does not depend on the settings), so each operation is its own pytest item.
(``schemathesis.pytest.from_fixture`` would be the other way, but Schemathesis 4.32 uses
``Node._nodeid``, which pytest 9 no longer has.) Generated requests go through Schemathesis'
in-process ASGI client (``ASGIClient``) to the module's app, used without entering it: entering
it would start a second lifespan (a second job runner) beside the TestClient's.
"""

from __future__ import annotations

import copy
import json
import shutil
import tempfile
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pytest
import schemathesis
from fastapi.testclient import TestClient
from hypothesis import HealthCheck, settings
from schemathesis.core.transport import expand_status_codes
from schemathesis.python.asgi import ASGIClient

from backend.app import create_app
from backend.settings import Settings

REPO = Path(__file__).resolve().parents[2]
# The report's transport scene, moved 10 m east and 13 m north onto the tiny terrain below (a scenario's poses
# must lie on its site's terrain): from (6, 1) to (10, 13).
REFERENCE_SCENARIO: dict[str, Any] = json.loads((REPO / "scenarios" / "transport_reference.json").read_text())
for _pose in ("start", "end"):
    REFERENCE_SCENARIO[_pose]["x_m"] += 10.0
    REFERENCE_SCENARIO[_pose]["y_m"] += 13.0
# A 4 x 3 ESRI ASCII height grid covering x 0..20 m, y 0..15 m.
TINY_TERRAIN = "ncols 4\nnrows 3\nxllcorner 0\nyllcorner 0\ncellsize 5\nNODATA_value -9999\n1 2 3 4\n2 3 4 5\n3 4 5 6\n"
# A 2 x 2 soil-class grid of 10 m cells: covers the terrain above.
TINY_MATERIALS = "sand,gravel\nsand,gravel\n"
BASE_URL = "http://testserver"
SEED_JOB_TIMEOUT_S = 120.0
# Generated examples per operation (fuzzing phase); the examples and coverage phases add a bounded set of their own.
MAX_EXAMPLES = 30
# The INTEGER id columns hold 1..2**31-1 in PostgreSQL (and up to 2**63-1 in SQLite).
MAX_ROW_ID = 2**31 - 1
BEYOND_INT64 = 2**63
# The 422s a schema-valid request may still get, by operation: the answer's ``field`` and the rule behind it,
# each one JSON Schema cannot state (docs/model-decisions.md #644). Schema-level refusals name their place
# in the request (``body.x``, ``query.x``): a schema-valid request never gets one, so none is listed. Any
# other 422 to a schema-valid request fails, as do 400, 415 and 5xx (positive_data_acceptance's rule).
UPLOAD_RULES = {
    None: "the bytes parse as the format the name says (the answer names the file's line)",
    "file": "the bytes describe a surface or map the planner can use",
    "filename": "the name's extension, sent in Content-Disposition, is a format the service reads",
    "crs": "the CRS is one PROJ's database knows",
    **dict.fromkeys(
        ("surface_name", "cell_size_m", "nodata", "linear_unit", "datum_m", "origin_x_m", "origin_y_m"),
        "the option is one the file's format takes (the format is read from the bytes)",
    ),
    "class_property": "the GeoJSON features carry the named property",
    "class_mapping": "the text is a JSON object naming soil classes the planner knows",
}
OFF_TERRAIN_RULE = "the pose lies on the site's terrain (the latest terrain upload's extent, decided by that upload)"
IDEMPOTENCY_RULE = "an Idempotency-Key is used with one request only (decided by the requests before it)"
INEXPRESSIBLE_RULES: dict[str, dict[str | None, str]] = {
    "create_site": {"crs": "the CRS is one PROJ's database knows"},
    "create_scenario": {
        "body.transport.bounds": "each bound's low is at most its high (two values compared)",
        None: "the poses fit the machine's geometry: a lift cylinder within its stroke, ...",
        "machine": "the machine is one GET /machines lists (the installed vehicle/models files)",
        **dict.fromkeys(("pile", "dump", "start", "end"), OFF_TERRAIN_RULE),
    },
    "create_vehicle": {"machine": "the machine is one GET /machines lists (the installed vehicle/models files)"},
    # A key names one request: whether its reuse is refused depends on what was sent with it before (state).
    "create_job": {"Idempotency-Key": IDEMPOTENCY_RULE},
    "create_plan": {
        "Idempotency-Key": IDEMPOTENCY_RULE,
        # Rules across items and fields (decision #626): ids unique by a property, a goal's dump ids among
        # the request's dumps, no two goals of one region and dump point, at most 100 loaders in all.
        "body": "ids are unique, references resolve, goals do not overlap, the fleet's counts sum to 100 at most",
        "body.shift": "the block is no longer than the shift, and the shift has at most 100 blocks (a ratio)",
        # Bounds from plan_request.py: at most 50 faces, 50 dump points, 20 fleet entries.
        **dict.fromkeys(
            (f"{items}.{i}" for items, count in (("faces", 50), ("dumps", 50)) for i in range(count)), OFF_TERRAIN_RULE
        ),
        **dict.fromkeys((f"fleet.{i}" for i in range(20)), OFF_TERRAIN_RULE),
    },
    "upload_terrain": UPLOAD_RULES,
    "upload_material_map": UPLOAD_RULES,
    "upload_design": UPLOAD_RULES,
}
# Schemathesis' default for positive_data_acceptance (a 5xx still fails not_a_server_error).
VALID_STATUSES = expand_status_codes(["2xx", "3xx", "401", "403", "404", "409", "429", "5xx"])
SCHEMATHESIS_CONFIG: dict[str, Any] = {
    "seed": 20250101,
    # Every check Schemathesis has (the CLI's ``--checks all``), among them allow_header_conformance and
    # unsupported_method (the ``Allow`` of OPTIONS and 405 answers) and negative_data_rejection.
    "checks": {"enabled": True},
    # Every request carries the admin key: the security scheme is not fuzzed, so no request loses it.
    "generation": {"deterministic": True, "max-examples": MAX_EXAMPLES, "with-security-parameters": False},
    "operations": [
        # The stream ends only when its job does (or after 10 minutes): read the first event, then hang up.
        {"include-operation-id": "stream_job_events", "max-stream-events": 1, "request-timeout": 5},
        # Their bodies are checked beyond what JSON Schema can say (INEXPRESSIBLE_RULES): for them
        # valid_data_accepted_but_for_inexpressible_rules below takes positive_data_acceptance's place.
        *(
            {"include-operation-id": operation_id, "checks": {"positive_data_acceptance": {"enabled": False}}}
            for operation_id in INEXPRESSIBLE_RULES
        ),
        # A vehicle's stream runs until it is closed: read its first event (waiting or telemetry), then hang up.
        {"include-operation-id": "stream_vehicle_telemetry", "max-stream-events": 1, "request-timeout": 5},
    ],
}
# Request-side hints (see the module docstring), by parameter name and by operation id.
PATH_EXAMPLES: dict[str, Any] = {
    "site_id": 1,
    "file_id": 1,
    "scenario_id": 1,
    "job_id": 1,
    "machine_id": "reference-midsize",
    "plan_id": 1,
    "delivery_id": 1,
    "vehicle_id": "reference-midsize-1",
    "key": "0" * 64,
}
BODY_EXAMPLES: dict[str, dict[str, Any]] = {
    "create_scenario": REFERENCE_SCENARIO,
    "create_job": {"scenario_id": 1},
    "upload_terrain": {"file": TINY_TERRAIN},
    "upload_material_map": {"file": TINY_MATERIALS, "cell_size_m": 10.0},
}
UPLOAD_NAMES = {"upload_terrain": "terrain.asc", "upload_material_map": "materials.csv"}
JSON_BODY_OPERATIONS = ("create_site", "create_scenario", "create_job")


def _served_document() -> dict[str, Any]:
    with tempfile.TemporaryDirectory(prefix="worksite-openapi-") as folder:
        app = create_app(Settings(data_dir=Path(folder)))
        try:
            return app.openapi()
        finally:
            app.state.engine.dispose()


def _integer_schemas(schema: dict[str, Any]) -> list[dict[str, Any]]:
    if schema.get("type") == "integer":
        return [schema]
    return [branch for branch in schema.get("anyOf", []) if branch.get("type") == "integer"]


def _bound_ids(schema: dict[str, Any]) -> None:
    for integer in _integer_schemas(schema):
        integer.setdefault("minimum", 1)
        integer.setdefault("maximum", MAX_ROW_ID)


def _with_request_hints(document: dict[str, Any]) -> dict[str, Any]:
    document = copy.deepcopy(document)
    for operations in document["paths"].values():
        for operation in operations.values():
            for parameter in operation.get("parameters", []):
                if parameter["name"].endswith("_id"):
                    _bound_ids(parameter["schema"])
                if parameter["in"] == "path" and parameter["name"] in PATH_EXAMPLES:
                    parameter["example"] = PATH_EXAMPLES[parameter["name"]]
            operation_id = operation["operationId"]
            for media_type, content in operation.get("requestBody", {}).get("content", {}).items():
                if operation_id in BODY_EXAMPLES:
                    content["example"] = BODY_EXAMPLES[operation_id]
                if operation_id in UPLOAD_NAMES and media_type == "multipart/form-data":
                    disposition = f'form-data; name="file"; filename="{UPLOAD_NAMES[operation_id]}"'
                    content["encoding"] = {"file": {"headers": {"Content-Disposition": {"example": disposition}}}}
    # A request-only model: the job submission's scenario id.
    _bound_ids(document["components"]["schemas"]["JobCreate"]["properties"]["scenario_id"])
    return document


DOCUMENT = _served_document()
FUZZED_DOCUMENT = _with_request_hints(DOCUMENT)
schema = schemathesis.openapi.from_dict(FUZZED_DOCUMENT, config=schemathesis.Config.from_dict(SCHEMATHESIS_CONFIG))
# The module's service folder, known at import so the probe app below can point at its database.
FUZZ_FOLDER = Path(tempfile.mkdtemp(prefix="worksite-fuzz-"))


def _operations() -> Iterator[tuple[str, str, dict[str, Any]]]:
    for path, operations in DOCUMENT["paths"].items():
        for method, operation in operations.items():
            yield path, method, operation


OPERATION_IDS = {f"{method.upper()} {path}": operation["operationId"] for path, method, operation in _operations()}


@dataclass
class FuzzTarget:
    client: TestClient
    # The same app, answering an exception with its 500 response instead of raising it.
    plain: TestClient
    session: ASGIClient
    headers: dict[str, str]


def _seed(client: TestClient, headers: dict[str, str]) -> None:
    site = client.post("/api/v1/sites", json={"name": "fuzz site", "notes": "seeded"}, headers=headers)
    assert site.status_code == 201 and site.json()["id"] == 1, site.text
    files = {"file": ("tiny.asc", TINY_TERRAIN.encode())}
    terrain = client.post("/api/v1/sites/1/terrain", files=files, headers=headers)
    assert terrain.status_code == 201 and terrain.json()["id"] == 1, terrain.text
    scenario = client.post("/api/v1/sites/1/scenarios", json=REFERENCE_SCENARIO, headers=headers)
    assert scenario.status_code == 201 and scenario.json()["id"] == 1, scenario.text
    job = client.post("/api/v1/jobs", json={"scenario_id": 1}, headers=headers)
    assert job.status_code == 202 and job.json()["id"] == 1, job.text
    # Job 1 finishes before fuzzing starts, so the result, trajectory and download operations have a result to serve.
    deadline = time.monotonic() + SEED_JOB_TIMEOUT_S
    while (status := client.get("/api/v1/jobs/1", headers=headers).json()["status"]) in ("queued", "running"):
        assert time.monotonic() < deadline, f"seed job 1 did not finish within {SEED_JOB_TIMEOUT_S} s"
        time.sleep(0.1)
    assert status == "succeeded", client.get("/api/v1/jobs/1", headers=headers).text


def _fuzz_settings(run_jobs: bool) -> Settings:
    return Settings(
        data_dir=FUZZ_FOLDER / "data",
        database_url=f"sqlite:///{FUZZ_FOLDER / 'fuzz.db'}",
        workers=1,
        job_poll_interval_s=0.05,
        run_jobs=run_jobs,
        # The fuzz sends thousands of writes with one key, as fast as it can: the write limit
        # (tests/service/test_back_pressure.py) would answer most of them 429 instead of checking them.
        write_burst_per_key=100_000,
    )


# ignored_auth re-sends a request without its key, through the schema's app rather than the test's
# session. That app is a second service on the fuzz database that only queues (no second job runner,
# no recovery of the first one's jobs); Schemathesis starts its lifespan at the first such probe.
PROBE_APP = create_app(_fuzz_settings(run_jobs=False), announce=lambda _key: None)
schema.app = PROBE_APP


@pytest.fixture(scope="module")
def fuzz_target() -> Iterator[FuzzTarget]:
    keys: list[str] = []
    app = create_app(_fuzz_settings(run_jobs=True), announce=keys.append)
    try:
        with TestClient(app) as client:
            headers = {"Authorization": f"Bearer {keys[0]}"}
            _seed(client, headers)
            plain = TestClient(app, raise_server_exceptions=False)
            session = ASGIClient(app)
            try:
                yield FuzzTarget(client, plain, session, headers)
            finally:
                session.close()
                plain.close()
    finally:
        PROBE_APP.state.engine.dispose()
        shutil.rmtree(FUZZ_FOLDER, ignore_errors=True)


def test_responses_are_checked_against_the_served_document(fuzz_target: FuzzTarget) -> None:
    served = fuzz_target.client.get("/openapi.json").json()
    assert served == DOCUMENT
    for path, method, operation in _operations():
        assert FUZZED_DOCUMENT["paths"][path][method]["responses"] == operation["responses"]
    hinted_components = {**FUZZED_DOCUMENT["components"]["schemas"], "JobCreate": None}
    assert hinted_components == {**served["components"]["schemas"], "JobCreate": None}
    assert "JobCreate" not in json.dumps([operation["responses"] for _, _, operation in _operations()])


FUZZ_SETTINGS = settings(
    max_examples=MAX_EXAMPLES,
    deadline=None,
    derandomize=True,
    database=None,
    print_blob=True,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much, HealthCheck.data_too_large],
)


def _sqlite_sized(value: Any) -> Any:
    if isinstance(value, str) and value.removeprefix("-").isdigit():
        number = int(value)
    elif isinstance(value, int) and not isinstance(value, bool):
        number = value
    else:
        return value
    if -(2**63) <= number < 2**63:
        return value
    return type(value)((1 if number > 0 else -1) * (MAX_ROW_ID + 1))


def _keep_ids_within_64_bits(case: schemathesis.Case) -> None:
    """Keep generated ids inside SQLite's integers, so the fuzz explores more than the id check (pinned below).

    An id beyond them (negative-mode generation ignores the hinted bounds) becomes +-2**31: still
    outside the hinted range, and what PostgreSQL's INTEGER columns refuse.
    """
    for container in (case.path_parameters, case.query, case.body):
        if isinstance(container, dict):
            for name, value in container.items():
                if name.endswith("_id"):
                    container[name] = _sqlite_sized(value)


def valid_data_accepted_but_for_inexpressible_rules(ctx: Any, response: Any, case: schemathesis.Case) -> None:
    """positive_data_acceptance, where a 422 is allowed only for a rule of INEXPRESSIBLE_RULES (by its field)."""
    rules = INEXPRESSIBLE_RULES.get(case.operation.definition.raw["operationId"])
    if rules is None or case.meta is None or not case.meta.generation.mode.is_positive:
        return
    if response.status_code == 422:
        field = response.json().get("field")
        assert field in rules, (
            f"schema-valid request refused for {field!r}, a rule the schema could state: {response.text}"
        )
    else:
        assert response.status_code in VALID_STATUSES, (
            f"schema-valid request refused: {response.status_code} {response.text}"
        )


def _call_and_validate(case: schemathesis.Case, target: FuzzTarget) -> None:
    _keep_ids_within_64_bits(case)
    case.call_and_validate(
        base_url=BASE_URL,
        session=target.session,
        headers=target.headers,
        additional_checks=[valid_data_accepted_but_for_inexpressible_rules],
    )


@FUZZ_SETTINGS
@schema.parametrize()
def test_operation_conforms_to_its_schema(case: schemathesis.Case, fuzz_target: FuzzTarget) -> None:
    _call_and_validate(case, fuzz_target)


# -- Bugs the fuzz once found, one deterministic example each (kept as regression tests) --------------


def _documented(operation_id: str, status_code: int) -> bool:
    for _, _, operation in _operations():
        if operation["operationId"] == operation_id:
            return str(status_code) in operation["responses"]
    raise AssertionError(f"no operation {operation_id}")


def _id_requests() -> Iterator[Any]:
    """Every operation that takes an integer id, with that id beyond 64 bits and everything else valid."""
    for path, method, operation in _operations():
        url = path
        query = []
        for parameter in operation.get("parameters", []):
            name = parameter["name"]
            integer = bool(_integer_schemas(parameter["schema"]))
            if parameter["in"] == "path":
                url = url.replace(f"{{{name}}}", str(BEYOND_INT64 if integer else PATH_EXAMPLES[name]))
            elif parameter["in"] == "query" and integer:
                query.append(f"{name}={BEYOND_INT64}")
        body: dict[str, Any] = {}
        operation_id = operation["operationId"]
        if operation_id == "create_job":
            body = {"json": {"scenario_id": BEYOND_INT64}}
        elif operation_id in JSON_BODY_OPERATIONS and operation_id in BODY_EXAMPLES:
            body = {"json": BODY_EXAMPLES[operation_id]}
        elif operation_id in UPLOAD_NAMES:
            body = {"files": {"file": (UPLOAD_NAMES[operation_id], BODY_EXAMPLES[operation_id]["file"].encode())}}
        if str(BEYOND_INT64) in url or query or operation_id == "create_job":
            url += "?" + "&".join(query) if query else ""
            yield pytest.param(operation_id, method, url, body, id=operation_id)


@pytest.mark.parametrize(("operation_id", "method", "url", "body"), list(_id_requests()))
def test_an_id_beyond_the_id_columns_is_refused_not_a_500(
    fuzz_target: FuzzTarget, operation_id: str, method: str, url: str, body: dict[str, Any]
) -> None:
    response = fuzz_target.plain.request(method, url, headers=fuzz_target.headers, **body)
    assert response.status_code < 500 and _documented(operation_id, response.status_code), (
        f"{method.upper()} {url}: {response.status_code} {response.text}"
    )


def _unparseable_bodies() -> Iterator[Any]:
    for path, method, operation in _operations():
        operation_id = operation["operationId"]
        url = path.format(**PATH_EXAMPLES)
        if operation_id in JSON_BODY_OPERATIONS:
            yield pytest.param(operation_id, method, url, "application/json", b"\xff", id=operation_id)
        elif operation_id in UPLOAD_NAMES:
            # No boundary: the form cannot be parsed.
            yield pytest.param(operation_id, method, url, "multipart/form-data", b"x", id=operation_id)


@pytest.mark.parametrize(("operation_id", "method", "url", "content_type", "content"), list(_unparseable_bodies()))
def test_an_unparseable_body_gets_a_documented_status(
    fuzz_target: FuzzTarget, operation_id: str, method: str, url: str, content_type: str, content: bytes
) -> None:
    headers = {**fuzz_target.headers, "Content-Type": content_type}
    response = fuzz_target.plain.request(method, url, headers=headers, content=content)
    assert response.status_code < 500 and _documented(operation_id, response.status_code), (
        f"{method.upper()} {url}: {response.status_code} {response.text}"
    )


def test_a_downloaded_site_file_has_the_documented_content_type(fuzz_target: FuzzTarget) -> None:
    path = "/api/v1/sites/{site_id}/files/{file_id}/content"
    documented = DOCUMENT["paths"][path]["get"]["responses"]["200"]["content"]
    response = fuzz_target.plain.get(path.format(**PATH_EXAMPLES), headers=fuzz_target.headers)
    assert response.status_code == 200
    assert response.headers["content-type"].split(";")[0] in documented, response.headers["content-type"]
