"""Vehicle keys at rest are sealed under the service key (issue 26): ``key_hex`` becomes ``key_sealed``.

Each clear hex key is sealed with Fernet under the service key (backend/vehicle_keys.py) that the
caller of the migration hands over (``config.attributes["service_key"]``, a function, called only if
there are keys to seal: on the default set-up that makes the data folder's ``vehicle-key-secret``).

Revision ID: 0010
Revises: 0009
"""

from __future__ import annotations

from typing import Any

import sqlalchemy as sa
from alembic import context, op

revision = "0010"
down_revision = "0009"
branch_labels = None
depends_on = None


def _service_key() -> Any:
    source = context.config.attributes.get("service_key")
    if source is None:
        raise RuntimeError(
            "migration 0010 seals the vehicles' keys under the service key, and was given none: run it through "
            "worksite (serve, worker, gateway), which passes WORKSITE_VEHICLE_KEY_SECRET or the data folder's key"
        )
    return source()


def _sqlite() -> bool:
    return bool(op.get_bind().dialect.name == "sqlite")


def upgrade() -> None:
    bind = op.get_bind()
    # Plain ALTER TABLE, never batch mode's copy-and-drop: on SQLite (foreign keys on) dropping the old vehicles
    # table would delete every delivery through their ON DELETE CASCADE.
    op.add_column("vehicles", sa.Column("key_sealed", sa.Text, nullable=True))
    rows = bind.execute(sa.text("SELECT id, key_hex FROM vehicles")).all()
    if rows:
        keys = _service_key()
        for vehicle_id, key_hex in rows:
            try:
                key = bytes.fromhex(key_hex)
            except ValueError:
                raise RuntimeError(
                    f"vehicle {vehicle_id}'s stored key is not hexadecimal; it cannot be sealed"
                ) from None
            bind.execute(
                sa.text("UPDATE vehicles SET key_sealed = :k WHERE id = :i"),
                {"k": keys.encrypt(key).decode(), "i": vehicle_id},
            )
    if not _sqlite():  # SQLite cannot add NOT NULL in place; the ORM and the route always fill the column
        op.alter_column("vehicles", "key_sealed", existing_type=sa.Text, nullable=False)
    op.drop_column("vehicles", "key_hex")  # SQLite 3.35+ drops a column in place


def downgrade() -> None:
    bind = op.get_bind()
    op.add_column("vehicles", sa.Column("key_hex", sa.String(128), nullable=True))
    rows = bind.execute(sa.text("SELECT id, key_sealed FROM vehicles")).all()
    if rows:
        keys = _service_key()
        for vehicle_id, sealed in rows:
            bind.execute(
                sa.text("UPDATE vehicles SET key_hex = :k WHERE id = :i"),
                {"k": keys.decrypt(sealed.encode()).hex(), "i": vehicle_id},
            )
    if not _sqlite():
        op.alter_column("vehicles", "key_hex", existing_type=sa.String(128), nullable=False)
    op.drop_column("vehicles", "key_sealed")
