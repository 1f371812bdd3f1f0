"""The HTTP contract to the letter (issue 18 item 4): one test per mismatch the issue found.

Each drives the real app: through TestClient on an SQLite file and on PostgreSQL, or, where the
transport matters (a chunked upload, a ``serve --demo`` restart), a real ``worksite serve``
process. The service here only queues jobs (``run_jobs=False``): no test needs one solved.
"""

from __future__ import annotations

import json
import os
import re
import socket
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any
from urllib.parse import unquote

import httpx
import pytest
from fastapi.testclient import TestClient

from backend.app import create_app
from tests.service.conftest import REPO, Service, make_settings, reference_scenario
from tests.service.test_plans import plan_body, site_with_surfaces

# A 4 x 3 ESRI ASCII height grid covering x 0..8 m, y 0..6 m.
TINY_TERRAIN = (
    b"ncols 4\nnrows 3\nxllcorner 0\nyllcorner 0\ncellsize 2\nNODATA_value -9999\n1 2 3 4\n2 3 4 5\n3 4 5 6\n"
)
METHODS = ("GET", "HEAD", "POST", "PUT", "PATCH", "DELETE", "OPTIONS")


@pytest.fixture
def contract(tmp_path: Path, database_url: str) -> Iterator[Service]:
    keys: list[str] = []
    # Every method of every path, quickly, with one key: more writes than the write limit lets through
    # (its own test is tests/service/test_back_pressure.py).
    settings = make_settings(tmp_path / "data", database_url, run_jobs=False, write_burst_per_key=100_000)
    with TestClient(create_app(settings, announce=keys.append)) as client:
        yield Service(client, keys[0], settings)


def _site(service: Service, name: str = "contract") -> int:
    response = service.post("/api/v1/sites", json={"name": name})
    assert response.status_code == 201, response.text
    return int(response.json()["id"])


def _document(service: Service) -> dict[str, Any]:
    return dict(service.client.get("/openapi.json").json())


# -- 1. a body that is not JSON is a 400, as documented -------------------------------------------


@pytest.mark.parametrize(
    ("content_type", "content", "words"),
    [
        ("application/json", b"not json", "not valid JSON"),
        ("application/json", b'{"name": "x",', "not valid JSON"),
        ("text/plain", b'{"name": "x"}', "Content-Type: application/json"),
        ("application/json", b"\xff", "cannot be read"),
        ("application/json", b"", "no body"),
    ],
)
def test_a_body_that_is_not_json_is_a_400_and_stores_nothing(
    contract: Service, content_type: str, content: bytes, words: str
) -> None:
    headers = {**contract.headers(), "Content-Type": content_type}
    response = contract.client.post("/api/v1/sites", content=content, headers=headers)
    assert response.status_code == 400, response.text
    assert words in response.json()["detail"]
    assert response.json()["field"] in ("body", None)
    assert "400" in _document(contract)["paths"]["/api/v1/sites"]["post"]["responses"]
    assert contract.get("/api/v1/sites").json()["total"] == 0


def test_a_well_formed_body_with_a_bad_field_is_still_a_422_naming_it(contract: Service) -> None:
    response = contract.post("/api/v1/sites", json={"name": ""})
    assert response.status_code == 422 and response.json()["field"] == "body.name"


# -- 2. a chunked upload over the limit is a 413, like one with a length --------------------------


def _free_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return int(probe.getsockname()[1])


def _serve(data_dir: Path, database_url: str, *args: str, **env: str) -> tuple[subprocess.Popen[str], str, list[str]]:
    """Start ``worksite serve`` (queueing only); return it, its URL and the lines it printed until ready."""
    port = _free_port()
    environment = {
        **os.environ,
        "WORKSITE_DATA_DIR": str(data_dir),
        "WORKSITE_DATABASE_URL": database_url,
        "WORKSITE_RUN_JOBS": "false",
        **env,
    }
    process = subprocess.Popen(
        [sys.executable, "-m", "backend.cli", "serve", "--port", str(port), *args],
        env=environment,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        cwd=REPO,
    )
    assert process.stdout is not None
    lines: list[str] = []
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline:
        line = process.stdout.readline()
        lines.append(line)
        if "Application startup complete" in line:
            return process, f"http://127.0.0.1:{port}", lines
        if not line and process.poll() is not None:
            break
    process.kill()
    raise AssertionError("the service did not start:\n" + "".join(lines))


def _stop(process: subprocess.Popen[str]) -> None:
    process.terminate()
    try:
        process.wait(timeout=30)
    except subprocess.TimeoutExpired:
        process.kill()
        process.wait()


def _key(lines: list[str]) -> str:
    keys = [line.rsplit(" ", 1)[-1].strip() for line in lines if "admin API key" in line]
    assert len(keys) == 1, lines
    return keys[0]


def _multipart(boundary: str, filename: str, data: bytes) -> bytes:
    head = f'--{boundary}\r\nContent-Disposition: form-data; name="file"; filename="{filename}"\r\n\r\n'
    return head.encode() + data + f"\r\n--{boundary}--\r\n".encode()


def test_a_chunked_upload_over_the_limit_is_a_413_like_the_same_file_with_a_length(tmp_path: Path) -> None:
    server, base, lines = _serve(tmp_path / "data", f"sqlite:///{tmp_path / 'w.db'}", WORKSITE_MAX_UPLOAD_MB="1")
    try:
        headers = {"Authorization": f"Bearer {_key(lines)}"}
        with httpx.Client(base_url=base, headers=headers, timeout=60) as client:
            site = client.post("/api/v1/sites", json={"name": "limit"}).json()["id"]
            # 2 MB of height grid rows: over the 1 MB limit whichever way it is sent.
            body = _multipart("b0undary", "big.asc", TINY_TERRAIN + b"1 2 3 4\n" * 260_000)
            upload = {"Content-Type": "multipart/form-data; boundary=b0undary"}

            def chunks() -> Iterator[bytes]:
                for start in range(0, len(body), 64 * 1024):
                    yield body[start : start + 64 * 1024]

            with_length = client.post(f"/api/v1/sites/{site}/terrain", content=body, headers=upload)
            chunked_request = client.build_request("POST", f"/api/v1/sites/{site}/terrain", content=chunks())
            chunked_request.headers.update(upload)
            assert chunked_request.headers["transfer-encoding"] == "chunked"
            assert "content-length" not in chunked_request.headers
            chunked = client.send(chunked_request)
            assert with_length.status_code == 413, with_length.text
            assert chunked.status_code == 413, chunked.text
            assert chunked.json() == with_length.json()
            assert chunked.json()["field"] == "file" and "1 MB" in chunked.json()["detail"]
            assert client.get(f"/api/v1/sites/{site}/files").json()["total"] == 0
            small = client.post(f"/api/v1/sites/{site}/terrain", files={"file": ("small.asc", TINY_TERRAIN)})
            assert small.status_code == 201, small.text
    finally:
        _stop(server)
    stored = [path for path in (tmp_path / "data" / "uploads").rglob("*") if path.is_file()]
    assert len(stored) == 1 and stored[0].suffix == ".asc", stored  # the small file alone; no partial upload


# -- 3. serve --demo restarts print the same key; at most one demo key is valid -------------------


def _admin_keys(data_dir: Path, database_url: str) -> list[tuple[str, str]]:
    from sqlalchemy import select

    from backend.database import make_engine, session_factory
    from backend.orm import ApiKey

    engine = make_engine(database_url)
    try:
        with session_factory(engine)() as session:
            return [(key.prefix, key.label) for key in session.scalars(select(ApiKey).order_by(ApiKey.id))]
    finally:
        engine.dispose()


def test_demo_restarts_print_one_key_and_a_lost_key_file_revokes_the_old_key(tmp_path: Path) -> None:
    data_dir = tmp_path / "data"
    database_url = f"sqlite:///{tmp_path / 'demo.db'}"
    secrets = []
    for _start in range(2):
        server, base, lines = _serve(data_dir, database_url, "--demo")
        try:
            secrets.append(_key(lines))
            headers = {"Authorization": f"Bearer {secrets[-1]}"}
            assert httpx.get(f"{base}/api/v1/sites", headers=headers).status_code == 200
        finally:
            _stop(server)
    assert secrets[0] == secrets[1]
    assert len(_admin_keys(data_dir, database_url)) == 1
    key_file = data_dir / "demo-admin-key"
    assert key_file.read_text().strip() == secrets[0]
    assert key_file.stat().st_mode & 0o077 == 0  # readable by its owner only
    key_file.unlink()  # the kept key is lost: the next start makes a new one and revokes the old
    server, base, lines = _serve(data_dir, database_url, "--demo")
    try:
        fresh = _key(lines)
        assert fresh != secrets[0]
        assert httpx.get(f"{base}/api/v1/sites", headers={"Authorization": f"Bearer {fresh}"}).status_code == 200
        old = httpx.get(f"{base}/api/v1/sites", headers={"Authorization": f"Bearer {secrets[0]}"})
        assert old.status_code == 401
    finally:
        _stop(server)
    assert len(_admin_keys(data_dir, database_url)) == 1


def test_the_demo_key_on_either_database(tmp_path: Path, database_url: str) -> None:
    """The keep-or-revoke rule on SQLite and PostgreSQL, beside a key that is not the demo's."""
    from backend.auth import caller_for_key, create_key
    from backend.database import make_engine, migrate, session_factory
    from backend.demo_key import demo_admin_key

    engine = make_engine(database_url)
    migrate(engine)
    try:
        with session_factory(engine)() as session:
            _other, other_secret = create_key(session, "site_manager", label="a site manager")
            first, made = demo_admin_key(session, tmp_path)
            assert made
            assert demo_admin_key(session, tmp_path) == (first, False)
            (tmp_path / "demo-admin-key").write_text("wsp_not-a-key\n")
            second, made = demo_admin_key(session, tmp_path)
            assert made and second != first
            assert caller_for_key(session, first) is None
            assert caller_for_key(session, second) is not None
            assert caller_for_key(session, other_secret) is not None  # only demo keys are revoked
    finally:
        engine.dispose()


# -- 4. a download never echoes the uploaded path -------------------------------------------------


def _disposition_filename(header: str) -> tuple[str, str]:
    """The header's plain ``filename`` and its RFC 6266 ``filename*`` (decoded), checked against their grammars."""
    match = re.fullmatch(
        r"attachment; filename=\"([A-Za-z0-9._-]+)\"; filename\*=UTF-8''([A-Za-z0-9!#$&+.^_`|~%-]+)", header
    )
    assert match is not None, header
    return match.group(1), unquote(match.group(2), encoding="utf-8", errors="strict")


@pytest.mark.parametrize(
    ("uploaded", "plain", "exact"),
    [
        ("../../x.asc", "x.asc", "x.asc"),
        ("..\\..\\windows\\x.asc", "x.asc", "x.asc"),
        ("Höhen modell 2024.asc", "H_hen_modell_2024.asc", "Höhen modell 2024.asc"),
        ("/etc/.hidden.asc", "hidden.asc", "hidden.asc"),
    ],
)
def test_a_download_names_a_safe_file_never_the_uploaded_path(
    contract: Service, uploaded: str, plain: str, exact: str
) -> None:
    site = _site(contract)
    stored = contract.post(f"/api/v1/sites/{site}/terrain", files={"file": (uploaded, TINY_TERRAIN)})
    assert stored.status_code == 201, stored.text
    assert stored.json()["filename"] == uploaded  # the summary keeps what the client sent
    download = contract.get(f"/api/v1/sites/{site}/files/{stored.json()['id']}/content")
    assert download.status_code == 200 and download.content == TINY_TERRAIN
    header = download.headers["content-disposition"]
    assert header.isascii() and "/" not in header.split("filename*")[0] and "\\" not in header
    assert _disposition_filename(header) == (plain, exact)


# -- 5. a self-intersecting material polygon is refused -------------------------------------------


def _zones(ring: list[list[float]]) -> bytes:
    feature = {"type": "Feature", "properties": {"soil_class": "gravel"}, "geometry": {"type": "Polygon"}}
    feature["geometry"]["coordinates"] = [ring]  # type: ignore[index]
    return json.dumps({"type": "FeatureCollection", "features": [feature]}).encode()


def test_a_bowtie_material_polygon_is_refused_and_a_square_accepted(contract: Service) -> None:
    site = _site(contract)
    assert contract.post(f"/api/v1/sites/{site}/terrain", files={"file": ("t.asc", TINY_TERRAIN)}).status_code == 201
    bowtie = _zones([[0, 0], [8, 6], [8, 0], [0, 6], [0, 0]])
    refused = contract.post(
        f"/api/v1/sites/{site}/materials", files={"file": ("bowtie.geojson", bowtie)}, data={"crs": "site"}
    )
    assert refused.status_code == 422, refused.text
    detail = refused.json()["detail"]
    assert "feature 0" in detail and "Self-intersection" in detail and "nothing was stored" in detail
    assert refused.json()["field"] == "file"
    assert contract.get(f"/api/v1/sites/{site}/files").json()["total"] == 1  # the terrain alone
    square = _zones([[0, 0], [8, 0], [8, 6], [0, 6], [0, 0]])
    accepted = contract.post(
        f"/api/v1/sites/{site}/materials", files={"file": ("square.geojson", square)}, data={"crs": "site"}
    )
    assert accepted.status_code == 201, accepted.text
    assert not any("epair" in note for note in accepted.json()["summary"].get("notes", []))


# -- 6. Allow on OPTIONS and 405, HEAD as GET -----------------------------------------------------


def _concrete(path: str) -> str:
    return path.replace("{machine_id}", "reference-midsize").replace("{vehicle_id}", "v").replace("{key}", "k")


def _path_examples(document: dict[str, Any]) -> Iterator[tuple[str, set[str]]]:
    for path, operations in document["paths"].items():
        concrete = _concrete(path)
        for name in ("site_id", "file_id", "scenario_id", "job_id", "plan_id"):
            concrete = concrete.replace("{" + name + "}", "1")
        yield concrete, {method.upper() for method in operations}


def _allow(header: str) -> set[str]:
    return {method.strip() for method in header.split(",")}


def test_options_and_405_list_every_method_of_every_path(contract: Service) -> None:
    document = _document(contract)
    paths = list(_path_examples(document))
    assert len(paths) == len(document["paths"]) > 20
    for path, documented in paths:
        expected = documented | {"OPTIONS"} | ({"HEAD"} if "GET" in documented else set())
        options = contract.client.options(path)  # no key: Allow names a route's methods, not a resource
        assert options.status_code == 204, (path, options.text)
        assert _allow(options.headers["allow"]) == expected, path
        for method in sorted(set(METHODS) - expected):
            refused = contract.client.request(method, path, headers=contract.headers())
            assert refused.status_code == 405, (method, path, refused.text)
            assert _allow(refused.headers["allow"]) == expected, (method, path)
            if method != "HEAD":  # a HEAD answer has no body
                assert path in refused.json()["detail"]
    for path in ("/api/v1/sites", "/api/v1/jobs", "/api/v1/sites/1/scenarios"):
        assert {"GET", "POST"} <= _allow(contract.client.options(path).headers["allow"]), path


def test_head_answers_as_get_without_a_body(contract: Service) -> None:
    _site(contract)
    for path, headers in (("/api/v1/health", {}), ("/api/v1/sites", contract.headers()), ("/openapi.json", {})):
        get = contract.client.get(path, headers=headers)
        head = contract.client.head(path, headers=headers)
        assert head.status_code == get.status_code == 200, path
        assert head.content == b""
        assert head.headers["content-type"] == get.headers["content-type"]
        assert head.headers["content-length"] == get.headers["content-length"] == str(len(get.content))
    # The event stream of a job that never ends here (nothing runs jobs): HEAD gets its headers and returns.
    site = _site(contract, "stream")
    scenario = contract.post(f"/api/v1/sites/{site}/scenarios", json=reference_scenario()).json()
    job = contract.post("/api/v1/jobs", json={"scenario_id": scenario["id"]}).json()
    started = time.monotonic()
    stream = contract.client.head(f"/api/v1/jobs/{job['id']}/events", headers=contract.headers())
    assert stream.status_code == 200 and stream.content == b"" and time.monotonic() - started < 5.0
    assert stream.headers["content-type"].startswith("text/event-stream")
    unauthorised = contract.client.head("/api/v1/sites")
    assert unauthorised.status_code == 401 and unauthorised.content == b""
    assert contract.client.head("/api/v1/jobs/1/cancel").status_code == 405  # POST only: no GET to answer as


# -- 7. integers are integers ---------------------------------------------------------------------


def test_an_id_given_as_text_or_a_boolean_is_refused(contract: Service) -> None:
    site = _site(contract)
    scenario = contract.post(f"/api/v1/sites/{site}/scenarios", json=reference_scenario()).json()
    for value in (str(scenario["id"]), True, 1.5):
        refused = contract.post("/api/v1/jobs", json={"scenario_id": value})
        assert refused.status_code == 422, (value, refused.text)
        assert refused.json()["field"] == "body.scenario_id"
    # JSON Schema's integer: 1.0 is one.
    accepted = contract.post("/api/v1/jobs", json={"scenario_id": float(scenario["id"])})
    assert accepted.status_code == 202 and accepted.json()["scenario_id"] == scenario["id"]
    epsg = contract.post("/api/v1/sites", json={"name": "text epsg", "crs": {"epsg": "32632"}})
    assert epsg.status_code == 422 and epsg.json()["field"] == "body.crs.epsg"
    elevation = contract.post("/api/v1/sites", json={"name": "boolean", "origin_elevation_m": False})
    assert elevation.status_code == 422 and elevation.json()["field"] == "body.origin_elevation_m"
    assert contract.get("/api/v1/jobs").json()["total"] == 1


# -- 8. an unknown machine names its field --------------------------------------------------------


def test_an_unknown_machine_names_the_field_that_names_it(contract: Service) -> None:
    site = _site(contract)
    scenario = contract.post(f"/api/v1/sites/{site}/scenarios", json=reference_scenario(machine="tonka"))
    assert scenario.status_code == 422, scenario.text
    assert scenario.json()["field"] == "machine" and "tonka" in scenario.json()["detail"]
    plan_site = site_with_surfaces(contract)
    body = plan_body()
    body["fleet"] = [*body["fleet"], {**body["fleet"][0], "machine_model": "tonka"}]  # type: ignore[list-item,dict-item]
    plan = contract.post(f"/api/v1/sites/{plan_site}/plans", json=body)
    assert plan.status_code == 422, plan.text
    assert plan.json()["field"] == f"fleet.{len(body['fleet']) - 1}.machine_model"  # type: ignore[arg-type]


# -- 9. list routes page ---------------------------------------------------------------------------


def _walk(service: Service, url: str) -> tuple[list[int], list[dict[str, Any]]]:
    """Follow ``next`` to the end, checking the Link header says the same; return the ids and the pages."""
    ids: list[int] = []
    pages: list[dict[str, Any]] = []
    next_url: str | None = url
    while next_url is not None:
        response = service.get(next_url)
        assert response.status_code == 200, response.text
        page = response.json()
        pages.append(page)
        ids += [item["id"] for item in page["data"]]
        assert page["count"] == len(page["data"])
        next_url = page["next"]
        link = response.headers.get("link")
        assert link == (f'<{next_url}>; rel="next"' if next_url else None)
        assert len(pages) < 50
    return ids, pages


def test_every_list_route_pages_with_next_and_link(contract: Service) -> None:
    sites = [_site(contract, f"site {n}") for n in range(5)]
    scenario_ids = [
        contract.post(f"/api/v1/sites/{sites[0]}/scenarios", json=reference_scenario(name=f"s{n}")).json()["id"]
        for n in range(3)
    ]
    for scenario_id in scenario_ids + scenario_ids:
        assert contract.post("/api/v1/jobs", json={"scenario_id": scenario_id}).status_code == 202
    for n in range(3):
        contract.post(f"/api/v1/sites/{sites[0]}/terrain", files={"file": (f"t{n}.asc", TINY_TERRAIN)})
    lists = {
        "/api/v1/sites": 5,
        "/api/v1/jobs": 6,
        f"/api/v1/jobs?site_id={sites[1]}": 0,
        f"/api/v1/jobs?site_id={sites[0]}": 6,
        f"/api/v1/sites/{sites[0]}/scenarios": 3,
        f"/api/v1/sites/{sites[0]}/files": 3,
        f"/api/v1/sites/{sites[0]}/plans": 0,
    }
    for url, total in lists.items():
        joiner = "&" if "?" in url else "?"
        everything, single = _walk(contract, url)
        paged, pages = _walk(contract, f"{url}{joiner}limit=2")
        assert paged == everything == sorted(everything) and len(everything) == total, url
        assert len(single) == 1 and single[0]["total"] == total
        assert [page["count"] for page in pages] == [2] * (total // 2) + ([total % 2] if total % 2 or not total else [])
        assert all(page["total"] == total for page in pages)
        if "site_id" in url and len(pages) > 1:
            assert "site_id=" in pages[0]["next"]  # the filter follows the pages
    for bad in ("limit=0", "limit=501", "after_id=-1", "limit=x"):
        refused = contract.get(f"/api/v1/sites?{bad}")
        assert refused.status_code == 422 and refused.json()["field"].startswith("query."), bad


def test_the_document_states_the_paging_of_every_list_route(contract: Service) -> None:
    document = _document(contract)
    listed = [
        "list_sites",
        "list_jobs",
        "list_site_scenarios",
        "list_site_files",
        "list_plans",
        "list_vehicles",
        "list_deliveries",
    ]
    found = []
    for operations in document["paths"].values():
        for operation in operations.values():
            if operation["operationId"] not in listed:
                continue
            found.append(operation["operationId"])
            parameters = {p["name"]: p["schema"] for p in operation["parameters"] if p["in"] == "query"}
            assert parameters["limit"]["default"] == 50 and parameters["limit"]["maximum"] == 500
            assert "after_id" in parameters
            assert "Link" in operation["responses"]["200"]["headers"]
            page = operation["responses"]["200"]["content"]["application/json"]["schema"]["$ref"].rsplit("/", 1)[1]
            assert {"data", "count", "total", "next"} <= set(document["components"]["schemas"][page]["properties"])
    assert sorted(found) == sorted(listed)


def test_a_queued_jobs_result_is_not_ready_not_missing(contract: Service) -> None:
    # It once answered 404, which Schemathesis' linked requests read as "created resource not found".
    site_id = _site(contract)
    scenario = contract.post(f"/api/v1/sites/{site_id}/scenarios", json=reference_scenario()).json()
    job = contract.post("/api/v1/jobs", json={"scenario_id": scenario["id"]}).json()
    for part in ("", "/trajectory", "/trajectory.csv", "/solution.json"):
        answer = contract.get(f"/api/v1/jobs/{job['id']}/result{part}")
        assert answer.status_code == 409, (part, answer.text)
        assert "no result yet" in answer.json()["detail"] and f"/api/v1/jobs/{job['id']}" in answer.json()["detail"]
    assert contract.get("/api/v1/jobs/999/result").status_code == 404
