"""The OpenAPI document is complete, the docs work offline, settings refuse bad values, compose is valid."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml
from pydantic import ValidationError

from backend.settings import Settings
from tests.service.conftest import REPO, Service


def test_every_operation_has_an_id_a_response_model_and_error_responses(service: Service) -> None:
    document = service.client.get("/openapi.json").json()
    operation_ids = []
    for path, operations in document["paths"].items():
        for method, operation in operations.items():
            where = f"{method.upper()} {path}"
            operation_ids.append(operation.get("operationId"))
            assert operation.get("operationId"), where
            responses = operation["responses"]
            success = [code for code in responses if code.startswith("2")]
            assert success, f"{where} documents no success response"
            assert any(responses[code].get("content") for code in success), f"{where} has no response body schema"
            if path != "/api/v1/health":
                for code in ("401", "404", "422"):
                    assert code in responses, f"{where} does not document {code}"
                    schema = responses[code]["content"]["application/json"]["schema"]
                    assert schema["$ref"].endswith("/ErrorPublic"), where
    assert len(operation_ids) == len(set(operation_ids)), "operation ids repeat"


def test_docs_are_served_without_a_cdn(service: Service) -> None:
    page = service.client.get("/docs")
    assert page.status_code == 200
    assert "cdn.jsdelivr.net" not in page.text and "unpkg.com" not in page.text
    assets = [part.split('"')[0] for part in page.text.split('src="')[1:]]
    assets += [part.split('"')[0] for part in page.text.split('href="')[1:] if ".css" in part.split('"')[0]]
    assert assets
    for asset in assets:
        assert asset.startswith("/"), f"the docs page loads {asset} from elsewhere"
        assert service.client.get(asset).status_code == 200, asset


@pytest.mark.parametrize(
    ("variable", "value", "words"),
    [
        ("WORKSITE_WORKERS", "0", "workers"),
        ("WORKSITE_WORKERS", "many", "workers"),
        ("WORKSITE_MAX_UPLOAD_MB", "-1", "max_upload_mb"),
        ("WORKSITE_DATABASE_URL", "mysql://localhost/x", "WORKSITE_DATABASE_URL"),
        ("WORKSITE_PORT", "70000", "port"),
    ],
)
def test_bad_settings_are_refused_at_start(
    monkeypatch: pytest.MonkeyPatch, variable: str, value: str, words: str
) -> None:
    monkeypatch.setenv(variable, value)
    with pytest.raises(ValidationError, match=words):
        Settings()


def test_a_data_dir_that_is_a_file_is_refused(tmp_path: Path) -> None:
    blocker = tmp_path / "data"
    blocker.write_text("not a folder")
    with pytest.raises(ValidationError, match="not a folder"):
        Settings(data_dir=blocker)


def test_docker_compose_names_the_services_and_the_database() -> None:
    compose = yaml.safe_load((REPO / "docker-compose.yml").read_text())
    services = compose["services"]
    assert {"api", "worker", "db"} <= set(services)
    assert services["db"]["image"].startswith("postgres:16")
    for name in ("api", "worker"):
        environment = services[name]["environment"]
        assert environment["WORKSITE_DATABASE_URL"].startswith("postgresql://")
        assert "@db:5432/" in environment["WORKSITE_DATABASE_URL"]
        assert services[name]["depends_on"]["db"]["condition"] == "service_healthy"
    for name in ("api", "db", "scheduler", "dask-worker-1", "dask-worker-2"):
        assert "healthcheck" in services[name]
    # Jobs run on the Dask cluster (issue 18): the dispatcher names the scheduler, the workers join it.
    assert services["worker"]["environment"]["WORKSITE_JOB_ENGINE"] == "dask"
    scheduler_url = services["worker"]["environment"]["WORKSITE_DASK_SCHEDULER"]
    assert scheduler_url == "tcp://scheduler:8786" and "8786" in " ".join(services["scheduler"]["command"])
    for name in ("dask-worker-1", "dask-worker-2"):
        assert scheduler_url in " ".join(services[name]["command"])
        assert services[name]["depends_on"]["scheduler"]["condition"] == "service_healthy"
        assert services[name]["environment"]["OMP_NUM_THREADS"] == "1"
    assert "pgdata" in compose["volumes"]
    assert any(str(volume).startswith("pgdata:") for volume in services["db"]["volumes"])
