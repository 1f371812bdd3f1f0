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


def visible_scenario(session: Session, caller: Caller, scenario_id: int) -> Scenario:
    scenario = session.get(Scenario, scenario_id)
    if scenario is None or not caller.sees(scenario.site_id):
        raise not_found(f"scenario {scenario_id}")
    return scenario


def visible_job(session: Session, caller: Caller, job_id: int) -> Job:
    job = session.get(Job, job_id)
    if job is None or not caller.sees(job.site_id):
        raise not_found(f"job {job_id}")
    return job


def visible_vehicle(session: Session, caller: Caller, vehicle_id: int) -> Vehicle:
    vehicle = session.get(Vehicle, vehicle_id)
    if vehicle is None or not caller.sees(vehicle.site_id):
        raise not_found(f"vehicle {vehicle_id}")
    return vehicle


def visible_delivery(session: Session, caller: Caller, delivery_id: int) -> Delivery:
    delivery = session.get(Delivery, delivery_id)
    if delivery is None or not caller.sees(delivery.site_id):
        raise not_found(f"delivery {delivery_id}")
    return delivery


def visible_rows(
    session: Session, caller: Caller, query: Select[T], site_column: Any, site_id: int | None
) -> Select[T]:
    """A listing limited to one site the caller sees (404 otherwise), or to every site it sees."""
    if site_id is not None:
        return query.where(site_column == visible_site(session, caller, site_id).id)
    if caller.site_ids is not None:
        return query.where(site_column.in_(caller.site_ids))
    return query
