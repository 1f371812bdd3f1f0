"""A real ``worksite serve`` process for tests that kill it, and a watch on which processes solve.

The server's output goes to a log file, not a pipe, so a test that stops reading cannot block it.
"""

from __future__ import annotations

import os
import socket
import subprocess
import sys
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

from sqlalchemy import create_engine, select
from sqlalchemy.exc import OperationalError, ProgrammingError
from sqlalchemy.pool import NullPool

from backend.orm import JobAttempt

REPO = Path(__file__).resolve().parents[2]


def free_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return int(probe.getsockname()[1])


@dataclass
class ServerProcess:
    process: subprocess.Popen[bytes]
    log_path: Path
    key: str


def start_server(data_dir: Path, database_url: str, port: int, log_path: Path, **env_overrides: str) -> ServerProcess:
    """Start ``worksite serve`` and wait until it answers; its admin key, if it printed one, comes back."""
    env = {
        **os.environ,
        "WORKSITE_DATA_DIR": str(data_dir),
        "WORKSITE_DATABASE_URL": database_url,
        "WORKSITE_WORKERS": "1",
        **env_overrides,
    }
    offset = log_path.stat().st_size if log_path.exists() else 0
    with log_path.open("ab") as log:
        process = subprocess.Popen(
            [sys.executable, "-m", "backend.cli", "serve", "--port", str(port)],
            env=env,
            stdout=log,
            stderr=subprocess.STDOUT,
            cwd=REPO,
        )
    deadline = time.monotonic() + 90
    while time.monotonic() < deadline:
        text = log_path.read_bytes()[offset:].decode(errors="replace")
        if "Application startup complete" in text:
            keys = [line.rsplit(" ", 1)[-1].strip() for line in text.splitlines() if "admin API key" in line]
            return ServerProcess(process, log_path, keys[-1] if keys else "")
        if process.poll() is not None:
            break
        time.sleep(0.1)
    process.kill()
    raise AssertionError(f"the service did not start:\n{log_path.read_text(errors='replace')[-3000:]}")


def process_alive(pid: int) -> bool:
    """True while ``pid`` runs (a zombie, dead but not yet reaped, is not running)."""
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except (FileNotFoundError, ProcessLookupError, IndexError):
        return False
    return state not in ("Z", "X")


def wait_until_dead(pid: int, timeout_s: float) -> bool:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if not process_alive(pid):
            return True
        time.sleep(0.05)
    return False


@dataclass
class SolverWatch:
    """Samples ``job_attempts`` every ``interval_s``: a job must never have two live solving processes.

    An attempt is solving from the moment its process records its pid until the attempt has ended
    (its row says so) or the process is gone.
    """

    database_url: str
    interval_s: float = 0.05
    overlaps: list[tuple[int, list[int]]] = field(default_factory=list)
    samples: int = 0
    _stop: threading.Event = field(default_factory=threading.Event)
    _thread: threading.Thread | None = None

    def __enter__(self) -> SolverWatch:
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()
        return self

    def __exit__(self, *_exc: object) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=10)

    def _run(self) -> None:
        engine = create_engine(self.database_url, poolclass=NullPool)
        try:
            while not self._stop.wait(self.interval_s):
                try:
                    with engine.connect() as connection:
                        rows = connection.execute(
                            select(JobAttempt.job_id, JobAttempt.solver_pid).where(
                                JobAttempt.solver_pid.is_not(None), JobAttempt.ended_at.is_(None)
                            )
                        ).all()
                except (OperationalError, ProgrammingError):  # the first server has not migrated the database yet
                    continue
                live: dict[int, list[int]] = {}
                for job_id, pid in rows:
                    if pid is not None and process_alive(pid):
                        live.setdefault(job_id, []).append(pid)
                self.overlaps.extend((job_id, pids) for job_id, pids in live.items() if len(pids) > 1)
                self.samples += 1
        finally:
            engine.dispose()
