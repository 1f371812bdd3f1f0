"""A site's coordinate reference system (issue 15): ``sites.crs``, JSON, null for an unreferenced local grid.

Existing sites (the demo among them) get null, so they keep working as before: their uploads in
site coordinates are read as they are, and a file that declares a geodetic CRS is refused with a
sentence until the site is given a CRS.

Revision ID: 0002
Revises: 0001
"""

from __future__ import annotations

import sqlalchemy as sa
from alembic import op

revision = "0002"
down_revision = "0001"
branch_labels = None
depends_on = None


def upgrade() -> None:
    with op.batch_alter_table("sites") as batch:
        batch.add_column(sa.Column("crs", sa.JSON, nullable=True))


def downgrade() -> None:
    with op.batch_alter_table("sites") as batch:
        batch.drop_column("crs")
