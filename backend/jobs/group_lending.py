"""A plan job's candidate groups spread over the local pool's idle warm workers (issue 25, item 4).

The protocol, over the pipes the pool already has to each warm worker (messages in
:mod:`backend.jobs.group_messages`):

1. The plan job's process (the *owner*, :class:`~backend.jobs.pool_executor.PoolGroupExecutor`)
   keeps its first group, offers the others to the pool (``GroupsOffered``) and starts solving.
2. The pool keeps a :class:`GroupBoard` per offering job. Each dispatcher step, once the queue
   has no job left for an idle worker, it lends idle workers to boards, oldest job first, a group
   at a time (``SolveGroup``); a worker lent out answers ``GroupDone`` and is idle again.
3. Whenever the owner is free it asks for the next pending group (``TakeGroup``); the pool hands it
   one (``GroupAssigned``) when there is one, or keeps the request until a group is pending again.
4. The pool forwards each lent group's ``GroupDone`` to the owner, which yields it to the engine
   as it comes (progress then advances). When it has every group, or stops, the owner says
   ``GroupsClosed``; the pool abandons what is still lent out and answers ``GroupsClosedAck``.

A lent worker that dies mid-group: the group goes back to the front of the board and is run again
from its start (it runs whole, so its warm starts and results are those of any other process); a
second death of the same group fails the job with that reason. A cancelled job's board lends
nothing more and its lent groups are abandoned at their next IPOPT iteration (decisions #820-#823).
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable
from multiprocessing.connection import Connection
from typing import Generic, TypeVar

from backend.jobs.group_messages import AbandonGroup, GroupDone, GroupTask

Holder = TypeVar("Holder")
# A group is started this many times at most on lent workers: a worker that died mid-group (killed,
# out of memory) gets one re-run elsewhere; a group that kills two processes fails its job (decision #822).
MAX_GROUP_RUNS = 2


class GroupBoard(Generic[Holder]):
    """The pool's ledger of one plan job's offered groups: pending, lent out (to which worker), and runs."""

    def __init__(self, owner: Holder, tasks: tuple[GroupTask, ...]) -> None:
        self.owner = owner
        self.job_id = tasks[0].job_id if tasks else -1
        self.pending: deque[GroupTask] = deque(tasks)
        self.lent: dict[int, tuple[GroupTask, Holder]] = {}
        self.runs: dict[int, int] = {}
        self.owner_waiting = False
        self.stopped = False

    def next_task(self) -> GroupTask | None:
        if self.stopped or not self.pending:
            return None
        return self.pending.popleft()

    def lend(self, task: GroupTask, helper: Holder) -> None:
        self.lent[task.number] = (task, helper)
        self.runs[task.number] = self.runs.get(task.number, 0) + 1

    def returned(self, number: int, helper: Holder) -> bool:
        """The group came back from ``helper``; False when it was no longer that helper's (abandoned)."""
        held = self.lent.get(number)
        if held is None or held[1] is not helper:
            return False
        del self.lent[number]
        return True

    def lost(self, number: int, exit_code: int | None) -> GroupDone | None:
        """The helper holding group ``number`` died: the group is pending again (None), or, past its runs,
        the failure to send the owner."""
        task, _helper = self.lent.pop(number)
        if self.runs[number] < MAX_GROUP_RUNS:
            self.pending.appendleft(task)
            return None
        return GroupDone(
            task.job_id,
            number,
            0,
            None,
            f"the worker processes solving candidate group {number + 1} died {self.runs[number]} times "
            f"(last exit code {exit_code}), so the plan was not made with those candidates missing; "
            "the machine may be short of memory",
        )

    def stop(self) -> list[tuple[GroupTask, Holder]]:
        """Lend nothing more; the groups lent out, to be abandoned."""
        self.stopped = True
        self.pending.clear()
        return list(self.lent.values())


def solve_lent_group(connection: Connection, task: GroupTask, pid: int) -> GroupDone:
    """In a lent worker: solve ``task``'s group whole, stopping at the next IPOPT iteration once the pool
    abandons it (it asks the pipe, without waiting, at each iteration)."""
    abandoned = False

    def should_stop() -> bool:
        nonlocal abandoned
        try:
            while not abandoned and connection.poll():
                message = connection.recv()
                abandoned = isinstance(message, AbandonGroup) and (message.job_id, message.number) == (
                    task.job_id,
                    task.number,
                )
        except (EOFError, OSError):  # the pool is gone: this worker dies with it
            abandoned = True
        return abandoned

    try:
        results = task.solver(task.group, should_stop)
    except Exception as exc:  # the owner fails its job with the reason, as an in-process solve would
        return GroupDone(task.job_id, task.number, pid, None, f"candidate group {task.number + 1} failed: {exc}")
    return GroupDone(task.job_id, task.number, pid, None if abandoned else results)


def describe_solvers(solved_by: dict[int, int], name_of: Callable[[int], str]) -> str:
    """'3 groups in 2 processes: 4101 (worker 1) 2, 4102 (worker 2) 1', for the pool's log."""
    counts: dict[int, int] = {}
    for pid in solved_by.values():
        counts[pid] = counts.get(pid, 0) + 1
    parts = ", ".join(f"{pid} ({name_of(pid)}) {n}" for pid, n in sorted(counts.items()))
    return f"{len(solved_by)} groups in {len(counts)} processes: {parts}"
