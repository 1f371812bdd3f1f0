"""Database engine, sessions and migrations.

SQLite is the embedded default: one file in the data folder, in WAL mode so worker processes
can write progress while the API reads. PostgreSQL is chosen by ``WORKSITE_DATABASE_URL``.
The schema is brought up to date by Alembic at every start.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

from alembic import command
from alembic.config import Config
from sqlalchemy import Engine, create_engine, event
from sqlalchemy.orm import Session, sessionmaker
from sqlalchemy.pool import NullPool

MIGRATIONS_DIR = Path(__file__).resolve().parent / "migrations"
# A writer holding SQLite's lock makes others wait up to this long instead of failing at once.
SQLITE_BUSY_TIMEOUT_MS = 15_000


# An admitted request never waits for a connection (the pool is sized above the requests in flight,
# backend/admission.py); if one still must, it gives up after this long rather than hold its thread.
POOL_TIMEOUT_S = 5.0


def make_engine(url: str, pool_size: int = 40) -> Engine:
    """The service's engine: ``pool_size`` connections, as many as its request threads (``request_capacity``)."""
    if url.startswith("sqlite"):
        # No overflow: overflow connections would be opened, given their PRAGMAs and closed on every request.
        engine = create_engine(
            url,
            connect_args={"check_same_thread": False, "timeout": SQLITE_BUSY_TIMEOUT_MS / 1000},
            pool_size=pool_size,
            max_overflow=0,
            pool_timeout=POOL_TIMEOUT_S,
        )

        @event.listens_for(engine, "connect")
        def _sqlite_pragmas(connection: Any, _record: Any) -> None:
            cursor = connection.cursor()
            cursor.execute("PRAGMA journal_mode=WAL")
            cursor.execute("PRAGMA foreign_keys=ON")
            cursor.execute(f"PRAGMA busy_timeout={SQLITE_BUSY_TIMEOUT_MS}")
            cursor.close()

        return engine
    return create_engine(url, pool_size=pool_size, max_overflow=0, pool_timeout=POOL_TIMEOUT_S, pool_pre_ping=True)


def worker_engine(url: str) -> Engine:
    """A job process's engine: no pool (a few connections, held briefly), SQLite's busy wait as the service's."""
    connect_args = {"timeout": SQLITE_BUSY_TIMEOUT_MS / 1000} if url.startswith("sqlite") else {}
    return create_engine(url, poolclass=NullPool, connect_args=connect_args)


def migrate(engine: Engine, service_key: Callable[[], object] | None = None) -> None:
    """Apply every Alembic migration not yet applied (a no-op on an up-to-date database).

    ``service_key`` gives the Fernet key migration 0010 seals the vehicles' clear keys under (only called if
    there are any; backend/vehicle_keys.py).
    """
    config = Config()
    config.set_main_option("script_location", str(MIGRATIONS_DIR))
    with engine.begin() as connection:
        config.attributes["connection"] = connection
        config.attributes["service_key"] = service_key
        command.upgrade(config, "head")


def session_factory(engine: Engine) -> sessionmaker[Session]:
    return sessionmaker(engine, expire_on_commit=False)


def sessions(factory: sessionmaker[Session]) -> Iterator[Session]:
    with factory() as session:
        yield session
