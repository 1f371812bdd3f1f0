"""Solved candidate cycles kept in the database, so no plan solves a cycle another plan has solved."""

from __future__ import annotations

from sqlalchemy.exc import IntegrityError
from sqlalchemy.orm import Session, sessionmaker

from backend.orm import CycleCostRow
from worksite_engine.scheduling.cycle_costs import CycleCost


class DatabaseCycleCostStore:
    """A CycleCostStore over the ``cycle_costs`` table; each call uses a short session of its own."""

    def __init__(self, sessions: sessionmaker[Session]) -> None:
        self._sessions = sessions

    def get(self, key: str) -> CycleCost | None:
        with self._sessions() as session:
            row = session.get(CycleCostRow, key)
            return CycleCost.from_dict(row.document) if row is not None else None

    def put(self, cost: CycleCost) -> None:
        with self._sessions() as session:
            session.add(CycleCostRow(key=cost.key, status=cost.status, document=cost.as_dict()))
            try:
                session.commit()
            except IntegrityError:  # another plan stored the same cycle first: its copy is as good
                session.rollback()
