"""Vehicle keys at rest (issue 26, item 8) and vehicle addresses out of J1939's preassigned range, on SQLite and
PostgreSQL: the keys are sealed under the service key, a dump alone does not open them, a wrong or missing
service key is a sentence; migrations 0009 and 0010 move and seal what an older database holds."""

from __future__ import annotations

from pathlib import Path

import pytest
from alembic import command
from alembic.config import Config
from cryptography.fernet import Fernet, MultiFernet
from sqlalchemy import Engine, select, text
from sqlalchemy.orm import sessionmaker

from backend.database import MIGRATIONS_DIR, make_engine
from backend.orm import Job
from backend.vehicle_keys import SERVICE_KEY_FILE, ServiceKeyError, service_key, unseal
from backend.vehicle_orm import Delivery, Vehicle
from tests.service.conftest import Service, make_settings

SERVICE_KEY = Fernet.generate_key()


def _alembic(engine: Engine, revision: str, key: bytes | None = SERVICE_KEY, down: bool = False) -> None:
    config = Config()
    config.set_main_option("script_location", str(MIGRATIONS_DIR))
    with engine.begin() as connection:
        config.attributes["connection"] = connection
        config.attributes["service_key"] = None if key is None else (lambda: MultiFernet([Fernet(key)]))
        (command.downgrade if down else command.upgrade)(config, revision)


def test_a_vehicle_key_is_stored_only_sealed_and_opens_with_the_service_key(service: Service) -> None:
    site = service.post("/api/v1/sites", json={"name": "keys"}).json()["id"]
    made = service.post("/api/v1/vehicles", json={"site_id": site, "name": "l", "can_address": 0x85}).json()
    key_hex = made["key_hex"]
    sessions = service.client.app.state.sessions  # type: ignore[attr-defined]
    with sessions() as session:
        row = session.get(Vehicle, made["id"])
        assert (
            row is not None and key_hex not in row.key_sealed and bytes.fromhex(key_hex) not in row.key_sealed.encode()
        )
        sealed = row.key_sealed
    # The service key is the data folder's file (no setting), readable by its owner only.
    path = service.settings.data_dir / SERVICE_KEY_FILE
    assert path.stat().st_mode & 0o077 == 0
    assert unseal(service_key(service.settings), sealed, "v").hex() == key_hex
    # A dump alone (the row without the service key) opens nothing; another key is a sentence.
    other = make_settings(
        service.settings.data_dir, service.settings.database_url, vehicle_key_secret=Fernet.generate_key().decode()
    )
    with pytest.raises(ServiceKeyError, match="sealed under another one"):
        unseal(service_key(other), sealed, "vehicle 1")


def test_a_missing_or_malformed_service_key_is_a_sentence(tmp_path: Path) -> None:
    settings = make_settings(tmp_path, "")
    with pytest.raises(ServiceKeyError, match="WORKSITE_VEHICLE_KEY_SECRET, or restore"):
        service_key(settings)
    assert not (tmp_path / SERVICE_KEY_FILE).exists()  # only a first vehicle makes one
    with pytest.raises(ServiceKeyError, match="does not hold Fernet keys"):
        service_key(make_settings(tmp_path, "", vehicle_key_secret="not a key"))
    # Rotation: the first key seals, every one opens.
    old, new = Fernet.generate_key().decode(), Fernet.generate_key().decode()
    sealed = service_key(make_settings(tmp_path, "", vehicle_key_secret=old)).encrypt(b"k" * 32).decode()
    rotated = service_key(make_settings(tmp_path, "", vehicle_key_secret=f"{new},{old}"))
    assert unseal(rotated, sealed, "v") == b"k" * 32


def test_a_vehicle_outside_the_self_configurable_range_is_refused(service: Service) -> None:
    site = service.post("/api/v1/sites", json={"name": "range"}).json()["id"]
    for address in (5, 0x80, 0xF8):
        answer = service.post("/api/v1/vehicles", json={"site_id": site, "name": "l", "can_address": address})
        assert answer.status_code == 422


def test_migrations_0009_and_0010_move_addresses_and_seal_keys(database_url: str) -> None:
    engine = make_engine(database_url.replace("postgresql://", "postgresql+psycopg://"))
    sessions = sessionmaker(engine)
    clear = {5: "aa" * 32, 119: "bb" * 32, 120: "cc" * 32, 127: "dd" * 32}
    try:
        _alembic(engine, "0008")
        with engine.begin() as connection:  # rows as 0008 knew them
            connection.exec_driver_sql(
                "INSERT INTO sites (id, name, origin_x_m, origin_y_m, origin_elevation_m, notes, created_at) "
                "VALUES (1, 'a', 0, 0, 0, '', '2025-01-01')"
            )
            for address, key_hex in clear.items():
                connection.exec_driver_sql(
                    "INSERT INTO vehicles (site_id, name, can_address, machine, key_hex, next_sequence, created_at) "
                    f"VALUES (1, 'v{address}', {address}, 'm', '{key_hex}', 1, '2025-01-01')"
                )
        with sessions() as session:  # a plan made for address 5 and not yet sent (Job and Delivery as of 0008)
            job = Job(site_id=1, scenario_id=None)
            session.add(job)
            session.flush()
            vehicle_id = session.execute(text("SELECT id FROM vehicles WHERE can_address = 5")).scalar_one()
            session.add(Delivery(job_id=job.id, vehicle_id=vehicle_id, site_id=1, sequence=1, payload=b""))
            session.commit()
        with pytest.raises(RuntimeError, match="was given none"):
            _alembic(engine, "head", key=None)
        _alembic(engine, "head")
        with sessions() as session:
            rows = {v.name: v for v in session.scalars(select(Vehicle))}
            # 1-119 -> 0x80 + n; 120-127 (which would land on 248-255) -> the lowest free addresses of the site.
            assert {n: v.can_address for n, v in rows.items()} == {"v5": 0x85, "v119": 0xF7, "v120": 0x81, "v127": 0x82}
            delivery = session.scalar(select(Delivery))
            assert delivery is not None and delivery.status == "failed" and "from 0x05 to 0x85" in delivery.reason
            keys = MultiFernet([Fernet(SERVICE_KEY)])
            assert {n: unseal(keys, v.key_sealed, n).hex() for n, v in rows.items()} == {
                f"v{a}": k for a, k in clear.items()
            }
        _alembic(engine, "0008", down=True)
        with engine.begin() as connection:
            back = dict(connection.execute(text("SELECT name, key_hex FROM vehicles")).all())
            addresses = dict(connection.execute(text("SELECT name, can_address FROM vehicles")).all())
        assert back == {f"v{a}": k for a, k in clear.items()}
        assert addresses["v5"] == 5 and addresses["v119"] == 119
    finally:
        engine.dispose()
