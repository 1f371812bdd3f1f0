"""What the vehicle is doing, and the rule that a stop stays a stop (issue 26, decision #862).

States: ``idle``, ``preparing``, ``driving``, ``done``, ``streaming``, ``stopped_stream_timeout`` and
``stopped``. A stop (a stream timeout, a Stop command, the control loop's watchdog, a fault, a restart
while the machine moved) is *latched*: nothing but an authenticated RunPlan or StartStream releases
it. A plan that finishes preparing, a new plan's arrival or a restart never set the machine moving
while a stop is latched. Pure: the caller passes the clock.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

from worksite_engine.bridge.transfer_codes import ResultCode

STOP_STATES = ("stopped", "stopped_stream_timeout")
MOVING_STATES = ("driving", "streaming")
# How the held plan stands: waiting to be prepared or run, it ran (started), or it could not run.
PlanStatus = Literal["", "accepted", "started", "not_run"]


@dataclass
class RunState:
    state: str = "idle"
    latched: bool = False
    stop_reason: str = ""
    plan_id: int | None = None  # the plan the vehicle holds
    plan_status: PlanStatus = ""
    prepared: bool = False  # its simulation is ready (kept in memory only)
    plan_duration_s: float = 0.0
    plan_started_s: float = 0.0
    moving_since_s: float = 0.0  # when the machine last set off (a plan started, a stream started)

    def stop(self, reason: str, state: str = "stopped") -> None:
        """Stop the machine and latch it there (a plan not yet started stays runnable by RunPlan)."""
        self.state, self.latched, self.stop_reason = state, True, reason

    def plan_accepted(self, plan_id: int) -> None:
        """A new plan replaces the held one; it prepares at once but moves only if no stop is latched."""
        self.plan_id, self.plan_status, self.prepared = plan_id, "accepted", False
        if not self.latched:
            self.state = "preparing"

    def plan_prepared(self, plan_id: int, duration_s: float, now_s: float) -> bool:
        """The plan's simulation is ready; True if the machine starts driving it now."""
        if plan_id != self.plan_id:
            return False  # an earlier plan's simulation: nothing to do with what the machine does now
        self.prepared, self.plan_duration_s = True, duration_s
        if self.state != "preparing" or self.latched:
            return False
        self.state, self.plan_status, self.plan_started_s = "driving", "started", now_s
        self.moving_since_s = now_s
        return True

    def plan_failed(self, plan_id: int, reason: str) -> bool:
        """The plan could not be prepared; True if it is the held plan (it is then not run, and a fault stops)."""
        if plan_id != self.plan_id:
            return False
        self.plan_status, self.prepared = "not_run", False
        if self.state in ("preparing", "driving"):
            self.stop(f"plan {plan_id} could not be driven: {reason}")
        return True

    def run_plan(self, plan_id: int, now_s: float) -> ResultCode:
        """An authenticated RunPlan: release a stop and run the held plan (from its start)."""
        if plan_id != self.plan_id or self.plan_status == "not_run":
            return ResultCode.BAD_COMMAND
        self.latched, self.stop_reason = False, ""
        if self.state in ("preparing", "driving"):
            return ResultCode.STARTED if self.state == "driving" else ResultCode.ACCEPTED  # already on its way
        if self.prepared:
            self.state, self.plan_status, self.plan_started_s = "driving", "started", now_s
            self.moving_since_s = now_s
            return ResultCode.STARTED
        self.state = "preparing"
        return ResultCode.ACCEPTED

    def start_stream(self, now_s: float) -> None:
        """An authenticated StartStream: release a stop; the machine follows the stream's setpoints."""
        self.latched, self.stop_reason, self.state = False, "", "streaming"
        self.moving_since_s = now_s

    def tick(self, now_s: float) -> None:
        if self.state == "driving" and now_s - self.plan_started_s >= self.plan_duration_s:
            self.state = "done"

    def status_of(self, plan_id: int) -> ResultCode:
        """The answer to a query (or a repeated manifest) about the held plan."""
        if plan_id != self.plan_id:
            return ResultCode.BAD_COMMAND
        if self.plan_status == "started":
            return ResultCode.STARTED
        if self.plan_status == "not_run":
            return ResultCode.NOT_RUN
        if self.latched:
            return ResultCode.HELD
        # Waiting for its simulation, or passed over (a stream started meanwhile): only RunPlan starts it now.
        return ResultCode.ACCEPTED if self.state == "preparing" else ResultCode.NOT_RUN

    def after_restart(self) -> bool:
        """The state a restarted vehicle takes from its saved one; True if the held plan should be prepared again.

        A plan killed while preparing never moved the machine, so it prepares and runs; one killed while the
        machine moved (a plan or a stream) is a latched stop.
        """
        if self.state in MOVING_STATES:
            self.stop(f"the vehicle restarted while {self.state}")
        elif self.state == "done":
            self.state = "idle"
        self.prepared = False
        return self.plan_status == "accepted"
