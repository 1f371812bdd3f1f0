"""Idempotent submission: ``POST /jobs`` and ``POST /sites/{id}/plans`` with an ``Idempotency-Key`` header.

After IETF draft-ietf-httpapi-idempotency-key-header: a client names a request with a key of its
choosing, and a retry with the same key (from the same API key) answers with the job the first one
made, never a second job. The same key with another request is a 422. Keys are kept
``WORKSITE_IDEMPOTENCY_RETENTION_S`` (a day); an expired key names a new request.

The job and its key are written in one transaction under a unique constraint on (API key, key), so
of two requests racing with one key exactly one commits; the other's insert is refused by the
database, and it answers with the winner's job.
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Callable
from dataclasses import dataclass
from datetime import timedelta
from typing import Annotated, Any

from fastapi import Depends, Request
from pydantic import BaseModel
from sqlalchemy import delete, select
from sqlalchemy.exc import IntegrityError
from sqlalchemy.orm import Session

from api_schemas.http_errors import ErrorPublic
from backend.auth import Caller
from backend.errors import WRITE_ERRORS, ServiceError
from backend.idempotency_orm import MAX_IDEMPOTENCY_KEY_CHARS, IdempotencyRecord
from backend.orm import Job, utc_now

HEADER = "Idempotency-Key"
# Set on an answer that replays an earlier request's job (Stripe's name for it; the draft names none).
REPLAYED_HEADER = "Idempotent-Replayed"
# Printable ASCII, space to tilde, what an HTTP field value carries without encoding, neither starting nor
# ending with a space, which HTTP servers strip from field values (decision #662). Lengths are checked apart.
KEY_PATTERN = "^[!-~]([ -~]*[!-~])?$"
KEY_RULE = f"1 to {MAX_IDEMPOTENCY_KEY_CHARS} printable ASCII characters (a UUID, for example)"


def idempotency_key(request: Request) -> str | None:
    """The request's ``Idempotency-Key``, or None without one; a malformed one is a 400 with a sentence."""
    values = request.headers.getlist(HEADER)
    if not values:
        return None
    if len(values) > 1:
        raise ServiceError(400, f"send one {HEADER} header, not {len(values)}; nothing was stored", HEADER)
    value = values[0]
    if not value:
        raise ServiceError(400, f"the {HEADER} header is empty: send {KEY_RULE}, or leave it out", HEADER)
    if len(value) > MAX_IDEMPOTENCY_KEY_CHARS:
        raise ServiceError(
            400, f"the {HEADER} header is {len(value)} characters long; send {KEY_RULE}; nothing was stored", HEADER
        )
    if not all(" " <= character <= "~" for character in value):
        raise ServiceError(
            400, f"the {HEADER} header holds characters other than printable ASCII: send {KEY_RULE}", HEADER
        )
    if value != value.strip(" "):
        raise ServiceError(400, f"the {HEADER} header starts or ends with a space: send {KEY_RULE}", HEADER)
    return value


IdempotencyKeyDep = Annotated[str | None, Depends(idempotency_key)]


def request_fingerprint(operation: str, body: BaseModel) -> str:
    """SHA-256 of the operation and the parsed body: key order, spacing and spelt-out defaults do not count."""
    text = json.dumps(
        {"operation": operation, "body": body.model_dump(mode="json")}, sort_keys=True, separators=(",", ":")
    )
    return hashlib.sha256(text.encode()).hexdigest()


@dataclass(frozen=True)
class Submission:
    """One submission's idempotency: who sent it, under which key (None: no key), and what it asked."""

    api_key_id: int
    key: str | None
    operation: str
    fingerprint: str
    retention_s: float

    def earlier_job(self, session: Session) -> Job | None:
        """The job an earlier request with this key made, None if there is none (or it expired).

        The same key with another request is a 422, as the draft says.
        """
        if self.key is None:
            return None
        record = session.scalar(
            select(IdempotencyRecord).where(
                IdempotencyRecord.api_key_id == self.api_key_id, IdempotencyRecord.idempotency_key == self.key
            )
        )
        if record is None or record.created_at < utc_now() - timedelta(seconds=self.retention_s):
            return None
        if record.request_sha256 != self.fingerprint:
            raise ServiceError(
                422,
                f"the {HEADER} {self.key!r} was used with another request (job {record.job_id}), not this "
                f"{self.operation} with this body; send a new key for a new request, or the first request "
                "again to get its job",
                HEADER,
            )
        return session.get(Job, record.job_id)

    def submit(self, session: Session, make: Callable[[], Job]) -> tuple[Job, bool]:
        """(the job to answer with, whether it replays an earlier request's).

        ``make`` checks the request and adds its rows to the session (not committed); it is not called
        when an earlier request with this key made the job already.
        """
        earlier = self.earlier_job(session)
        if earlier is not None:
            return earlier, True
        return self.commit(session, make())

    def commit(self, session: Session, job: Job) -> tuple[Job, bool]:
        """Commit ``job`` (added to the session) with its key; (the job to answer with, whether it is a replay).

        If a racing request with the same key committed first, the database refuses this one's key:
        this job is rolled back, and the winner's job is answered with.
        """
        if self.key is None:
            session.commit()
            return job, False
        session.flush()  # the job's id
        # Expired keys go (this one's included, or its insert would be refused); the created_at index finds them.
        cutoff = utc_now() - timedelta(seconds=self.retention_s)
        session.execute(delete(IdempotencyRecord).where(IdempotencyRecord.created_at < cutoff))
        session.add(
            IdempotencyRecord(
                api_key_id=self.api_key_id, idempotency_key=self.key, request_sha256=self.fingerprint, job_id=job.id
            )
        )
        try:
            session.commit()
        except IntegrityError:
            session.rollback()
            winner = self.earlier_job(session)
            if winner is None:  # the refusal was not this key's: a real error
                raise
            return winner, True
        return job, False


def submission(caller: Caller, key: str | None, operation: str, body: BaseModel, retention_s: float) -> Submission:
    return Submission(caller.key_id, key, operation, request_fingerprint(operation, body), retention_s)


# The header on both operations' OpenAPI (route ``openapi_extra``), and what their answers carry.
OPENAPI_EXTRA: dict[str, Any] = {
    "parameters": [
        {
            "name": HEADER,
            "in": "header",
            "required": False,
            "description": (
                "A key of the client's choosing for this request (draft-ietf-httpapi-idempotency-key-header). "
                "A retry with the same key from the same API key answers with the first request's job "
                f"(the same id, status and Location, and `{REPLAYED_HEADER}: true`), never a second job. "
                "The same key with another request is a 422. Keys are remembered for WORKSITE_IDEMPOTENCY_RETENTION_S "
                "(default 24 hours) and compared character for character, quotes included."
            ),
            "schema": {
                "type": "string",
                "minLength": 1,
                "maxLength": MAX_IDEMPOTENCY_KEY_CHARS,
                "pattern": KEY_PATTERN,
            },
        }
    ]
}
ACCEPTED_HEADERS: dict[str, Any] = {
    "Location": {"description": "the job's (or plan's) URL", "schema": {"type": "string"}},
    REPLAYED_HEADER: {
        "description": "`true` when the answer replays an earlier request with the same Idempotency-Key",
        "schema": {"type": "string", "enum": ["true"]},
    },
}
SUBMISSION_ERRORS: dict[int | str, dict[str, Any]] = {
    **WRITE_ERRORS,
    400: {
        "model": ErrorPublic,
        "description": "the body cannot be parsed, or the Idempotency-Key header is malformed",
    },
    422: {
        "model": ErrorPublic,
        "description": "the request is not valid, or its Idempotency-Key was used with another request",
    },
}
