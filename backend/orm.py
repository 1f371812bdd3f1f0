"""SQLAlchemy 2 ORM models: what the service keeps. The schema is created by Alembic migrations."""

from __future__ import annotations

from datetime import UTC, datetime
from typing import Any

from sqlalchemy import (
    JSON,
    DateTime,
    Float,
    ForeignKey,
    Integer,
    LargeBinary,
    String,
    Text,
    TypeDecorator,
    UniqueConstraint,
)
from sqlalchemy.orm import DeclarativeBase, Mapped, mapped_column, relationship


def utc_now() -> datetime:
    return datetime.now(UTC)


class UtcDateTime(TypeDecorator[datetime]):
    """Timestamps are UTC and come back timezone-aware from every database (SQLite forgets the zone)."""

    impl = DateTime(timezone=True)
    cache_ok = True

    def process_result_value(self, value: datetime | None, dialect: Any) -> datetime | None:
        if value is not None and value.tzinfo is None:
            return value.replace(tzinfo=UTC)
        return value


class Base(DeclarativeBase):
    type_annotation_map = {dict[str, Any]: JSON, datetime: UtcDateTime()}


class ApiKey(Base):
    __tablename__ = "api_keys"

    id: Mapped[int] = mapped_column(primary_key=True)
    # The key's first characters, shown in listings so a key can be recognized without being stored.
    prefix: Mapped[str] = mapped_column(String(16), index=True)
    # SHA-256 of the whole key: keys are 256-bit random tokens, so a fast hash cannot be brute-forced.
    key_sha256: Mapped[str] = mapped_column(String(64), unique=True)
    role: Mapped[str] = mapped_column(String(16))
    label: Mapped[str] = mapped_column(String(200), default="")
    created_at: Mapped[datetime] = mapped_column(default=utc_now)
    site_grants: Mapped[list[SiteGrant]] = relationship(back_populates="key", cascade="all, delete-orphan")


class Site(Base):
    __tablename__ = "sites"

    id: Mapped[int] = mapped_column(primary_key=True)
    name: Mapped[str] = mapped_column(String(200))
    origin_x_m: Mapped[float] = mapped_column(Float, default=0.0)
    origin_y_m: Mapped[float] = mapped_column(Float, default=0.0)
    origin_elevation_m: Mapped[float] = mapped_column(Float, default=0.0)
    notes: Mapped[str] = mapped_column(Text, default="")
    # api_schemas.site_resource.SiteCrsSpec as JSON; None: an unreferenced local grid (migration 0002).
    crs: Mapped[dict[str, Any] | None] = mapped_column(JSON, default=None)
    owner_key_id: Mapped[int | None] = mapped_column(ForeignKey("api_keys.id", ondelete="SET NULL"))
    created_at: Mapped[datetime] = mapped_column(default=utc_now)


class SiteGrant(Base):
    """A key's access to a site it does not own (fleet keys, and site managers given a site)."""

    __tablename__ = "site_grants"

    key_id: Mapped[int] = mapped_column(ForeignKey("api_keys.id", ondelete="CASCADE"), primary_key=True)
    site_id: Mapped[int] = mapped_column(ForeignKey("sites.id", ondelete="CASCADE"), primary_key=True)
    key: Mapped[ApiKey] = relationship(back_populates="site_grants")


class SiteFile(Base):
    """An uploaded terrain or material map: the file as received, and what parsing found in it."""

    __tablename__ = "site_files"

    id: Mapped[int] = mapped_column(primary_key=True)
    site_id: Mapped[int] = mapped_column(ForeignKey("sites.id", ondelete="CASCADE"), index=True)
    kind: Mapped[str] = mapped_column(String(16))  # "terrain", "materials" or "design"
    filename: Mapped[str] = mapped_column(String(255))
    stored_name: Mapped[str] = mapped_column(String(255))  # under the data folder's uploads/
    size_bytes: Mapped[int] = mapped_column(Integer)
    sha256: Mapped[str] = mapped_column(String(64))
    summary: Mapped[dict[str, Any]] = mapped_column(JSON)
    created_at: Mapped[datetime] = mapped_column(default=utc_now)


class Scenario(Base):
    __tablename__ = "scenarios"

    id: Mapped[int] = mapped_column(primary_key=True)
    site_id: Mapped[int] = mapped_column(ForeignKey("sites.id", ondelete="CASCADE"), index=True)
    name: Mapped[str] = mapped_column(String(200))
    kind: Mapped[str] = mapped_column(String(32))
    document: Mapped[dict[str, Any]] = mapped_column(JSON)
    created_at: Mapped[datetime] = mapped_column(default=utc_now)


class Plan(Base):
    """A shift plan asked of a site: the request, and the plan document once its job has made it."""

    __tablename__ = "plans"

    id: Mapped[int] = mapped_column(primary_key=True)
    site_id: Mapped[int] = mapped_column(ForeignKey("sites.id", ondelete="CASCADE"), index=True)
    name: Mapped[str] = mapped_column(String(200))
    request: Mapped[dict[str, Any]] = mapped_column(JSON)
    # Which terrain, design and material uploads the plan was made from (their ids at submission).
    terrain_file_id: Mapped[int] = mapped_column(ForeignKey("site_files.id", ondelete="CASCADE"))
    design_file_id: Mapped[int] = mapped_column(ForeignKey("site_files.id", ondelete="CASCADE"))
    material_file_id: Mapped[int | None] = mapped_column(ForeignKey("site_files.id", ondelete="SET NULL"))
    # Loaded only when read (hundreds of kilobytes): listings should not pay for it.
    document: Mapped[dict[str, Any] | None] = mapped_column(JSON, default=None, deferred=True)
    created_at: Mapped[datetime] = mapped_column(default=utc_now)


class CycleCostRow(Base):
    """A solved candidate cycle, by the hash of its inputs (worksite_engine.scheduling.cycle_costs.cycle_key)."""

    __tablename__ = "cycle_costs"

    key: Mapped[str] = mapped_column(String(64), primary_key=True)
    status: Mapped[str] = mapped_column(String(16))
    document: Mapped[dict[str, Any]] = mapped_column(JSON)  # CycleCost.as_dict(), the solution included
    created_at: Mapped[datetime] = mapped_column(default=utc_now)


class Job(Base):
    __tablename__ = "jobs"

    id: Mapped[int] = mapped_column(primary_key=True)
    site_id: Mapped[int] = mapped_column(ForeignKey("sites.id", ondelete="CASCADE"), index=True)
    # A job optimizes one scenario, or makes one plan.
    scenario_id: Mapped[int | None] = mapped_column(ForeignKey("scenarios.id", ondelete="CASCADE"), index=True)
    plan_id: Mapped[int | None] = mapped_column(ForeignKey("plans.id", ondelete="CASCADE"), index=True, default=None)
    status: Mapped[str] = mapped_column(String(16), index=True, default="queued")
    progress: Mapped[float] = mapped_column(Float, default=0.0)
    message: Mapped[str] = mapped_column(Text, default="waiting for a worker")
    # Claims so far; the current one's number is the fencing token every write of the job must hold.
    attempts: Mapped[int] = mapped_column(Integer, default=0)
    # Who holds the running job's lease, and until when (migration 0004); None on a job not running.
    lease_owner: Mapped[str | None] = mapped_column(String(200), default=None)
    lease_expires_at: Mapped[datetime | None] = mapped_column(default=None)
    cancel_requested: Mapped[int] = mapped_column(Integer, default=0)
    created_at: Mapped[datetime] = mapped_column(default=utc_now)
    started_at: Mapped[datetime | None] = mapped_column(default=None)
    finished_at: Mapped[datetime | None] = mapped_column(default=None)


class Result(Base):
    """A finished job's solution. The trajectory is kept pre-serialized, as served."""

    __tablename__ = "results"

    id: Mapped[int] = mapped_column(primary_key=True)
    job_id: Mapped[int] = mapped_column(ForeignKey("jobs.id", ondelete="CASCADE"), unique=True)
    status: Mapped[str] = mapped_column(String(16))
    summary: Mapped[dict[str, Any]] = mapped_column(JSON)  # the solution without its trajectory
    # Loaded only when read (megabytes each): a summary or the other encoding should not pay for them.
    trajectory_json: Mapped[bytes | None] = mapped_column(LargeBinary, default=None, deferred=True)
    trajectory_json_gzip: Mapped[bytes | None] = mapped_column(LargeBinary, default=None, deferred=True)
    point_count: Mapped[int] = mapped_column(Integer, default=0)
    # The attempt (fencing token) that wrote it.
    attempt: Mapped[int | None] = mapped_column(Integer, default=None)
    created_at: Mapped[datetime] = mapped_column(default=utc_now)


class JobAttempt(Base):
    """One claim of a job: who claimed it, which process solved it, and how the attempt ended."""

    __tablename__ = "job_attempts"
    __table_args__ = (UniqueConstraint("job_id", "attempt", name="uq_job_attempts_job_attempt"),)

    id: Mapped[int] = mapped_column(primary_key=True)
    job_id: Mapped[int] = mapped_column(ForeignKey("jobs.id", ondelete="CASCADE"), index=True)
    attempt: Mapped[int] = mapped_column(Integer)
    claimed_by: Mapped[str] = mapped_column(String(200))
    claimed_at: Mapped[datetime] = mapped_column(default=utc_now)
    # Set once, by the process that starts solving; a second process finding it set does not run.
    solver_host: Mapped[str | None] = mapped_column(String(200), default=None)
    solver_pid: Mapped[int | None] = mapped_column(Integer, default=None)
    started_at: Mapped[datetime | None] = mapped_column(default=None)
    ended_at: Mapped[datetime | None] = mapped_column(default=None)
    outcome: Mapped[str | None] = mapped_column(Text, default=None)
