"""Loading rows on behalf of a caller: anything outside the caller's sites is 404, never 403."""

from __future__ import annotations

from typing import Any, TypeVar

from sqlalchemy import Select
from sqlalchemy.orm import Session

from backend.auth import Caller
from backend.errors import not_found
from backend.orm import Job, Scenario, Site
from backend.vehicle_orm import Delivery, Vehicle

T = TypeVar("T", bound=Any)


def visible_site(session: Session, caller: Caller, site_id: int) -> Site:
    site = session.get(Site, site_id)
    if site is None or not caller.sees(site.id):
        raise not_found(f"site {site_id}")
    return site


def _visible_row(session: Session, caller: Caller, model: type[T], row_id: int, noun: str) -> T:
    """A row of a site-owned table, or 404 (also for another site's: its existence is not told)."""
    row = session.get(model, row_id)
    if row is None or not caller.sees(row.site_id):
        raise not_found(f"{noun} {row_id}")
    return row


def visible_scenario(session: Session, caller: Caller, scenario_id: int) -> Scenario:
    return _visible_row(session, caller, Scenario, scenario_id, "scenario")


def visible_job(session: Session, caller: Caller, job_id: int) -> Job:
    return _visible_row(session, caller, Job, job_id, "job")


def visible_vehicle(session: Session, caller: Caller, vehicle_id: int) -> Vehicle:
    return _visible_row(session, caller, Vehicle, vehicle_id, "vehicle")


def visible_delivery(session: Session, caller: Caller, delivery_id: int) -> Delivery:
    return _visible_row(session, caller, Delivery, delivery_id, "delivery")


def visible_rows(
    session: Session, caller: Caller, query: Select[T], site_column: Any, site_id: int | None
) -> Select[T]:
    """A listing limited to one site the caller sees (404 otherwise), or to every site it sees."""
    if site_id is not None:
        return query.where(site_column == visible_site(session, caller, site_id).id)
    if caller.site_ids is not None:
        return query.where(site_column.in_(caller.site_ids))
    return query
