"""A delivery's site origin (issue 24): the point its plan's CAN poses are metres from, stated in its manifest.

Rows made before it sent site coordinates as they were, which is the origin (0, 0).

Revision ID: 0008
Revises: 0007
"""

from __future__ import annotations

import sqlalchemy as sa
from alembic import op

revision = "0008"
down_revision = "0007"
branch_labels = None
depends_on = None


def upgrade() -> None:
    with op.batch_alter_table("deliveries") as batch:
        batch.add_column(sa.Column("origin_x_m", sa.Integer, nullable=False, server_default="0"))
        batch.add_column(sa.Column("origin_y_m", sa.Integer, nullable=False, server_default="0"))


def downgrade() -> None:
    with op.batch_alter_table("deliveries") as batch:
        batch.drop_column("origin_y_m")
        batch.drop_column("origin_x_m")
