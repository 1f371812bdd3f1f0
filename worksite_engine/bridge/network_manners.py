"""One node's J1939 network manners, wired together: address claim, Requests answered, DM1 (issue 26, item 6).

Pure. The node passes every frame it receives to :meth:`on_frame`, calls :meth:`on_tick` each turn,
and reports every frame it sends through :meth:`sent`, so that a Request for one of its PGNs is
answered with the latest such frame. Until its claim has settled (:attr:`ready`) the node sends
nothing but address-claim traffic; an address lost to a lower NAME moves the node (``address``
changes) or silences it.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from functools import partial

from worksite_engine.bridge.address_claim import NULL_ADDRESS, AddressClaimer, J1939Name
from worksite_engine.bridge.diagnostics import PGN_DM1, Dm1Sender
from worksite_engine.bridge.frames import CanFrame
from worksite_engine.bridge.j1939 import pgn_of, with_addresses
from worksite_engine.bridge.requests import RequestResponder


class NetworkManners:
    def __init__(
        self, name: J1939Name, preferred: int, candidates: Sequence[int] = (), diagnostics: bool = True
    ) -> None:
        self.claimer = AddressClaimer(name, preferred, candidates)
        self.responder = RequestResponder()
        self.dm1 = Dm1Sender(preferred) if diagnostics else None
        self._latest: dict[int, CanFrame] = {}
        self._answered: set[int] = set()
        if self.dm1 is not None:
            dm1 = self.dm1
            self.responder.answer(PGN_DM1, lambda _requester: dm1.frames_now(0.0))

    @property
    def address(self) -> int:
        return self.claimer.address

    @property
    def ready(self) -> bool:
        return self.claimer.ready

    def answer_with_latest(self, pgns: Iterable[int]) -> None:
        """Answer Requests for these (broadcast) PGNs with the latest frame of each this node sent."""
        for pgn in pgns:
            self._answered.add(pgn)
            self.responder.answer(pgn, partial(self._latest_frames, pgn))

    def _latest_frames(self, pgn: int, _requester: int) -> list[CanFrame]:
        frame = self._latest.get(pgn)
        if frame is None:
            return []
        return [CanFrame(with_addresses(frame.arbitration_id, self.address), frame.data)]

    def start(self, now_s: float) -> list[CanFrame]:
        return self.claimer.start(now_s)

    def on_frame(self, frame: CanFrame, now_s: float) -> list[CanFrame]:
        out = self.claimer.on_frame(frame, now_s)
        if self.ready:
            out += self.responder.on_frame(frame, self.address)
        self._follow()
        return out

    def on_tick(self, now_s: float) -> list[CanFrame]:
        out = self.claimer.on_tick(now_s)
        if self.ready and self.dm1 is not None:
            out += self.dm1.on_tick(now_s)
        return out

    def sent(self, frames: Iterable[CanFrame]) -> None:
        for frame in frames:
            pgn = pgn_of(frame.arbitration_id)
            if pgn in self._answered:
                self._latest[pgn] = frame

    def _follow(self) -> None:
        if self.dm1 is not None and self.address != NULL_ADDRESS:
            self.dm1.source = self.address
