"""Job leases (issue 18): who holds a running job, until when, and one row per attempt.

``jobs.attempts`` already counts claims; it becomes the fencing token. A running job gains
``lease_owner`` and ``lease_expires_at``; ``job_attempts`` records, per attempt, which process
solved it and how that attempt ended; ``results.attempt`` says which attempt wrote the result.
Rows left ``running`` by an older version have no expiry, which reads as expired.

Revision ID: 0004
Revises: 0003
"""

from __future__ import annotations

import sqlalchemy as sa
from alembic import op

revision = "0004"
down_revision = "0003"
branch_labels = None
depends_on = None

WHEN = sa.DateTime(timezone=True)


def upgrade() -> None:
    with op.batch_alter_table("jobs") as batch:
        batch.add_column(sa.Column("lease_owner", sa.String(200), nullable=True))
        batch.add_column(sa.Column("lease_expires_at", WHEN, nullable=True))
    with op.batch_alter_table("results") as batch:
        batch.add_column(sa.Column("attempt", sa.Integer, nullable=True))
    op.create_table(
        "job_attempts",
        sa.Column("id", sa.Integer, primary_key=True),
        sa.Column("job_id", sa.Integer, sa.ForeignKey("jobs.id", ondelete="CASCADE"), nullable=False, index=True),
        sa.Column("attempt", sa.Integer, nullable=False),
        sa.Column("claimed_by", sa.String(200), nullable=False),
        sa.Column("claimed_at", WHEN, nullable=False),
        sa.Column("solver_host", sa.String(200), nullable=True),
        sa.Column("solver_pid", sa.Integer, nullable=True),
        sa.Column("started_at", WHEN, nullable=True),
        sa.Column("ended_at", WHEN, nullable=True),
        sa.Column("outcome", sa.Text, nullable=True),
        sa.UniqueConstraint("job_id", "attempt", name="uq_job_attempts_job_attempt"),
    )


def downgrade() -> None:
    op.drop_table("job_attempts")
    with op.batch_alter_table("results") as batch:
        batch.drop_column("attempt")
    with op.batch_alter_table("jobs") as batch:
        batch.drop_column("lease_expires_at")
        batch.drop_column("lease_owner")
