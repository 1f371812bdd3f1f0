"""A plan job's wall-clock and memory budgets, enforced cooperatively inside the worker that runs it.

The engine reports progress between steps (each candidate solve, each IPOPT iteration of an
in-process solve, each allocation pass, the simulation), and a report answered with "stop" makes
it stop there, as a cancellation does. :class:`JobBudget` is asked at every report: past its
deadline, or once the worker has grown by more than its memory budget since the job started, it
answers with the sentence why, the progress writer answers "stop", and the job fails with that
sentence. The worker process carries on and takes the next job (decisions #631-#635).

Memory is the worker's resident set (``/proc/self/statm``), sampled by a thread every
``MEMORY_SAMPLE_INTERVAL_S``, measured from where it stood when the job began: a warm worker keeps
its built problems between jobs, and one job's budget is what that job adds. An address-space
limit (``RLIMIT_AS``) was tried and refused: the engine's libraries allocate thread-local data
lazily, and glibc aborts the whole process when that allocation fails ("cannot allocate memory for
thread-local data: ABORT"), which took the worker down with its job.

A budget's failure says this run went over it, not that the request is wrong: the same request
may finish on a less loaded machine or with a larger budget, and nothing of the stopped run is
kept (no plan, and no cycle cost of a solve it cut short).
"""

from __future__ import annotations

import ctypes
import ctypes.util
import os
import resource
import sys
import threading
import time
from dataclasses import dataclass
from pathlib import Path
from types import TracebackType

from backend.settings import Settings
from worksite_engine.optimal_control.problem import SAFETY_WALL_TIME_S

MIB = 1024 * 1024
# How often the memory watch reads the resident set: reading /proc/self/statm costs microseconds,
# and the engine's allocations between two samples are then at most a fraction of a second's.
MEMORY_SAMPLE_INTERVAL_S = 0.1
STATM = Path("/proc/self/statm")


@dataclass(frozen=True)
class PlanBudget:
    """The settings' budgets for one plan job; ``memory_mb`` None: not watched in this process.
    ``solve_safety_s`` is the optimizer's wall-clock safety net per IPOPT call, handed to the engine."""

    wall_clock_s: float
    memory_mb: int | None
    solve_safety_s: float = SAFETY_WALL_TIME_S

    @classmethod
    def from_settings(cls, settings: Settings, watch_memory: bool = True) -> PlanBudget:
        memory_mb = settings.plan_job_memory_mb if watch_memory else None
        return cls(settings.plan_job_wall_clock_s, memory_mb, settings.solve_safety_wall_time_s)


def resident_bytes() -> int:
    """This process's resident set now (Linux), or its peak where /proc is missing."""
    try:
        return int(STATM.read_text().split()[1]) * os.sysconf("SC_PAGE_SIZE")
    except (OSError, ValueError, IndexError):
        peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
        return peak if sys.platform == "darwin" else peak * 1024  # bytes on macOS, KiB elsewhere


def release_freed_memory() -> None:
    """Hand the C heap's free pages back to the system (glibc's malloc_trim), so the next job starts lean."""
    name = ctypes.util.find_library("c")
    if name is None:
        return
    try:
        trim = ctypes.CDLL(name).malloc_trim
    except (OSError, AttributeError):  # not glibc
        return
    trim(0)


class JobBudget:
    """``with JobBudget(budget):`` watches one job; :meth:`exceeded` says why it must stop, or None."""

    def __init__(self, budget: PlanBudget) -> None:
        self.budget = budget
        self._started = time.monotonic()
        self._baseline = resident_bytes()
        self._peak = self._baseline
        self._reason: str | None = None
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    def __enter__(self) -> JobBudget:
        self._started = time.monotonic()
        self._baseline = self._peak = resident_bytes()
        if self.budget.memory_mb is not None:
            self._thread = threading.Thread(target=self._watch, name="plan-job-memory-watch", daemon=True)
            self._thread.start()
        return self

    def __exit__(
        self, _type: type[BaseException] | None, _value: BaseException | None, _traceback: TracebackType | None
    ) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=5.0)
        release_freed_memory()

    @property
    def grown_mb(self) -> float:
        """How much the worker grew at most since the job began, MB."""
        return (self._peak - self._baseline) / MIB

    def _watch(self) -> None:
        assert self.budget.memory_mb is not None
        limit = self._baseline + self.budget.memory_mb * MIB
        while not self._stop.wait(MEMORY_SAMPLE_INTERVAL_S):
            now = resident_bytes()
            self._peak = max(self._peak, now)
            if now > limit and self._reason is None:
                self._reason = (
                    f"the plan job went over its memory budget of {self.budget.memory_mb} MB "
                    f"(WORKSITE_PLAN_JOB_MEMORY_MB): its worker had grown by {(now - self._baseline) / MIB:.0f} MB, "
                    "so this run was stopped; the worker carries on. Make the plan smaller (fewer faces, dump "
                    "points or advance points, longer blocks), or raise the budget"
                )
                return

    def exceeded(self) -> str | None:
        """The sentence saying which budget this job went over, once it has; None while within both."""
        if self._reason is None and time.monotonic() - self._started > self.budget.wall_clock_s:
            self._reason = (
                f"the plan job went over its wall-clock budget of {self.budget.wall_clock_s:g} s "
                "(WORKSITE_PLAN_JOB_WALL_CLOCK_S), so this run was stopped; the request itself may be fine. "
                "Try again when the machine is less busy, or raise the budget"
            )
        return self._reason
