"""What the dashboard's plan form reads, over HTTP on SQLite and PostgreSQL: the faces the planner would propose
(``GET /sites/{id}/faces/proposed``) and a plan's stored request (``GET /plans/{id}/request``)."""

from __future__ import annotations

import math

from tests.service.conftest import Service
from tests.service.test_plans import SITE, plan_body, site_with_surfaces


def test_proposed_faces_lie_on_their_cut_region_and_a_plan_takes_them_as_placed(service: Service) -> None:
    site_id = site_with_surfaces(service)
    answer = service.get(f"/api/v1/sites/{site_id}/faces/proposed")
    assert answer.status_code == 200, answer.text
    proposals = answer.json()["data"]
    regions = {r["region_id"]: r for r in service.get(f"/api/v1/sites/{site_id}/cutfill").json()["regions"]}
    assert [p["region_id"] for p in proposals] == [r for r, v in regions.items() if v["kind"] == "cut"]
    face = proposals[0]
    assert face["refusal"] is None and math.isfinite(face["heading_rad"])
    x0, y0, x1, y1 = regions[face["region_id"]]["extent_m"]
    assert x0 <= face["x_m"] <= x1 and y0 <= face["y_m"] <= y1
    assert abs(face["region_volume_m3"] - SITE.mounds[0].volume_m3) < 0.01 * SITE.mounds[0].volume_m3
    # The proposal, sent back as a placed face, is a request the service accepts.
    body = plan_body()
    placed = {k: face[k] for k in ("face_id", "x_m", "y_m", "heading_rad", "region_id")}
    created = service.post(f"/api/v1/sites/{site_id}/plans", json={**body, "faces": [placed]})
    assert created.status_code == 202, created.text


def test_proposed_faces_need_a_design_and_follow_the_sites_access(service: Service) -> None:
    site = service.post("/api/v1/sites", json={"name": "bare"}).json()
    assert service.get(f"/api/v1/sites/{site['id']}/faces/proposed").status_code == 409
    site_id = site_with_surfaces(service)
    outsider = service.make_key("site_manager", (site["id"],))
    assert service.get(f"/api/v1/sites/{site_id}/faces/proposed", outsider).status_code == 404


def test_a_plans_request_is_served_as_it_was_asked(service: Service) -> None:
    site_id = site_with_surfaces(service)
    body = plan_body()
    body["shift"] = {"shift_length_h": 6.0, "fuel_price_per_l": 1.83, "currency": "CHF"}
    body["name"] = "asked as it was"
    created = service.post(f"/api/v1/sites/{site_id}/plans", json=body)
    assert created.status_code == 202, created.text
    stored = service.get(f"/api/v1/plans/{created.json()['id']}/request")
    assert stored.status_code == 200, stored.text
    request = stored.json()
    for key in ("name", "goals", "fleet"):
        assert request[key] == _with_defaults(key, body[key]), key
    assert request["shift"]["fuel_price_per_l"] == 1.83 and request["shift"]["currency"] == "CHF"
    assert request["dumps"][0]["dump_id"] == body["dumps"][0]["dump_id"]  # type: ignore[index]
    other = service.post("/api/v1/sites", json={"name": "elsewhere"}).json()
    outsider = service.make_key("site_manager", (other["id"],))
    assert service.get(f"/api/v1/plans/{created.json()['id']}/request", outsider).status_code == 404


def _with_defaults(key: str, value: object) -> object:
    """The posted part as the service stores it: the fleet's operator rate and start default in."""
    if key != "fleet" or not isinstance(value, list):
        return value
    return [{"operator_rate_per_h": 0.0, "start_x_m": None, "start_y_m": None, **entry} for entry in value]
