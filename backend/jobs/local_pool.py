"""Jobs in local worker processes: ``workers`` warm processes, each running one job at a time.

A dispatcher thread claims queued jobs, hands each to an idle warm worker
(:mod:`backend.jobs.warm_worker`), and watches them: a worker that dies without finishing its
job fails the job with the exit code; a cancellation the worker does not honour within a grace
period is enforced by terminating the worker. Either way a fresh worker takes its slot.
Processes are spawned, not forked, so they share no threads or connections with the server.

A running plan job offers its candidate groups to the pool, which lends its idle workers to solve
them once no queued job wants a worker (:mod:`backend.jobs.group_lending`).
"""

from __future__ import annotations

import logging
import multiprocessing
import threading
import time
from pathlib import Path

from sqlalchemy.orm import Session, sessionmaker

from backend.jobs import job_store
from backend.jobs.dispatch_loop import DispatchLoop, cancel_in_database
from backend.jobs.group_lending import GroupBoard, describe_solvers
from backend.jobs.group_messages import (
    AbandonGroup,
    GroupAssigned,
    GroupDone,
    GroupsClosed,
    GroupsClosedAck,
    GroupsOffered,
    TakeGroup,
)
from backend.jobs.job_budget import PlanBudget
from backend.jobs.warm_worker import WarmWorker

log = logging.getLogger("worksite.jobs")
# A running job asked to stop gets this long to stop by itself before its worker is killed. Jobs stop
# at their next check (an IPOPT iteration, a plan's next candidate solve or allocation pass, whose
# HiGHS solves end within 8 s each), so a worker is killed only if it hangs (decision #635).
CANCEL_GRACE_S = 60.0


class DatabaseQueue:
    """The runner of a process that only queues jobs: a separate ``worksite worker`` process (or a
    distributed engine) takes them from the database, and sees cancellations there."""

    def __init__(self, sessions: sessionmaker[Session]) -> None:
        self._sessions = sessions

    def start(self) -> None:
        pass

    def stop(self) -> None:
        pass

    def notify(self) -> None:
        pass

    def cancel(self, job_id: int) -> None:
        cancel_in_database(self._sessions, job_id)


class LocalProcessPool(DispatchLoop):
    def __init__(
        self,
        database_url: str,
        sessions: sessionmaker[Session],
        workers: int,
        poll_interval_s: float = 0.2,
        warm_up: bool = True,
        upload_dir: Path | None = None,
        lease_s: float = 30.0,
        max_attempts: int = 2,
        plan_budget: PlanBudget | None = None,
    ) -> None:
        super().__init__(sessions, poll_interval_s, max_attempts, "worksite-job-dispatcher")
        self._upload_dir = upload_dir
        self._plan_budget = plan_budget
        self._lease_s = lease_s
        self._owner = job_store.process_owner("local-pool")
        self._url = database_url
        self._workers = workers
        self._warm_up = warm_up
        self._context = multiprocessing.get_context("spawn")
        self._idle: list[WarmWorker] = []
        self._running: dict[int, WarmWorker] = {}
        self._lent: list[WarmWorker] = []  # solving a candidate group of a running plan job
        self._boards: dict[int, GroupBoard[WarmWorker]] = {}  # by job id: the plan jobs offering groups
        self._spawned = 0
        self._cancel_deadline: dict[int, float] = {}
        self._lock = threading.Lock()

    # -- JobRunner ----------------------------------------------------------
    def start(self) -> None:
        self._idle = [self._spawn() for _ in range(self._workers)]
        self._start_loop()

    def stop(self) -> None:
        self._stop_loop()
        with self._lock:
            running = list(self._running.values())
            for worker in [*running, *self._lent, *self._idle]:
                worker.stop()
            self._running.clear()
            self._lent.clear()
            self._boards.clear()
            self._idle.clear()
        for worker in running:  # their processes are gone: the next start need not wait for the leases
            if worker.lease is not None:
                with self._sessions() as session:
                    job_store.release(session, worker.lease, "the service stopped")

    # -- dispatcher ---------------------------------------------------------
    def _spawn(self) -> WarmWorker:
        self._spawned += 1
        return WarmWorker(
            self._context, self._url, self._spawned, self._warm_up, self._lease_s, self._upload_dir, self._plan_budget
        )

    def _step(self) -> None:
        self._reap()
        self._enforce_cancellations()
        self._launch()
        self._lend()

    def _launch(self) -> None:
        while not self._stopping.is_set():
            with self._lock:
                for worker in self._idle:
                    worker.poll()
                ready = [worker for worker in self._idle if worker.ready and worker.is_alive()]
            if not ready:
                return
            with self._sessions() as session:
                lease = job_store.claim_next(session, self._owner, self._lease_s)
            if lease is None:
                return
            worker = ready[0]
            with self._lock:
                self._idle.remove(worker)
                self._running[lease.job_id] = worker
            worker.run(lease)
            log.info("job %s attempt %s started in worker process %s", lease.job_id, lease.token, worker.process.pid)

    def _reap(self) -> None:
        with self._lock:
            done = [(job_id, w) for job_id, w in self._running.items() if w.poll() == job_id]
            for worker in self._lent:
                worker.poll()
            self._route_group_messages()
            self._reap_lent()
            dead = [(job_id, w) for job_id, w in self._running.items() if (job_id, w) not in done and not w.is_alive()]
            for job_id, worker in done:
                del self._running[job_id]
                self._cancel_deadline.pop(job_id, None)
                self._close_board(job_id)  # its process closed it already, unless the job broke off
                self._idle.append(worker)
            for job_id, _ in dead:
                del self._running[job_id]
                self._cancel_deadline.pop(job_id, None)
                self._close_board(job_id)
            lost = [w for w in self._idle if not w.is_alive()]
            for worker in lost:  # died between jobs (killed from outside): replace it
                self._idle.remove(worker)
                worker.terminate()
                self._idle.append(self._spawn())
        for job_id, worker in dead:
            lease = worker.lease
            worker.terminate()
            with self._lock:
                self._idle.append(self._spawn())
            if lease is None:
                continue
            with self._sessions() as session:
                job_store.end_attempt(session, lease, f"the worker process died (exit code {worker.process.exitcode})")
                # A no-op when the worker finished its job (or lost its lease); else the job fails with the reason.
                if job_store.finish(
                    session,
                    lease,
                    "failed",
                    f"the worker process stopped without finishing the job (exit code {worker.process.exitcode})",
                ):
                    log.warning("job %s: worker exited with code %s", job_id, worker.process.exitcode)

    # -- candidate groups lent out (called with the lock held) ----------------------------------
    def _route_group_messages(self) -> None:
        for worker in [*self._running.values(), *self._lent, *self._idle]:  # an idle one's are late words
            messages, worker.messages = worker.messages, []
            for message in messages:
                self._on_group_message(worker, message)

    def _on_group_message(self, worker: WarmWorker, message: object) -> None:
        if isinstance(message, GroupsOffered) and worker.job_id == message.job_id:
            board = GroupBoard(worker, message.tasks)
            self._boards[message.job_id] = board
            if message.job_id in self._cancel_deadline:
                board.stop()
        elif isinstance(message, TakeGroup) and message.job_id in self._boards:
            self._boards[message.job_id].owner_waiting = True
            self._serve_owner(self._boards[message.job_id])
        elif isinstance(message, GroupsClosed):
            log.info(
                "job %s: candidate groups solved: %s",
                message.job_id,
                describe_solvers(message.solved_by, self._worker_name),
            )
            self._close_board(message.job_id)
            worker.send(GroupsClosedAck(message.job_id))
        elif isinstance(message, GroupDone) and worker in self._lent:
            worker.task = None
            self._lent.remove(worker)
            self._idle.append(worker)
            held = self._boards.get(message.job_id)
            if held is None or not held.returned(message.number, worker):
                return  # abandoned: nobody waits for it
            if message.results is not None or message.error is not None:
                log.info(
                    "job %s: candidate group %s %s in worker process %s",
                    message.job_id,
                    message.number + 1,
                    "solved" if message.error is None else "failed",
                    message.pid,
                )
                held.owner.send(message)

    def _worker_name(self, pid: int) -> str:
        for worker in [*self._running.values(), *self._lent, *self._idle]:
            if worker.process.pid == pid:
                return worker.process.name
        return "a worker since replaced"

    def _serve_owner(self, board: GroupBoard[WarmWorker]) -> None:
        if not board.owner_waiting:
            return
        task = board.next_task()
        if task is not None:
            board.owner_waiting = False
            board.owner.send(GroupAssigned(task))

    def _close_board(self, job_id: int) -> None:
        board = self._boards.pop(job_id, None)
        if board is not None:
            for task, helper in board.stop():
                helper.send(AbandonGroup(task.job_id, task.number))

    def _reap_lent(self) -> None:
        """A lent worker that died: its group is run again (or, past its runs, its job fails); a fresh
        worker takes the slot."""
        for worker in [w for w in self._lent if not w.is_alive()]:
            self._lent.remove(worker)
            worker.terminate()
            self._idle.append(self._spawn())
            task, worker.task = worker.task, None
            board = self._boards.get(task.job_id) if task is not None else None
            if task is None or board is None or task.number not in board.lent:
                continue
            failure = board.lost(task.number, worker.process.exitcode)
            log.warning(
                "job %s: worker process %s died solving candidate group %s (exit code %s); %s",
                task.job_id,
                worker.process.pid,
                task.number + 1,
                worker.process.exitcode,
                "the job fails" if failure else "the group runs again",
            )
            if failure is not None:
                board.owner.send(failure)
            else:
                self._serve_owner(board)

    def _lend(self) -> None:
        """Idle workers the queue left over go to the plan jobs' pending groups, oldest job first."""
        with self._lock:
            for job_id in sorted(self._boards):
                board = self._boards[job_id]
                self._serve_owner(board)
                while True:
                    ready = [w for w in self._idle if w.ready and w.is_alive()]
                    task = board.next_task() if ready else None
                    if task is None:
                        break
                    self._idle.remove(ready[0])
                    self._lent.append(ready[0])
                    board.lend(task, ready[0])
                    ready[0].lend(task)
                    log.info(
                        "job %s: candidate group %s lent to worker process %s",
                        job_id,
                        task.number + 1,
                        ready[0].process.pid,
                    )

    def _enforce_cancellations(self) -> None:
        """Cancellations are asked for in the database (by whichever process took the request); give the
        worker a grace period to stop at its next IPOPT iteration, then stop its process."""
        now = time.monotonic()
        with self._lock:
            watched = [job_id for job_id in self._running if job_id not in self._cancel_deadline]
        if watched:
            with self._sessions() as session:
                for job_id in job_store.cancel_requested(session, watched):
                    self._cancel_deadline[job_id] = now + CANCEL_GRACE_S
                    with self._lock:  # its pending groups are dropped and its lent ones abandoned at once
                        board = self._boards.get(job_id)
                        for task, helper in board.stop() if board is not None else []:
                            helper.send(AbandonGroup(task.job_id, task.number))
        with self._lock:
            overdue = [job_id for job_id, deadline in self._cancel_deadline.items() if deadline < now]
            stopped = []
            for job_id in overdue:
                del self._cancel_deadline[job_id]
                worker = self._running.pop(job_id, None)
                self._close_board(job_id)
                if worker is not None:
                    stopped.append(worker)
                    self._idle.append(self._spawn())
        for worker in stopped:
            lease = worker.lease
            worker.terminate()
            if lease is not None:
                with self._sessions() as session:
                    job_store.finish(session, lease, "cancelled", "cancelled while running (the worker was stopped)")
