"""Translation invariance at 1 mm through the service (issue 24), on an SQLite file and on PostgreSQL.

The report's cycle is solved on a local site at (0, 0) and on the West Bijou survey's UTM site
(EPSG:32613) at (559740, 4380330). Every download of the two must be the same cycle shifted, to 1 mm:
the stored trajectory (JSON, gzip too), its CSV, solution.json, and a plan's cycle table, per-vehicle
trajectory (JSON, CSV) and GeoJSON paths read back from the database. A delivery's payload decodes, with
the origin it states, to the same site poses shifted; a trajectory beyond the DBC's reach of the origin
is refused with a sentence, and nothing is stored.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np
from sqlalchemy import Float, inspect, select

from backend.gateway import Gateway
from backend.orm import Base, CycleCostRow, Job, Plan, SiteFile
from backend.vehicle_orm import Delivery
from tests.bridge.bus_helpers import virtual_settings
from tests.service.conftest import Service
from tests.shifted_scene import (
    GULLY_CORNER_M,
    MILLIMETRE_M,
    SHIFT_M,
    assert_shifted,
    csv_columns,
    cycle_document,
    gully_asc,
    plan_document,
)
from worksite_engine.bridge.bus.link import CanLink
from worksite_engine.bridge.setpoints import decode_payload, resample
from worksite_engine.bridge.site_origin import SiteOrigin
from worksite_engine.bridge.telemetry import Telemetry, telemetry_frames

LOCAL_SHIFT = (-int(SHIFT_M[0]), -int(SHIFT_M[1]))  # the survey moved so that the pile stands at (0, 0)


def _site(service: Service, name: str, crs: dict[str, Any] | None, terrain: bytes) -> int:
    site = service.post("/api/v1/sites", json={"name": name, "crs": crs})
    assert site.status_code == 201, site.text
    site_id = int(site.json()["id"])
    form = {"crs": f"EPSG:{crs['epsg']}"} if crs else {}
    upload = service.post(f"/api/v1/sites/{site_id}/terrain", files={"file": ("gully.asc", terrain)}, data=form)
    assert upload.status_code == 201, upload.text
    return site_id


def _job(service: Service, site_id: int, dx_m: float, dy_m: float) -> str:
    scenario = service.post(f"/api/v1/sites/{site_id}/scenarios", json=cycle_document(dx_m, dy_m))
    assert scenario.status_code == 201, scenario.text
    return str(service.post("/api/v1/jobs", json={"scenario_id": scenario.json()["id"]}).headers["location"])


def _stored_plan(service: Service, site_id: int, key: str, solution: dict[str, Any], shift: tuple[float, float]) -> int:
    """A finished plan on the cycle's downloaded solution, written to the database as a plan job would."""
    with service.client.app.state.sessions() as session:  # type: ignore[attr-defined]
        terrain = session.scalar(select(SiteFile.id).where(SiteFile.site_id == site_id))
        session.add(CycleCostRow(key=key, status="optimal", document={"key": key, "solution": solution}))
        plan = Plan(
            site_id=site_id,
            name="shifted",
            request={},
            terrain_file_id=terrain,
            design_file_id=terrain,
            document=plan_document(key, solution, *shift),
        )
        session.add(plan)
        session.commit()
        return int(plan.id)


def test_the_same_cycle_at_the_origin_and_on_a_utm_site_downloads_shifted_to_the_millimetre(service: Service) -> None:
    local = _site(service, "gully, local grid", None, gully_asc(*LOCAL_SHIFT))
    utm = _site(service, "gully, UTM 13N", {"epsg": 32613}, gully_asc())
    job_urls = [_job(service, local, 0.0, 0.0), _job(service, utm, *SHIFT_M)]
    jobs = [service.wait_for_job(url, timeout_s=240) for url in job_urls]
    assert [job["status"] for job in jobs] == ["succeeded", "succeeded"], [job["message"] for job in jobs]
    results = [service.get(f"{url}/result").json() for url in job_urls]

    stored = [service.get(r["trajectory_url"]).json()["columns"] for r in results]
    assert_shifted(*stored, signal_tolerance=0.0)
    gzip_headers = {**service.headers(), "Accept-Encoding": "gzip"}
    zipped = [service.client.get(r["trajectory_url"], headers=gzip_headers) for r in results]
    assert all(z.headers["content-encoding"] == "gzip" for z in zipped)  # httpx decompresses it
    assert_shifted(*(z.json()["columns"] for z in zipped), signal_tolerance=0.0)
    tables = [csv_columns(service.get(r["csv_url"]).text) for r in results]
    assert_shifted(*tables, signal_tolerance=0.0)
    solutions = [service.get(r["json_url"]).json() for r in results]
    assert_shifted(*(s["trajectory"] for s in solutions), signal_tolerance=0.0)

    # A plan on each, read back from the database through the plan routes.
    plans = [
        _stored_plan(service, site, key, solution, shift)
        for site, key, solution, shift in zip(
            (local, utm), ("a" * 64, "b" * 64), solutions, ((0.0, 0.0), SHIFT_M), strict=True
        )
    ]
    cycle_tables = [csv_columns(service.get(f"/api/v1/plans/{p}/cycles?format=csv").text) for p in plans]
    assert [t.pop("trajectory_key") for t in cycle_tables] == [["a" * 64] * 2, ["b" * 64] * 2]  # stored apart
    assert_shifted(
        *cycle_tables,
        positions=(("dig_x_m", 0), ("dig_y_m", 1), ("dump_x_m", 0), ("dump_y_m", 1)),
        signal_tolerance=0.0,
    )
    vehicle_urls = [f"/api/v1/plans/{p}/vehicles/L1/trajectory" for p in plans]
    assert_shifted(*(service.get(url).json()["columns"] for url in vehicle_urls), signal_tolerance=0.0)
    assert_shifted(*(csv_columns(service.get(f"{url}?format=csv").text) for url in vehicle_urls), signal_tolerance=0.0)
    paths = [service.get(f"/api/v1/plans/{p}/paths").json() for p in plans]
    assert paths[1]["crs"]["properties"]["name"] == "EPSG:32613"
    for here, there in zip(paths[0]["features"], paths[1]["features"], strict=True):
        a, b = np.array(here["geometry"]["coordinates"]), np.array(there["geometry"]["coordinates"])
        assert a.shape == b.shape and np.max(np.abs(b - np.array(SHIFT_M) - a)) <= MILLIMETRE_M

    # Deliveries: each from its site's origin (the terrain's south-west corner), to the same site poses shifted.
    deliveries = []
    for site, job in zip((local, utm), jobs, strict=True):
        vehicle = service.post("/api/v1/vehicles", json={"site_id": site, "name": "loader", "can_address": 0x85}).json()
        made = service.post(f"{job['url']}/result/deliveries", json={"vehicle_id": vehicle["id"]})
        assert made.status_code == 202, made.text
        deliveries.append((vehicle, made.json()))
    local_corner = (GULLY_CORNER_M[0] + LOCAL_SHIFT[0], GULLY_CORNER_M[1] + LOCAL_SHIFT[1])
    assert [(d["origin_x_m"], d["origin_y_m"]) for _, d in deliveries] == [local_corner, GULLY_CORNER_M]
    assert service.get(deliveries[1][1]["url"]).json()["origin_y_m"] == GULLY_CORNER_M[1]
    site_poses = []
    with service.client.app.state.sessions() as session:  # type: ignore[attr-defined]
        for (vehicle, public), columns in zip(deliveries, stored, strict=True):
            row = session.get(Delivery, public["id"])
            assert row is not None
            _, setpoints = decode_payload(row.payload, service.settings.can_gateway_address, vehicle["can_address"])
            origin = SiteOrigin(row.origin_x_m, row.origin_y_m)
            poses = np.array([(p.x_m, p.y_m) for p in map(origin.site, setpoints)])
            meant = np.array([(p.x_m, p.y_m) for p in resample(columns, service.settings.can_setpoint_rate_hz)])
            assert np.max(np.abs(poses - meant)) <= 0.5 * MILLIMETRE_M + 1e-9  # the DBC's quantization
            site_poses.append(poses)
    assert np.max(np.abs(site_poses[1] - np.array(SHIFT_M) - site_poses[0])) <= MILLIMETRE_M

    # A terrain far from the cycle moves the local site's origin 10 km east: the plan no longer reaches it.
    far = gully_asc(10_000 - GULLY_CORNER_M[0], LOCAL_SHIFT[1])
    assert service.post(f"/api/v1/sites/{local}/terrain", files={"file": ("far.asc", far)}).status_code == 201
    refused = service.post(f"{jobs[0]['url']}/result/deliveries", json={"vehicle_id": deliveries[0][0]["id"]})
    assert refused.status_code == 409, refused.text
    sentence = refused.json()["detail"]
    assert (
        "trajectory's x_m is 14.000 m at t = 0.0 s, -9,986.000 m from the plan's site origin x = 10,000 m" in sentence
    )
    assert "from -8,388.608 to 8,388.607 m of its origin" in sentence, sentence
    assert service.get(f"{jobs[0]['url']}/result/deliveries").json()["count"] == 1  # nothing stored
    with service.client.app.state.sessions() as session:  # type: ignore[attr-defined]
        assert len(list(session.scalars(select(Delivery.id)))) == 2


def test_every_float_column_is_double_precision_and_a_utm_position_round_trips(service: Service) -> None:
    engine = service.client.app.state.engine  # type: ignore[attr-defined]
    # SQLite stores every REAL as an 8-byte IEEE float; PostgreSQL's FLOAT without a precision is float8.
    double = ("FLOAT", "REAL", "DOUBLE PRECISION") if engine.dialect.name == "sqlite" else ("DOUBLE PRECISION",)
    reflected = inspect(engine)
    for table in Base.metadata.sorted_tables:
        types = {c["name"]: c["type"] for c in reflected.get_columns(table.name)}
        for column in table.columns:
            if isinstance(column.type, Float):
                kind = str(types[column.name].compile(dialect=engine.dialect)).upper()
                assert kind in double, (table.name, column.name, kind)
    northing = 4_380_330.123456789
    site = service.post("/api/v1/sites", json={"name": "float", "origin_x_m": 559_740.000_123, "origin_y_m": northing})
    assert site.status_code == 201, site.text
    fetched = service.get(f"/api/v1/sites/{site.json()['id']}").json()
    assert (fetched["origin_x_m"], fetched["origin_y_m"]) == (559_740.000_123, northing)


def _hear(gateway: Gateway, vehicle_link: CanLink, x_m: float, y_m: float, plan_id: int) -> None:
    """A vehicle at 0x85 reports a relative position twice (10 Hz); the gateway listens past its write interval."""
    telemetry = Telemetry(
        x_m=x_m, y_m=y_m, heading_rad=1.0, lift_cylinder_m=1.2, bucket_angle_rad=0.1, engine_speed_rad_s=100.0,
        speed_m_s=1.5, fuel_rate_l_h=20.0, plan_id=plan_id, progress_percent=40.0, state="driving", sample_index=7,
    )  # fmt: skip
    time.sleep(0.6)
    for counter in range(2):
        vehicle_link.send_all(telemetry_frames(telemetry, 0x85, counter))
        gateway.listen(0.1)
    gateway.listen(0.3)


def test_the_gateway_turns_relative_telemetry_back_into_site_coordinates(service: Service) -> None:
    site = _site(service, "gully, UTM 13N", {"epsg": 32613}, gully_asc())
    vehicle = service.post("/api/v1/vehicles", json={"site_id": site, "name": "loader", "can_address": 0x85}).json()
    sessions = service.client.app.state.sessions  # type: ignore[attr-defined]
    with sessions() as session:  # a plan sent from an origin of its own (the site's terrain was elsewhere then)
        job = Job(site_id=site, scenario_id=None)
        session.add(job)
        session.flush()
        earlier = Delivery(
            job_id=job.id, vehicle_id=vehicle["id"], site_id=site, sequence=1, payload=b"", origin_x_m=559_000,
            origin_y_m=4_380_000, status="delivered",
        )  # fmt: skip
        session.add(earlier)
        session.commit()
        earlier_id = earlier.id
    url = f"{vehicle['url']}/telemetry"
    bus = virtual_settings()
    with CanLink(bus) as gateway_link, CanLink(bus) as vehicle_link:
        gateway = Gateway(sessions, gateway_link, 0x80, site_id=site)
        _hear(gateway, vehicle_link, 12.5, -3.0, plan_id=earlier_id)  # relative to the plan's own origin
        heard = service.get(url).json()
        assert (heard["x_m"], heard["y_m"], heard["plan_id"]) == (559_012.5, 4_379_997.0, earlier_id)
        _hear(gateway, vehicle_link, 12.5, -3.0, plan_id=0)  # no plan: the site's origin, its terrain's corner
        heard = service.get(url).json()
        assert (heard["x_m"], heard["y_m"]) == (GULLY_CORNER_M[0] + 12.5, GULLY_CORNER_M[1] - 3.0)
