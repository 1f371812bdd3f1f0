"""CAN addresses per site (issue 23, item 7), on SQLite and PostgreSQL.

Two sites may give their vehicles the same address (each site has its own bus); within a site the
second is a 409 naming only that site's vehicle. Migration 0007 lifts the old service-wide
uniqueness on a database with vehicles. ``worksite gateway``'s core, on a real virtual CAN bus,
writes telemetry to the vehicle of the site whose bus it serves, and without a site it refuses to
guess between two sites' vehicles at one address.
"""

from __future__ import annotations

import threading
import time
from typing import Any

import pytest
from alembic import command
from alembic.config import Config
from cryptography.fernet import Fernet, MultiFernet
from sqlalchemy import Engine, select
from sqlalchemy.exc import IntegrityError
from sqlalchemy.orm import sessionmaker

from backend.database import MIGRATIONS_DIR, make_engine
from backend.gateway import Gateway
from backend.orm import Job
from backend.vehicle_keys import service_key
from backend.vehicle_orm import Delivery, Vehicle
from tests.bridge.bus_helpers import virtual_settings
from tests.service.conftest import Service
from worksite_engine.bridge.bus.link import CanLink
from worksite_engine.bridge.telemetry import Telemetry, telemetry_frames

ADDRESS = 0x85
GATEWAY_ADDRESS = 0x80


def _vehicle(service: Service, site_id: int, name: str, address: int = ADDRESS, key: str | None = None) -> Any:
    return service.post("/api/v1/vehicles", key, json={"site_id": site_id, "name": name, "can_address": address})


def test_two_sites_may_use_one_address_and_a_site_may_not_use_it_twice(service: Service) -> None:
    north = service.post("/api/v1/sites", json={"name": "north"}).json()["id"]
    south = service.post("/api/v1/sites", json={"name": "south"}).json()["id"]
    north_manager = service.make_key("site_manager", (north,))
    south_manager = service.make_key("site_manager", (south,))
    theirs = _vehicle(service, north, "north loader", key=north_manager)
    assert theirs.status_code == 201, theirs.text
    ours = _vehicle(service, south, "south loader", key=south_manager)
    assert ours.status_code == 201, ours.text
    assert ours.json()["can_address"] == theirs.json()["can_address"] == ADDRESS
    again = _vehicle(service, south, "south loader 2", key=south_manager)
    assert again.status_code == 409 and again.json()["field"] == "can_address"
    detail = again.json()["detail"]
    assert f"CAN address {ADDRESS} is already vehicle {ours.json()['id']}'s (south loader)" in detail
    # Nothing of the other site is told: not its vehicle's id, nor its name.
    assert f"vehicle {theirs.json()['id']}" not in detail and "north" not in detail
    listed = service.get(f"/api/v1/vehicles?site_id={south}", south_manager).json()
    assert [vehicle["name"] for vehicle in listed["data"]] == ["south loader"]


def test_racing_registrations_of_one_address_give_one_vehicle_and_409s(service: Service) -> None:
    site = service.post("/api/v1/sites", json={"name": "race"}).json()["id"]
    racers = 8
    start = threading.Barrier(racers)
    answers: list[Any] = []

    def register(index: int) -> None:
        start.wait()
        answers.append(_vehicle(service, site, f"loader {index}"))

    threads = [threading.Thread(target=register, args=(index,)) for index in range(racers)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join(60)
    codes = sorted(answer.status_code for answer in answers)
    assert codes == [201] + [409] * (racers - 1), [answer.text for answer in answers]
    assert all("is already vehicle" in answer.json()["detail"] for answer in answers if answer.status_code == 409)


SERVICE_KEY = Fernet.generate_key()


def _alembic(engine: Engine, revision: str, down: bool = False) -> None:
    config = Config()
    config.set_main_option("script_location", str(MIGRATIONS_DIR))
    with engine.begin() as connection:
        config.attributes["connection"] = connection
        config.attributes["service_key"] = lambda: MultiFernet([Fernet(SERVICE_KEY)])  # migration 0010 seals keys
        (command.downgrade if down else command.upgrade)(config, revision)


def _add_vehicle(engine: Engine, site_id: int, address: int, key_column: str = "key_sealed") -> None:
    """A vehicle row as the schema of the moment has it (the ORM knows only the head's)."""
    key = Fernet(SERVICE_KEY).encrypt(b"0" * 32).decode() if key_column == "key_sealed" else "00"
    with engine.begin() as connection:
        connection.exec_driver_sql(
            f"INSERT INTO vehicles (site_id, name, can_address, machine, {key_column}, next_sequence, created_at) "
            f"VALUES ({site_id}, 'v{address}', {address}, 'm', '{key}', 1, '2025-01-01')"
        )


def test_migration_0007_lifts_the_service_wide_uniqueness_on_a_database_with_vehicles(database_url: str) -> None:
    engine = make_engine(database_url.replace("postgresql://", "postgresql+psycopg://"))
    sessions = sessionmaker(engine)
    try:
        _alembic(engine, "0005")
        with engine.begin() as connection:  # rows as 0005 knew them (the ORM now knows 0007's table)
            connection.exec_driver_sql(
                "INSERT INTO sites (id, name, origin_x_m, origin_y_m, origin_elevation_m, "
                "notes, created_at) VALUES (1, 'a', 0, 0, 0, '', '2025-01-01'), "
                "(2, 'b', 0, 0, 0, '', '2025-01-01')"
            )
            connection.exec_driver_sql(
                "INSERT INTO vehicles (site_id, name, can_address, machine, key_hex, "
                "next_sequence, created_at) VALUES (1, 'kept', 5, 'm', '00', 3, '2025-01-01')"
            )
        _alembic(engine, "head")
        with sessions() as session:
            kept = session.scalar(select(Vehicle))
            # Migration 0009 moved address 5 to 0x85 (out of J1939's preassigned range); 0010 sealed its key.
            assert kept is not None and (kept.name, kept.can_address, kept.next_sequence) == ("kept", 0x85, 3)
            assert Fernet(SERVICE_KEY).decrypt(kept.key_sealed.encode()) == b"\x00"
        _add_vehicle(engine, 2, 0x85)  # another site: allowed now
        with pytest.raises(IntegrityError):
            _add_vehicle(engine, 1, 0x85)  # the same site: still refused, by the database itself
        with sessions() as session:  # the downgrade needs addresses unique across sites again
            session.query(Vehicle).filter(Vehicle.site_id == 2).delete()
            session.commit()
        _alembic(engine, "0006", down=True)
        with pytest.raises(IntegrityError):
            _add_vehicle(engine, 2, 5, key_column="key_hex")
    finally:
        engine.dispose()


def _telemetry(plan_id: int) -> Telemetry:
    return Telemetry(
        x_m=12.5, y_m=-3.0, heading_rad=1.0, lift_cylinder_m=1.2, bucket_angle_rad=0.1, engine_speed_rad_s=100.0,
        speed_m_s=1.5, fuel_rate_l_h=20.0, plan_id=plan_id, progress_percent=40.0, state="driving", sample_index=7,
    )  # fmt: skip


def _hear(gateway: Gateway, vehicle_link: CanLink, telemetry: Telemetry) -> None:
    """The vehicle at ADDRESS sends its telemetry twice (10 Hz) and the gateway listens."""
    for counter in range(2):
        vehicle_link.send_all(telemetry_frames(telemetry, ADDRESS, counter))
        gateway.listen(0.1)
    gateway.listen(0.3)


def test_the_gateway_serves_its_sites_bus_and_never_guesses_between_sites(service: Service) -> None:
    north = service.post("/api/v1/sites", json={"name": "north"}).json()["id"]
    south = service.post("/api/v1/sites", json={"name": "south"}).json()["id"]
    north_vehicle = _vehicle(service, north, "north loader").json()
    south_vehicle = _vehicle(service, south, "south loader").json()
    sessions = service.client.app.state.sessions  # type: ignore[attr-defined]
    keys = service_key(service.settings)
    bus = virtual_settings()
    with CanLink(bus) as gateway_link, CanLink(bus) as vehicle_link:
        south_gateway = Gateway(sessions, gateway_link, GATEWAY_ADDRESS, site_id=south, service_keys=keys)
        _hear(south_gateway, vehicle_link, _telemetry(plan_id=41))
        assert service.get(f"{south_vehicle['url']}/telemetry").json()["plan_id"] == 41
        assert service.get(f"{north_vehicle['url']}/telemetry").status_code == 404  # not on this bus
        # Without a site, address 0x85 is two sites' vehicles: the gateway writes to neither.
        every_site_gateway = Gateway(sessions, gateway_link, GATEWAY_ADDRESS, service_keys=keys)
        time.sleep(0.6)  # past the per-address write interval
        _hear(every_site_gateway, vehicle_link, _telemetry(plan_id=42))
        assert service.get(f"{south_vehicle['url']}/telemetry").json()["plan_id"] == 41
        assert service.get(f"{north_vehicle['url']}/telemetry").status_code == 404
        # Deliveries: a site's gateway sends only its site's; one serving every site fails a shared address's.
        with sessions() as session:
            job = Job(site_id=north, scenario_id=None)
            session.add(job)
            session.flush()
            delivery = Delivery(job_id=job.id, vehicle_id=north_vehicle["id"], site_id=north, sequence=1, payload=b"")
            session.add(delivery)
            session.commit()
            delivery_id = delivery.id
        assert not south_gateway.send_next()
        assert service.get(f"/api/v1/deliveries/{delivery_id}").json()["status"] == "queued"
        assert every_site_gateway.send_next()
        failed = service.get(f"/api/v1/deliveries/{delivery_id}").json()
        assert failed["status"] == "failed" and "run one gateway per site's bus" in failed["reason"]
        assert "south" not in failed["reason"] and "vehicle " not in failed["reason"]  # it names nobody
