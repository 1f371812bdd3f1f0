"""The ORM row of idempotent submission (issue 23): which job an ``Idempotency-Key`` of an API key made.

In a file of its own beside :mod:`backend.orm` (same ``Base``), as :mod:`backend.vehicle_orm` is.
"""

from __future__ import annotations

from datetime import datetime

from sqlalchemy import ForeignKey, String, UniqueConstraint
from sqlalchemy.orm import Mapped, mapped_column

from backend.orm import Base, utc_now

# The draft bounds no length; 255 holds a UUID, a ULID or a client's own composite key with room to
# spare, and bounds what one request can make the service keep (decision #662).
MAX_IDEMPOTENCY_KEY_CHARS = 255


class IdempotencyRecord(Base):
    """One ``Idempotency-Key`` of one API key, the request it came with (as a hash), and the job it made."""

    __tablename__ = "idempotency_keys"
    # The constraint, not a look-up, is what makes two racing requests with one key make one job (#666).
    __table_args__ = (UniqueConstraint("api_key_id", "idempotency_key", name="uq_idempotency_keys_api_key_key"),)

    id: Mapped[int] = mapped_column(primary_key=True)
    api_key_id: Mapped[int] = mapped_column(ForeignKey("api_keys.id", ondelete="CASCADE"))
    idempotency_key: Mapped[str] = mapped_column(String(MAX_IDEMPOTENCY_KEY_CHARS))
    # SHA-256 of the operation and the request's parsed body (backend.idempotency.request_fingerprint).
    request_sha256: Mapped[str] = mapped_column(String(64))
    job_id: Mapped[int] = mapped_column(ForeignKey("jobs.id", ondelete="CASCADE"), index=True)
    created_at: Mapped[datetime] = mapped_column(default=utc_now, index=True)
