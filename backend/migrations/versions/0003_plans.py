"""Shift plans (issue 15): ``plans``, ``cycle_costs``, and jobs that make a plan instead of one scenario.

A job now has either a scenario or a plan; existing jobs keep their scenario.

Revision ID: 0003
Revises: 0002
"""

from __future__ import annotations

import sqlalchemy as sa
from alembic import op

revision = "0003"
down_revision = "0002"
branch_labels = None
depends_on = None

WHEN = sa.DateTime(timezone=True)


def upgrade() -> None:
    op.create_table(
        "plans",
        sa.Column("id", sa.Integer, primary_key=True),
        sa.Column("site_id", sa.Integer, sa.ForeignKey("sites.id", ondelete="CASCADE"), nullable=False, index=True),
        sa.Column("name", sa.String(200), nullable=False),
        sa.Column("request", sa.JSON, nullable=False),
        sa.Column("terrain_file_id", sa.Integer, sa.ForeignKey("site_files.id", ondelete="CASCADE"), nullable=False),
        sa.Column("design_file_id", sa.Integer, sa.ForeignKey("site_files.id", ondelete="CASCADE"), nullable=False),
        sa.Column("material_file_id", sa.Integer, sa.ForeignKey("site_files.id", ondelete="SET NULL"), nullable=True),
        sa.Column("document", sa.JSON, nullable=True),
        sa.Column("created_at", WHEN, nullable=False),
    )
    op.create_table(
        "cycle_costs",
        sa.Column("key", sa.String(64), primary_key=True),
        sa.Column("status", sa.String(16), nullable=False),
        sa.Column("document", sa.JSON, nullable=False),
        sa.Column("created_at", WHEN, nullable=False),
    )
    with op.batch_alter_table("jobs") as batch:
        batch.alter_column("scenario_id", existing_type=sa.Integer, nullable=True)
        batch.add_column(sa.Column("plan_id", sa.Integer, nullable=True))
        batch.create_foreign_key("fk_jobs_plan_id", "plans", ["plan_id"], ["id"], ondelete="CASCADE")
        batch.create_index("ix_jobs_plan_id", ["plan_id"])


def downgrade() -> None:
    with op.batch_alter_table("jobs") as batch:
        batch.drop_index("ix_jobs_plan_id")
        batch.drop_constraint("fk_jobs_plan_id", type_="foreignkey")
        batch.drop_column("plan_id")
        batch.alter_column("scenario_id", existing_type=sa.Integer, nullable=False)
    op.drop_table("cycle_costs")
    op.drop_table("plans")
