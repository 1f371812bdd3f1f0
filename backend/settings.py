"""The service's configuration: one pydantic-settings class, read from ``WORKSITE_*`` variables.

Bad values stop the service at start with a message naming the variable, rather than failing
on the first request.
"""

from __future__ import annotations

from pathlib import Path
from typing import Literal

from pydantic import Field, SecretStr, field_validator, model_validator
from pydantic_settings import BaseSettings, SettingsConfigDict

SUPPORTED_DATABASE_SCHEMES = ("sqlite", "postgresql", "postgresql+psycopg")


class Settings(BaseSettings):
    model_config = SettingsConfigDict(env_prefix="WORKSITE_", frozen=True, extra="forbid")

    # Uploaded files, the embedded SQLite database and anything else the service keeps.
    data_dir: Path = Path("data")
    # Empty: an SQLite file in data_dir. Otherwise a SQLAlchemy URL (postgresql://user@host/db).
    database_url: str = ""
    # Local worker processes that run optimization jobs (each job is one process).
    workers: int = Field(default=2, ge=1, le=64)
    # False: this process only queues jobs, and a separate ``worksite worker`` process runs them.
    run_jobs: bool = True
    max_upload_mb: float = Field(default=50.0, gt=0.0, le=10_000.0)
    # What one upload may decode to, checked from its header before it is decoded (decisions #601-#604):
    # a 249 KB Deflate GeoTIFF inflates to 64 million cells. 16 million cells is a 2 km square at 0.5 m
    # (measured: 1.8 s and 440 MB to read a GeoTIFF of that size).
    max_upload_cells: int = Field(default=16_000_000, ge=1, le=1_000_000_000)
    # Points and faces of a TIN or mesh: a 1 km square triangulated at 1 m (measured: a binary PLY of 1
    # million points and 2 million faces takes 16 s and 870 MB; a 50 MB LandXML holds about half that).
    max_upload_points: int = Field(default=1_000_000, ge=1, le=1_000_000_000)
    max_upload_faces: int = Field(default=2_000_000, ge=1, le=1_000_000_000)
    # How often the dispatcher looks for queued jobs and checks running ones.
    job_poll_interval_s: float = Field(default=0.2, gt=0.0, le=10.0)
    # A job found running at start (the service stopped under it) is queued again this many times,
    # then failed with the reason.
    job_max_attempts: int = Field(default=2, ge=1, le=10)
    # The dashboard's build (``frontend/dist`` of this checkout, which an editable install runs from).
    dashboard_dir: Path = Path(__file__).resolve().parent.parent / "frontend" / "dist"
    # A running job's lease: its worker renews it every quarter of this; a job whose lease ran out
    # (its process is gone) is queued again. Long enough to ride out a database hiccup, short enough
    # that a crashed server's jobs restart soon (decision #401).
    job_lease_s: float = Field(default=30.0, ge=1.0, le=3600.0)
    # A plan job's safety nets (backend/jobs/job_budget.py): past either, the job fails with the reason
    # and its worker carries on. The demo plan (22 cycle solves) took 5 minutes on a fresh 2-core
    # machine; an hour is twelve times that, room for a loaded machine and for the largest plan a
    # request may ask for (200 cycle solves, most of them usually found stored) (decision #632).
    plan_job_wall_clock_s: float = Field(default=3600.0, ge=1.0, le=7 * 86_400.0)
    # What a plan job may add to its worker's resident memory, MB: the one-mound test plan added
    # 100 MB (decision #633); 4 GB leaves room for plans with tens of problem structures, and two
    # workers at their budget stay inside the 8 GB of a small server.
    plan_job_memory_mb: int = Field(default=4096, ge=1, le=1_048_576)
    # The optimizer's wall-clock safety net per IPOPT call of a plan's cycle solves, s. Iteration budgets
    # decide a solve; this only stops one the machine has slowed past all reason, and such a stop fails the
    # job as the solver's failure and is never stored (decisions #781-#782: the engine's 600 s is over
    # 10x the longest call the budgets allow here). Lower it only to test that path.
    solve_safety_wall_time_s: float = Field(default=600.0, gt=0.0, le=7 * 86_400.0)
    # Where jobs run: "local" (worker processes of this one) or "dask" (a Dask distributed cluster).
    job_engine: Literal["local", "dask"] = "local"
    # The Dask scheduler's address, with WORKSITE_JOB_ENGINE=dask (tcp://host:8786).
    dask_scheduler: str = ""
    # Back-pressure (backend/admission.py, decision #681). Requests between arrival and the start of their
    # answer; more get 503 at once. 32 keeps two cores' worth of short queries moving (a request is ~5-50 ms)
    # and leaves anyio's default 40 threads, and as many pooled connections, to spare.
    max_in_flight_requests: int = Field(default=32, ge=1, le=512)
    # A request finding no place waits in line up to this long, behind at most this many others, then gets 503.
    # 1 s keeps every answer, 503s included, well inside a client's 5 s patience; 256 waiting is about what
    # 32 places clear in that second (a short request is 5-50 ms, 2 cores).
    queue_wait_s: float = Field(default=1.0, ge=0.0, le=30.0)
    max_queued_requests: int = Field(default=256, ge=0, le=100_000)
    # Live event streams (SSE) open at once: in the service, and per API key (a dashboard opens one per job
    # page and one per vehicle on the vehicles page). Each costs a task; one loop polls for all of them.
    max_streams: int = Field(default=200, ge=1, le=10_000)
    max_streams_per_key: int = Field(default=16, ge=1, le=10_000)
    # Writes (POST/PUT/PATCH/DELETE) per API key: a burst of this many, refilled at this rate; more get 429.
    # A site manager's dashboard writes a few times a minute and a fleet system submits a shift's jobs in
    # one burst; 30 at once and 5 a second cover both and cap a runaway client at 18,000 rows an hour.
    write_burst_per_key: int = Field(default=30, ge=1, le=100_000)
    write_rate_per_key_per_s: float = Field(default=5.0, gt=0.0, le=10_000.0)
    host: str = "127.0.0.1"
    port: int = Field(default=8000, ge=1, le=65535)
    # The CAN bus ``worksite gateway`` opens (docs/can-bridge.md): a python-can interface and channel.
    can_interface: str = "virtual"
    can_channel: str = "worksite"
    can_bitrate_bit_s: int = Field(default=250_000, ge=10_000, le=1_000_000)  # J1939-11's 250 kbit/s
    can_gateway_address: int = Field(default=0x80, ge=0, le=253)
    can_setpoint_rate_hz: int = Field(default=10, ge=1, le=100)  # the vehicles' setpoint rate (issue 17)
    # Empty: no log. Otherwise a candump .log of every frame the gateway sends and receives.
    can_log_path: Path | None = None
    # The site whose CAN bus ``worksite gateway`` serves: addresses are unique per site, not across sites
    # (decision #670). Empty: every site's vehicles, as one bus, which holds only while no two sites share
    # an address; a shared address's telemetry and deliveries are then refused with the reason.
    can_site_id: int | None = Field(default=None, ge=1, le=2**31 - 1)
    # The service key that seals the vehicles' keys at rest (backend/vehicle_keys.py, issue 26): Fernet keys,
    # comma-separated, the first sealing. Empty: the data folder's vehicle-key-secret, made on first use.
    vehicle_key_secret: SecretStr = SecretStr("")
    # The gateway's J1939 NAME identity number (21 bits, J1939-81): unique among the gateways of one maker.
    can_gateway_name_identity: int = Field(default=1, ge=0, le=2**21 - 1)
    # How long an Idempotency-Key is remembered (decision #663): a day covers any client's retries,
    # as Stripe's 24 h does, and bounds the table.
    idempotency_retention_s: float = Field(default=86_400.0, ge=1.0, le=30 * 86_400.0)

    @field_validator("database_url")
    @classmethod
    def _known_scheme(cls, url: str) -> str:
        if url and url.split("://", 1)[0] not in SUPPORTED_DATABASE_SCHEMES:
            schemes = ", ".join(scheme + "://" for scheme in SUPPORTED_DATABASE_SCHEMES)
            raise ValueError(f"WORKSITE_DATABASE_URL must start with one of {schemes}")
        return url

    @model_validator(mode="after")
    def _dask_has_a_scheduler(self) -> Settings:
        if self.job_engine == "dask" and not self.dask_scheduler.startswith(("tcp://", "tls://", "inproc://")):
            raise ValueError(
                "WORKSITE_JOB_ENGINE=dask needs WORKSITE_DASK_SCHEDULER, the scheduler's address (tcp://host:8786)"
            )
        return self

    @model_validator(mode="after")
    def _data_dir_usable(self) -> Settings:
        if self.data_dir.exists() and not self.data_dir.is_dir():
            raise ValueError(f"WORKSITE_DATA_DIR {self.data_dir} exists and is not a folder")
        return self

    @property
    def sqlalchemy_url(self) -> str:
        """The database URL with the driver made explicit (psycopg 3 for PostgreSQL)."""
        if not self.database_url:
            return f"sqlite:///{(self.data_dir / 'worksite.db').resolve()}"
        if self.database_url.startswith("postgresql://"):
            return "postgresql+psycopg://" + self.database_url.removeprefix("postgresql://")
        return self.database_url

    @property
    def upload_dir(self) -> Path:
        return self.data_dir / "uploads"

    @property
    def max_upload_bytes(self) -> int:
        return int(self.max_upload_mb * 1024 * 1024)
