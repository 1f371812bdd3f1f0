"""What a plan job's process, the pool and its lent workers say over the warm workers' pipes about
candidate groups (issue 25, item 4); the protocol is told in :mod:`backend.jobs.group_lending`.

Each message is a small frozen dataclass, pickled by the pipe. A group travels with its solver, a
module-level function (``worksite_engine.api.solve_cost_group``), so it pickles by name.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from worksite_engine.scheduling.cycle_costs import GroupSolver

CandidateGroup = list[tuple[str, dict[str, Any]]]  # [(cycle key, scenario document)], solved in this order


@dataclass(frozen=True)
class GroupTask:
    """One candidate group of one plan job: ``number`` counts from 0 in the order the engine gave them."""

    job_id: int
    number: int
    solver: GroupSolver
    group: CandidateGroup


# -- the job's process to the pool ------------------------------------------------------------------
@dataclass(frozen=True)
class GroupsOffered:
    """These groups may be solved by the pool's idle workers (or handed back to the job's own process)."""

    job_id: int
    tasks: tuple[GroupTask, ...]


@dataclass(frozen=True)
class TakeGroup:
    """The job's process is free to solve one of its offered groups itself: hand it the next one pending."""

    job_id: int


@dataclass(frozen=True)
class GroupsClosed:
    """The job's process wants no more of its groups (all in, or it stops): abandon what is lent out.
    ``solved_by`` says which process solved each group that came in (for the pool's log)."""

    job_id: int
    solved_by: dict[int, int]


# -- the pool to the job's process --------------------------------------------------------------------
@dataclass(frozen=True)
class GroupAssigned:
    """The answer to :class:`TakeGroup`: solve this one here."""

    task: GroupTask


@dataclass(frozen=True)
class GroupsClosedAck:
    """After this, the pool sends the job's process nothing more about its groups."""

    job_id: int


# -- the pool to a lent worker ---------------------------------------------------------------------
@dataclass(frozen=True)
class SolveGroup:
    task: GroupTask


@dataclass(frozen=True)
class AbandonGroup:
    """Stop solving this group at the next IPOPT iteration; its results are not wanted."""

    job_id: int
    number: int


# -- a lent worker to the pool, and the pool to the job's process ----------------------------------------
@dataclass(frozen=True)
class GroupDone:
    """A lent group's end: ``results`` (CycleCost documents) when solved; ``error`` when it cannot be;
    neither when it was abandoned. ``pid`` is the process that solved it."""

    job_id: int
    number: int
    pid: int
    results: list[dict[str, Any]] | None
    error: str | None = None
