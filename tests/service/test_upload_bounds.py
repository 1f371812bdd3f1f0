"""Uploads bounded by what they decode to, and file names normalized (issue 23, items 4-5), over real HTTP.

Each test runs on an SQLite file and on PostgreSQL (the ``database_url`` fixture). A refused
upload leaves no row and no stored file, and what the site held before is untouched.
"""

from __future__ import annotations

import hashlib
import io
from collections.abc import Iterator
from functools import cache
from pathlib import Path

import httpx
import numpy as np
import pytest
import tifffile
from fastapi.testclient import TestClient

from backend.app import create_app
from tests.service.conftest import TERRAIN_DIR, Service, make_settings

# The probe's bomb: a Deflate-compressed 8000 x 8000 float32 raster of one value, a few hundred KB.
BOMB_SIDE = 8000
TILE_SIDE = 800  # tifffile wants tiles in multiples of 16
GULLY = (TERRAIN_DIR / "landlab_west_bijou_gully.asc").read_bytes()


@pytest.fixture
def service(tmp_path: Path, database_url: str) -> Iterator[Service]:
    """The real service on the test's database; no job workers, as nothing here runs a job."""
    keys: list[str] = []
    settings = make_settings(tmp_path / "data", database_url, run_jobs=False)
    with TestClient(create_app(settings, announce=keys.append)) as client:
        yield Service(client, keys[0], settings)


@cache
def _constant_geotiff(side: int, tile: int) -> bytes:
    """A georeferenced (1 m pixels), tiled, Deflate-compressed GeoTIFF of ``side`` x ``side`` cells at 100 m.

    Written tile by tile, so the test never holds the inflated raster either.
    """

    def tiles() -> Iterator[np.ndarray]:
        block = np.full((tile, tile), 100.0, dtype=np.float32)
        for _ in range((side // tile) ** 2):
            yield block

    buffer = io.BytesIO()
    tifffile.imwrite(
        buffer,
        tiles(),
        shape=(side, side),
        dtype=np.float32,
        tile=(tile, tile),
        compression="zlib",
        extratags=[
            (33550, 12, 3, (1.0, 1.0, 0.0), False),
            (33922, 12, 6, (0.0, 0.0, 0.0, 0.0, float(side), 0.0), False),
        ],
    )
    return buffer.getvalue()


def _site(service: Service, name: str = "bounds") -> int:
    return int(service.post("/api/v1/sites", json={"name": name}).json()["id"])


def _upload(service: Service, site_id: int, kind: str, name: str, data: bytes, **form: str) -> httpx.Response:
    return service.post(f"/api/v1/sites/{site_id}/{kind}", files={"file": (name, data)}, data=form)


def _raw_upload(service: Service, site_id: int, kind: str, raw_name: bytes, data: bytes, **form: str) -> httpx.Response:
    """A multipart upload whose file name is sent byte for byte (httpx would percent-encode control characters)."""
    boundary = b"worksite-test-boundary"
    parts = [
        b"--" + boundary + b'\r\nContent-Disposition: form-data; name="' + key.encode() + b'"\r\n\r\n' + value.encode()
        for key, value in form.items()
    ]
    parts.append(
        b"--" + boundary + b'\r\nContent-Disposition: form-data; name="file"; filename="' + raw_name + b'"\r\n'
        b"Content-Type: application/octet-stream\r\n\r\n" + data
    )
    body = b"\r\n".join(parts) + b"\r\n--" + boundary + b"--\r\n"
    headers = service.headers() | {"Content-Type": "multipart/form-data; boundary=" + boundary.decode()}
    return service.client.post(f"/api/v1/sites/{site_id}/{kind}", content=body, headers=headers)


def _stored_files(service: Service) -> list[Path]:
    return [path for path in service.settings.upload_dir.rglob("*") if path.is_file()]


def _files(service: Service, site_id: int) -> list[dict[str, object]]:
    return list(service.get(f"/api/v1/sites/{site_id}/files").json()["data"])


def _assert_refused_and_nothing_kept(response: httpx.Response, status: int, service: Service, site_id: int) -> str:
    assert response.status_code == status, response.text
    body = response.json()
    assert body["detail"] and "Traceback" not in body["detail"]
    assert _files(service, site_id) == []
    return str(body["detail"])


def test_a_geotiff_bomb_is_refused_from_its_header_and_the_stored_terrain_is_intact(service: Service) -> None:
    bomb = _constant_geotiff(BOMB_SIDE, TILE_SIDE)
    assert len(bomb) < 1_000_000  # a few hundred KB on the wire, 256 MB of float32 once inflated
    fresh = _site(service, "fresh")
    detail = _assert_refused_and_nothing_kept(_upload(service, fresh, "terrain", "bomb.tif", bomb), 413, service, fresh)
    assert "8,000 x 8,000 = 64,000,000 cells" in detail
    assert f"at most {service.settings.max_upload_cells:,} cells" in detail
    assert "coarser cell or clip it" in detail and "WORKSITE_MAX_UPLOAD_CELLS" in detail
    assert _stored_files(service) == []
    # The same file on a site that has a terrain: refused, and the terrain it had is still its latest.
    site = _site(service, "with terrain")
    kept = _upload(service, site, "terrain", "gully.asc", GULLY)
    assert kept.status_code == 201, kept.text
    refused = _upload(service, site, "terrain", "bomb.tif", bomb)
    assert refused.status_code == 413, refused.text
    assert [row["id"] for row in _files(service, site)] == [kept.json()["id"]]
    content = service.get(f"/api/v1/sites/{site}/files/{kept.json()['id']}/content")
    assert hashlib.sha256(content.content).hexdigest() == kept.json()["sha256"] == hashlib.sha256(GULLY).hexdigest()
    assert len(_stored_files(service)) == 1
    # Built the same way but of a size the service takes, it is read: what refused the bomb is its size.
    small = _upload(service, fresh, "terrain", "small.tif", _constant_geotiff(2 * TILE_SIDE, TILE_SIDE))
    assert small.status_code == 201, small.text
    assert small.json()["summary"]["valid_cell_count"] == (2 * TILE_SIDE) ** 2


def test_an_esri_ascii_grid_whose_header_claims_a_huge_grid_is_refused(service: Service) -> None:
    site = _site(service)
    claim = b"ncols 100000\nnrows 100000\nxllcorner 0\nyllcorner 0\ncellsize 1\nNODATA_value -9999\n1 2\n3 4\n"
    detail = _assert_refused_and_nothing_kept(_upload(service, site, "terrain", "claim.asc", claim), 413, service, site)
    assert "100,000 x 100,000 = 10,000,000,000 cells" in detail and "WORKSITE_MAX_UPLOAD_CELLS" in detail
    assert _stored_files(service) == []


@pytest.mark.parametrize("cell_size_m", ["1e-300", "1e300"])
@pytest.mark.parametrize(("kind", "data"), [("terrain", b"1,2\n3,4\n"), ("materials", b"sand,gravel\nsand,sand\n")])
def test_a_grid_with_a_cell_size_no_survey_has_is_refused_not_stored_with_a_null_area(
    service: Service, kind: str, data: bytes, cell_size_m: str
) -> None:
    site = _site(service)
    response = _upload(service, site, kind, "grid.csv", data, cell_size_m=cell_size_m)
    detail = _assert_refused_and_nothing_kept(response, 422, service, site)
    assert "0.001 m to 10000 m" in detail and response.json()["field"] == "cell_size_m"
    assert _stored_files(service) == []


def test_a_nul_in_a_file_name_is_refused_with_400_on_every_upload_route(service: Service) -> None:
    site = _site(service)
    for kind, data, form in (
        ("terrain", GULLY, {}),
        ("materials", b"sand,gravel\nsand,sand\n", {"cell_size_m": "10"}),
        ("design", GULLY, {}),
    ):
        response = _raw_upload(
            service, site, kind, b"gully\x00.asc" if kind != "materials" else b"soil\x00.csv", data, **form
        )
        assert response.status_code == 400, (kind, response.text)
        body = response.json()
        assert "NUL" in body["detail"] and "rename the file" in body["detail"] and body["field"] == "file"
        if kind == "terrain":  # the design and material map need a terrain: one without NUL, stored as sent
            terrain = _upload(service, site, "terrain", "gully.asc", GULLY)
            assert terrain.status_code == 201, terrain.text
    assert [row["filename"] for row in _files(service, site)] == ["gully.asc"]
    assert len(_stored_files(service)) == 1


def test_other_control_characters_are_removed_and_unicode_names_kept(service: Service) -> None:
    site = _site(service)
    # BEL, ESC (a terminal colour sequence), DEL, C1 NEL (U+0085) and a line separator (U+2028).
    raw = "gul\x07ly \x1b[31m\x7f\u0085\u2028Süd.asc".encode()
    response = _raw_upload(service, site, "terrain", raw, GULLY)
    assert response.status_code == 201, response.text
    stored = response.json()
    assert stored["filename"] == "gully [31mSüd.asc"
    assert any("Control characters were removed" in note for note in stored["summary"]["notes"])
    unicode_name = "Böschung Nord – 地形 (v2).asc"
    plain = _upload(service, site, "terrain", unicode_name, GULLY)
    assert plain.status_code == 201, plain.text
    assert plain.json()["filename"] == unicode_name
    assert not any("Control characters" in note for note in plain.json()["summary"]["notes"])
    assert [row["filename"] for row in _files(service, site)] == ["gully [31mSüd.asc", unicode_name]
    only_controls = _raw_upload(service, site, "terrain", b"\x07\x1b", GULLY)
    assert only_controls.status_code == 422 and only_controls.json()["field"] == "file"
