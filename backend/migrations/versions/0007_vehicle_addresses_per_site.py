"""CAN addresses per site (issue 23): a vehicle's address is unique on its site's bus, not across sites.

Migration 0005 made ``vehicles.can_address`` unique on its own, through an unnamed constraint:
PostgreSQL named it ``vehicles_can_address_key``, SQLite keeps it nameless in the table's SQL. It is
found by its column, dropped (SQLite: by recreating the table, with the names a naming convention
gives the nameless ones), and replaced by ``uq_vehicles_site_address`` on (site_id, can_address).

Revision ID: 0007
Revises: 0006
"""

from __future__ import annotations

import sqlalchemy as sa
from alembic import op

revision = "0007"
down_revision = "0006"
branch_labels = None
depends_on = None

SITE_ADDRESS = "uq_vehicles_site_address"
# The name batch mode gives 0005's nameless unique constraint on SQLite.
NAMING = {"uq": "uq_%(table_name)s_%(column_0_name)s"}


def _address_constraint() -> str | None:
    for constraint in sa.inspect(op.get_bind()).get_unique_constraints("vehicles"):
        if constraint["column_names"] == ["can_address"]:
            return constraint["name"] or "uq_vehicles_can_address"
    return None


def upgrade() -> None:
    old = _address_constraint()
    with op.batch_alter_table("vehicles", naming_convention=NAMING) as batch:
        if old is not None:
            batch.drop_constraint(old, type_="unique")
        batch.create_unique_constraint(SITE_ADDRESS, ["site_id", "can_address"])


def downgrade() -> None:
    # Fails (the database refuses) while two sites' vehicles share an address: give one another first.
    with op.batch_alter_table("vehicles", naming_convention=NAMING) as batch:
        batch.drop_constraint(SITE_ADDRESS, type_="unique")
        batch.create_unique_constraint("vehicles_can_address_key", ["can_address"])
