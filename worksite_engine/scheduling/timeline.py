"""A vehicle's day as the plan sees it: cycles in order, moves between faces, and waiting.

Sequencing writes timelines from the allocation's cycle counts; the shift simulation plays them
(and its baseline dispatchers write their own as they go). Times are seconds from the shift's start.
"""

from __future__ import annotations

from dataclasses import dataclass

EVENT_KINDS = ("cycle", "move", "wait")


@dataclass(frozen=True)
class TimelineEvent:
    """One thing a vehicle does: a loading cycle (of ``candidate_id``), a move between faces, or a wait."""

    kind: str
    start_s: float
    end_s: float
    candidate_id: str | None = None  # cycle
    from_id: str | None = None  # move: the face (or the vehicle's start) it leaves
    to_id: str | None = None  # move: the face it goes to
    # cycle: its fuel, and the bank volume its face had given up when it began (its advance); the
    # cycle's time is its duration. None: the candidate's own figures (a timeline written by hand).
    fuel_g: float | None = None
    removed_bank_m3: float | None = None

    def __post_init__(self) -> None:
        if self.kind not in EVENT_KINDS:
            raise ValueError(f"event kind {self.kind!r} is not one of {EVENT_KINDS}")
        if self.end_s < self.start_s:
            raise ValueError(f"event ends ({self.end_s} s) before it starts ({self.start_s} s)")

    @property
    def duration_s(self) -> float:
        return self.end_s - self.start_s


@dataclass(frozen=True)
class VehicleTimeline:
    """A vehicle's events, in time order, without overlaps."""

    vehicle_id: str
    events: tuple[TimelineEvent, ...]

    def __post_init__(self) -> None:
        for before, after in zip(self.events, self.events[1:], strict=False):
            if after.start_s < before.end_s - 1e-6:
                raise ValueError(f"{self.vehicle_id}: an event starts at {after.start_s} s before the last ends")

    def cycles(self) -> tuple[TimelineEvent, ...]:
        return tuple(e for e in self.events if e.kind == "cycle")

    def busy_s(self, kind: str) -> float:
        return sum(e.duration_s for e in self.events if e.kind == kind)
