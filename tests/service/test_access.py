"""Who may do what, on every route of the OpenAPI document.

One world per database: site A owned by site manager A, site B owned by site manager B, a fleet
key granted site A only, and the admin key. Each site has a scenario, a finished job with its
result, and an uploaded terrain file. Every route is then called with no key and wrong keys
(401), and with each key on each site: admin and the owner are allowed; another site manager
and a fleet key without a grant get 404, never 403 and never any of the resource's data; a
fleet key reads its granted site but may not change it (403). Refused writes leave nothing
behind. ``ROUTES`` must name every route the app serves, so a route added without an access
rule fails ``test_the_access_table_covers_every_route``.
"""

from __future__ import annotations

import itertools
import json
import secrets
from collections.abc import Callable
from dataclasses import dataclass, field
from datetime import UTC, datetime
from typing import Any

from tests.scheduling.plan_factories import MOUND_SITE, plan_request_document
from tests.service.conftest import SCENARIO_DIR, Service, reference_scenario
from worksite_engine.site.synthetic_site import esri_ascii_text

API = "/api/v1"
# A tiny terrain under the report's scene (pile (0, 0), truck (14, -4), transport from (-4, -12)): a scenario's
# poses must lie on its site's terrain.
TERRAIN_ASC = b"ncols 3\nnrows 3\nxllcorner -10\nyllcorner -15\ncellsize 10\nNODATA_value -9999\n1 2 3\n2 3 4\n3 4 5\n"
MATERIAL_CSV = b"sand,sand,gravel\nsand,gravel,gravel\nsand,sand,gravel\n"
MATERIAL_FORM = {"cell_size_m": "10", "origin_x_m": "-10", "origin_y_m": "-15"}
MOUND_TERRAIN, MOUND_DESIGN = esri_ascii_text(MOUND_SITE.terrain()), esri_ascii_text(MOUND_SITE.design())
ERROR_FIELDS = {"detail", "field", "line"}
# Fields of sites, files, scenarios, jobs and results: none may appear in a refusal.
RESOURCE_FIELDS = {
    "id",
    "name",
    "notes",
    "document",
    "columns",
    "summary",
    "data",
    "count",
    "status",
    "site_id",
    "scenario_id",
    "job_id",
    "filename",
    "sha256",
    "trajectory",
    "fuel_g",
    "cycle_time_s",
    "progress",
    "message",
}
KEYS = ("admin", "manager_a", "manager_b", "fleet_a")
CAN_ADDRESSES = itertools.count(0x90)  # each vehicle the test makes needs an address of its own
TELEMETRY = {
    "x_m": 1.0,
    "y_m": 2.0,
    "heading_rad": 0.5,
    "lift_cylinder_m": 0.4,
    "bucket_angle_rad": 0.1,
    "engine_speed_rad_s": 150.0,
    "speed_m_s": 1.5,
    "fuel_rate_l_h": 0.0,
    "progress_percent": 10.0,
    "state": "driving",
    "sample_index": 3,
}
OWNER = {"A": "manager_a", "B": "manager_b"}


@dataclass
class SiteWorld:
    label: str
    id: int
    name: str
    scenario_id: int
    job_id: int
    file_id: int
    plan_id: int = 0
    vehicle_id: str = ""
    trajectory_key: str = ""
    # The CAN bridge's: a loading-cycle job (deliverable), a vehicle on the site's bus, a delivery to it.
    cycle_job_id: int = 0
    bus_vehicle_id: int = 0
    delivery_id: int = 0


@dataclass
class World:
    service: Service
    keys: dict[str, str]
    sites: dict[str, SiteWorld]
    machine_id: str
    # The site ids each key may see; grows when a key creates a site.
    visible: dict[str, set[int]] = field(default_factory=dict)

    def call(self, method: str, url: str, key: str | None, **kwargs: Any) -> Any:
        headers = {"Authorization": f"Bearer {self.keys[key]}"} if key else {}
        return self.service.client.request(method, url, headers=headers, **kwargs)

    def admin_get(self, url: str, **kwargs: Any) -> Any:
        response = self.call("GET", url, "admin", **kwargs)
        assert response.status_code == 200, f"GET {url} as admin: {response.status_code} {response.text}"
        return response.json()


def build_world(service: Service) -> World:
    """The shared setup: two sites with a scenario, a finished job and a terrain file each; four keys."""
    keys = {"admin": service.admin_key, "manager_a": service.make_key("site_manager")}
    keys["manager_b"] = service.make_key("site_manager")
    partial: dict[str, dict[str, Any]] = {}
    for label in ("A", "B"):
        owner = keys[OWNER[label]]
        name = f"access-site-{label}-{secrets.token_hex(4)}"
        site = service.post(f"{API}/sites", key=owner, json={"name": name, "notes": f"notes of site {label}"})
        assert site.status_code == 201, site.text
        site_id = site.json()["id"]
        terrain = service.post(f"{API}/sites/{site_id}/terrain", key=owner, files={"file": ("tiny.asc", TERRAIN_ASC)})
        assert terrain.status_code == 201, terrain.text
        scenario = service.post(f"{API}/sites/{site_id}/scenarios", key=owner, json=reference_scenario())
        assert scenario.status_code == 201, scenario.text
        job = service.post(f"{API}/jobs", key=owner, json={"scenario_id": scenario.json()["id"]})
        assert job.status_code == 202, job.text
        partial[label] = {
            "id": site_id,
            "name": name,
            "scenario_id": scenario.json()["id"],
            "job_id": job.json()["id"],
            "file_id": terrain.json()["id"],
        }
    for label in ("A", "B"):  # both jobs run at once (two workers)
        finished = service.wait_for_job(f"{API}/jobs/{partial[label]['job_id']}")
        assert finished["status"] == "succeeded", finished
        assert service.get(f"{API}/jobs/{finished['id']}/result").status_code == 200
    for label in ("A", "B"):  # a finished plan on each site (B's cycles are found solved: same inputs)
        owner, site_id = keys[OWNER[label]], partial[label]["id"]
        for kind, text in (("terrain", MOUND_TERRAIN), ("design", MOUND_DESIGN)):
            upload = service.post(f"{API}/sites/{site_id}/{kind}", key=owner, files={"file": (f"{kind}.asc", text)})
            assert upload.status_code == 201, upload.text
        plan = service.post(f"{API}/sites/{site_id}/plans", key=owner, json=plan_request_document())
        assert plan.status_code == 202, plan.text
        finished = service.wait_for_job(f"{API}/jobs/{plan.json()['job_id']}", timeout_s=300)
        assert finished["status"] == "succeeded", finished
        cycle = service.get(f"{API}/plans/{plan.json()['id']}/cycles").json()["data"][0]
        partial[label].update(plan_id=plan.json()["id"], vehicle_id=cycle["vehicle_id"])
        partial[label]["trajectory_key"] = cycle["trajectory_key"]
    add_bridge_world(service, keys, partial)
    keys["fleet_a"] = service.make_key("fleet", (partial["A"]["id"],))
    sites = {label: SiteWorld(label=label, **values) for label, values in partial.items()}
    machines = service.get(f"{API}/machines").json()["data"]
    world = World(service, keys, sites, machine_id=machines[0]["id"])
    world.visible = {
        "admin": {sites["A"].id, sites["B"].id},
        "manager_a": {sites["A"].id},
        "manager_b": {sites["B"].id},
        "fleet_a": {sites["A"].id},
    }
    return world


def add_bridge_world(service: Service, keys: dict[str, str], partial: dict[str, dict[str, Any]]) -> None:
    """Per site: a finished loading-cycle job, a vehicle with telemetry (as the gateway writes it), a delivery."""
    from backend.vehicle_orm import Vehicle

    cycle = json.loads((SCENARIO_DIR / "cycle_reference.json").read_text())
    for pose in ("pile", "dump"):  # the report's scene moved 30 m east and north, onto the mound site's terrain
        cycle[pose]["x_m"] += 30.0
        cycle[pose]["y_m"] += 30.0
    for label in ("A", "B"):
        owner, site_id = keys[OWNER[label]], partial[label]["id"]
        scenario = service.post(f"{API}/sites/{site_id}/scenarios", key=owner, json=cycle).json()
        partial[label]["cycle_job_id"] = service.post(
            f"{API}/jobs", key=owner, json={"scenario_id": scenario["id"]}
        ).json()["id"]
    for label in ("A", "B"):
        owner, site_id = keys[OWNER[label]], partial[label]["id"]
        assert service.wait_for_job(f"{API}/jobs/{partial[label]['cycle_job_id']}")["status"] == "succeeded"
        body = {"site_id": site_id, "name": f"loader {label}", "can_address": next(CAN_ADDRESSES)}
        vehicle = service.post(f"{API}/vehicles", key=owner, json=body)
        assert vehicle.status_code == 201, vehicle.text
        partial[label]["bus_vehicle_id"] = vehicle.json()["id"]
        with service.client.app.state.sessions() as session:  # type: ignore[attr-defined]
            row = session.get(Vehicle, vehicle.json()["id"])
            row.telemetry, row.telemetry_at = dict(TELEMETRY, plan_id=site_id), datetime.now(UTC)
            session.commit()
        url = f"{API}/jobs/{partial[label]['cycle_job_id']}/result/deliveries"
        delivery = service.post(url, key=owner, json={"vehicle_id": vehicle.json()["id"]})
        assert delivery.status_code == 202, delivery.text
        partial[label]["delivery_id"] = delivery.json()["id"]


def _new_vehicle(_w: World, s: SiteWorld) -> Request:
    return f"{API}/vehicles", {
        "json": {"site_id": s.id, "name": "made in the access test", "can_address": next(CAN_ADDRESSES)}
    }


# -- the access table --------------------------------------------------------------------------

Request = tuple[str, dict[str, Any]]


def _no_body(url: str) -> Callable[[World, SiteWorld], Request]:
    return lambda w, s: (url.format(w=w, s=s), {})


@dataclass(frozen=True)
class Rule:
    """How a route is reached and who may use it.

    kinds: ``public`` (no key needed), ``any_key`` (every valid key, no site), ``read`` / ``write``
    (on a site's resources), ``list`` (scoped listings), ``create_site``.
    """

    kind: str
    request: Callable[[World, SiteWorld], Request]
    ok: int = 200
    verify: Callable[[World, SiteWorld, Any], None] | None = None


def _verify_content(_w: World, _s: SiteWorld, response: Any) -> None:
    assert response.content == TERRAIN_ASC


def _verify_csv(_w: World, _s: SiteWorld, response: Any) -> None:
    assert response.headers["content-type"].startswith("text/csv") and "t_s" in response.text.splitlines()[0]


def _verify_solution(_w: World, _s: SiteWorld, response: Any) -> None:
    assert "trajectory" in response.json() and "content-disposition" in response.headers


def _verify_events(_w: World, s: SiteWorld, response: Any) -> None:
    assert "event: job" in response.text and "event: end" in response.text and f'"site_id":{s.id}' in response.text


def _verify_telemetry(_w: World, s: SiteWorld, response: Any) -> None:
    assert response.json()["plan_id"] == s.id  # the world marks each site's telemetry with its site id


def _verify_telemetry_events(_w: World, s: SiteWorld, response: Any) -> None:
    assert "event: telemetry" in response.text and f'"plan_id":{s.id},' in response.text


def _verify_site(_w: World, s: SiteWorld, response: Any) -> None:
    assert response.json()["id"] == s.id and response.json()["name"] == s.name


ROUTES: dict[tuple[str, str], list[Rule]] = {
    ("GET", "/api/v1/health"): [Rule("public", _no_body(f"{API}/health"))],
    ("GET", "/api/v1/me"): [Rule("any_key", _no_body(f"{API}/me"))],
    ("GET", "/api/v1/machines"): [Rule("any_key", _no_body(f"{API}/machines"))],
    ("GET", "/api/v1/machines/{machine_id}"): [Rule("any_key", _no_body(API + "/machines/{w.machine_id}"))],
    ("GET", "/api/v1/sites"): [Rule("list", _no_body(f"{API}/sites"))],
    ("POST", "/api/v1/sites"): [
        Rule("create_site", lambda w, s: (f"{API}/sites", {"json": {"name": "created in the access test"}}), ok=201)
    ],
    ("GET", "/api/v1/sites/{site_id}"): [Rule("read", _no_body(API + "/sites/{s.id}"), verify=_verify_site)],
    # Before the terrain upload below, which replaces the site's latest terrain with a tiny grid.
    ("POST", "/api/v1/sites/{site_id}/design"): [
        Rule("write", lambda w, s: (f"{API}/sites/{s.id}/design", {"files": {"file": ("d.asc", MOUND_DESIGN)}}), 201)
    ],
    ("POST", "/api/v1/sites/{site_id}/plans"): [
        Rule("write", lambda w, s: (f"{API}/sites/{s.id}/plans", {"json": plan_request_document()}), 202)
    ],
    ("POST", "/api/v1/sites/{site_id}/terrain"): [
        Rule("write", lambda w, s: (f"{API}/sites/{s.id}/terrain", {"files": {"file": ("t.asc", TERRAIN_ASC)}}), 201)
    ],
    ("POST", "/api/v1/sites/{site_id}/materials"): [
        Rule(
            "write",
            lambda w, s: (
                f"{API}/sites/{s.id}/materials",
                {"files": {"file": ("soil.csv", MATERIAL_CSV)}, "data": MATERIAL_FORM},
            ),
            201,
        )
    ],
    ("GET", "/api/v1/sites/{site_id}/files"): [Rule("read", _no_body(API + "/sites/{s.id}/files"))],
    ("GET", "/api/v1/sites/{site_id}/files/{file_id}"): [
        Rule("read", _no_body(API + "/sites/{s.id}/files/{s.file_id}"))
    ],
    ("GET", "/api/v1/sites/{site_id}/files/{file_id}/content"): [
        Rule("read", _no_body(API + "/sites/{s.id}/files/{s.file_id}/content"), verify=_verify_content)
    ],
    ("POST", "/api/v1/sites/{site_id}/scenarios"): [
        Rule("write", lambda w, s: (f"{API}/sites/{s.id}/scenarios", {"json": reference_scenario()}), 201)
    ],
    ("GET", "/api/v1/sites/{site_id}/scenarios"): [Rule("read", _no_body(API + "/sites/{s.id}/scenarios"))],
    ("GET", "/api/v1/scenarios/{scenario_id}"): [Rule("read", _no_body(API + "/scenarios/{s.scenario_id}"))],
    ("POST", "/api/v1/jobs"): [
        Rule("write", lambda w, s: (f"{API}/jobs", {"json": {"scenario_id": s.scenario_id}}), 202)
    ],
    ("GET", "/api/v1/jobs"): [
        Rule("list", _no_body(f"{API}/jobs")),
        Rule("read", lambda w, s: (f"{API}/jobs", {"params": {"site_id": s.id}})),
    ],
    ("GET", "/api/v1/jobs/{job_id}"): [Rule("read", _no_body(API + "/jobs/{s.job_id}"))],
    # The setup job has finished, so an allowed cancel is a no-op that answers the job.
    ("POST", "/api/v1/jobs/{job_id}/cancel"): [Rule("write", _no_body(API + "/jobs/{s.job_id}/cancel"))],
    ("GET", "/api/v1/jobs/{job_id}/events"): [
        Rule("read", _no_body(API + "/jobs/{s.job_id}/events"), verify=_verify_events)
    ],
    ("GET", "/api/v1/jobs/{job_id}/result"): [Rule("read", _no_body(API + "/jobs/{s.job_id}/result"))],
    ("GET", "/api/v1/jobs/{job_id}/result/trajectory"): [
        Rule("read", _no_body(API + "/jobs/{s.job_id}/result/trajectory"))
    ],
    ("GET", "/api/v1/jobs/{job_id}/result/trajectory.csv"): [
        Rule("read", _no_body(API + "/jobs/{s.job_id}/result/trajectory.csv"), verify=_verify_csv)
    ],
    ("GET", "/api/v1/jobs/{job_id}/result/solution.json"): [
        Rule("read", _no_body(API + "/jobs/{s.job_id}/result/solution.json"), verify=_verify_solution)
    ],
    ("GET", "/api/v1/sites/{site_id}/cutfill"): [Rule("read", _no_body(API + "/sites/{s.id}/cutfill"))],
    ("GET", "/api/v1/sites/{site_id}/rasters"): [Rule("read", _no_body(API + "/sites/{s.id}/rasters"))],
    ("GET", "/api/v1/sites/{site_id}/faces/proposed"): [Rule("read", _no_body(API + "/sites/{s.id}/faces/proposed"))],
    ("GET", "/api/v1/sites/{site_id}/plans"): [Rule("read", _no_body(API + "/sites/{s.id}/plans"))],
    ("GET", "/api/v1/plans/{plan_id}"): [Rule("read", _no_body(API + "/plans/{s.plan_id}"))],
    ("GET", "/api/v1/plans/{plan_id}/request"): [Rule("read", _no_body(API + "/plans/{s.plan_id}/request"))],
    ("GET", "/api/v1/plans/{plan_id}/vehicles"): [Rule("read", _no_body(API + "/plans/{s.plan_id}/vehicles"))],
    ("GET", "/api/v1/plans/{plan_id}/cycles"): [Rule("read", _no_body(API + "/plans/{s.plan_id}/cycles"))],
    ("GET", "/api/v1/plans/{plan_id}/paths"): [Rule("read", _no_body(API + "/plans/{s.plan_id}/paths"))],
    ("GET", "/api/v1/plans/{plan_id}/trajectories/{key}"): [
        Rule("read", _no_body(API + "/plans/{s.plan_id}/trajectories/{s.trajectory_key}"))
    ],
    ("GET", "/api/v1/plans/{plan_id}/vehicles/{vehicle_id}/trajectory"): [
        Rule("read", _no_body(API + "/plans/{s.plan_id}/vehicles/{s.vehicle_id}/trajectory"))
    ],
    ("POST", "/api/v1/vehicles"): [Rule("write", _new_vehicle, 201)],
    ("GET", "/api/v1/vehicles"): [
        Rule("list", _no_body(f"{API}/vehicles")),
        Rule("read", lambda w, s: (f"{API}/vehicles", {"params": {"site_id": s.id}})),
    ],
    ("GET", "/api/v1/vehicles/{vehicle_id}"): [Rule("read", _no_body(API + "/vehicles/{s.bus_vehicle_id}"))],
    ("GET", "/api/v1/vehicles/{vehicle_id}/telemetry"): [
        Rule("read", _no_body(API + "/vehicles/{s.bus_vehicle_id}/telemetry"), verify=_verify_telemetry)
    ],
    ("GET", "/api/v1/vehicles/{vehicle_id}/telemetry/events"): [
        Rule(
            "read",
            _no_body(API + "/vehicles/{s.bus_vehicle_id}/telemetry/events?max_events=1"),
            verify=_verify_telemetry_events,
        )
    ],
    ("POST", "/api/v1/jobs/{job_id}/result/deliveries"): [
        Rule(
            "write",
            lambda w, s: (f"{API}/jobs/{s.cycle_job_id}/result/deliveries", {"json": {"vehicle_id": s.bus_vehicle_id}}),
            202,
        )
    ],
    ("GET", "/api/v1/jobs/{job_id}/result/deliveries"): [
        Rule("read", _no_body(API + "/jobs/{s.cycle_job_id}/result/deliveries"))
    ],
    ("GET", "/api/v1/deliveries/{delivery_id}"): [Rule("read", _no_body(API + "/deliveries/{s.delivery_id}"))],
}


def _openapi_routes(service: Service) -> set[tuple[str, str]]:
    paths = service.client.app.openapi()["paths"]  # type: ignore[attr-defined]
    return {(method.upper(), path) for path, operations in paths.items() for method in operations}


# -- checks ------------------------------------------------------------------------------------


class Checker:
    def __init__(self, world: World) -> None:
        self.world = world
        self.failures: list[str] = []

    def fail(self, label: str, problem: str) -> None:
        self.failures.append(f"{label}: {problem}")

    def expect(self, label: str, response: Any, status: int) -> bool:
        if response.status_code != status:
            self.fail(label, f"expected {status}, got {response.status_code}: {response.text[:300]}")
            return False
        return True

    def expect_refusal(self, label: str, response: Any, status: int) -> None:
        """A refusal is the error document only: no field of any resource, no site name."""
        if not self.expect(label, response, status):
            return
        if not response.headers.get("content-type", "").startswith("application/json"):
            self.fail(label, f"a refusal must be JSON, got {response.headers.get('content-type')}")
            return
        body = response.json()
        if not isinstance(body, dict) or set(body) != ERROR_FIELDS or set(body) & RESOURCE_FIELDS:
            self.fail(label, f"the refusal carries more than an error: {response.text[:300]}")
        if "content-disposition" in response.headers:
            self.fail(label, "a refusal offers a download")
        for site in self.world.sites.values():
            if site.name in response.text:
                self.fail(label, f"the refusal names site {site.label}")

    def snapshot(self) -> dict[str, Any]:
        """What a refused write must not change."""
        w = self.world
        state: dict[str, Any] = {
            "sites": sorted(site["id"] for site in w.admin_get(f"{API}/sites")["data"]),
            "jobs": sorted(job["id"] for job in w.admin_get(f"{API}/jobs")["data"]),
        }
        for site in w.sites.values():
            state[f"files {site.label}"] = w.admin_get(f"{API}/sites/{site.id}/files")["count"]
            state[f"scenarios {site.label}"] = w.admin_get(f"{API}/sites/{site.id}/scenarios")["count"]
            state[f"plans {site.label}"] = w.admin_get(f"{API}/sites/{site.id}/plans")["count"]
            state[f"job {site.label}"] = w.admin_get(f"{API}/jobs/{site.job_id}")["status"]
        return state

    # -- per kind --
    def unauthenticated(self, route: str, rule: Rule) -> None:
        url, kwargs = rule.request(self.world, self.world.sites["A"])
        method = route.split()[0]
        wrong = {
            "no key": {},
            "unknown key": {"Authorization": f"Bearer wsp_{secrets.token_urlsafe(32)}"},
            "admin key, wrong scheme": {"Authorization": f"Basic {self.world.keys['admin']}"},
            "admin key, no scheme": {"Authorization": self.world.keys["admin"]},
        }
        for what, headers in wrong.items():
            label = f"{route} with {what}"
            response = self.world.service.client.request(method, url, headers=headers, **kwargs)
            if rule.kind == "public":
                self.expect(label, response, 200)
                continue
            self.expect_refusal(label, response, 401)
            if response.status_code == 401 and "bearer" not in response.headers.get("www-authenticate", "").lower():
                self.fail(label, "a 401 must say WWW-Authenticate: Bearer")

    def allowed(self, label: str, route: str, rule: Rule, key: str, site: SiteWorld) -> None:
        method = route.split()[0]
        url, kwargs = rule.request(self.world, site)
        response = self.world.call(method, url, key, **kwargs)
        if not self.expect(label, response, rule.ok):
            return
        if route == "POST /api/v1/jobs":
            job = response.json()
            cancelled = self.world.call("POST", f"{API}/jobs/{job['id']}/cancel", key)
            self.expect(f"{label}, cancelling the new job", cancelled, 200)
        try:
            if rule.verify is not None:
                rule.verify(self.world, site, response)
            elif response.headers.get("content-type", "").startswith("application/json"):
                body = response.json()
                items = body.get("data", [body])
                for item in items:
                    if "site_id" in item and item["site_id"] != site.id:
                        self.fail(label, f"answered an item of site {item['site_id']}, not of site {site.id}")
        except AssertionError as exc:
            self.fail(label, f"the answer is not the resource: {exc} {response.text[:200]}")

    def site_route(self, route: str, rule: Rule) -> None:
        for key in KEYS:
            for site in self.world.sites.values():
                label = f"{route} as {key} on site {site.label}"
                if key == "admin" or OWNER[site.label] == key or (key == "fleet_a" and site.label == "A"):
                    if rule.kind == "write" and key == "fleet_a":
                        self.refused(label, route, rule, key, site, 403)
                    else:
                        self.allowed(label, route, rule, key, site)
                else:
                    self.refused(label, route, rule, key, site, 404)

    def refused(self, label: str, route: str, rule: Rule, key: str, site: SiteWorld, status: int) -> None:
        method = route.split()[0]
        url, kwargs = rule.request(self.world, site)
        before = self.snapshot() if method != "GET" else None
        self.expect_refusal(label, self.world.call(method, url, key, **kwargs), status)
        if before is not None:
            after = self.snapshot()
            changed = {name: (before[name], after[name]) for name in before if before[name] != after[name]}
            if changed:
                self.fail(label, f"a refused write changed something: {changed}")

    def any_key(self, route: str, rule: Rule) -> None:
        for key in KEYS:
            self.allowed(f"{route} as {key}", route, rule, key, self.world.sites["A"])

    def listing(self, route: str, rule: Rule) -> None:
        w = self.world
        url, _ = rule.request(w, w.sites["A"])
        everything = w.admin_get(url)["data"]
        for key in KEYS:
            label = f"{route} as {key}"
            response = w.call("GET", url, key)
            if not self.expect(label, response, 200):
                continue
            data = response.json()["data"]
            if response.json()["count"] != len(data):
                self.fail(label, "count is not the number of items")
            if url.endswith("/sites"):
                expected = {site["id"] for site in everything} if key == "admin" else w.visible[key]
                got = {site["id"] for site in data}
            else:
                visible = {site["id"] for site in w.admin_get(f"{API}/sites")["data"]}
                visible = visible if key == "admin" else w.visible[key]
                expected = {job["id"] for job in everything if job["site_id"] in visible}
                got = {job["id"] for job in data}
                outside = {job["site_id"] for job in data} - visible
                if outside:
                    self.fail(label, f"lists jobs of sites it may not see: {sorted(outside)}")
            if got != expected:
                self.fail(label, f"lists {sorted(got)}, expected exactly {sorted(expected)}")
            if not expected:
                self.fail(label, "the world should give every key something to list")

    def create_site(self, route: str, rule: Rule) -> None:
        w = self.world
        for key in KEYS:
            label = f"{route} as {key}"
            url, kwargs = rule.request(w, w.sites["A"])
            if key == "fleet_a":
                self.refused(label, route, rule, key, w.sites["A"], 403)
                continue
            response = w.call("POST", url, key, **kwargs)
            if not self.expect(label, response, 201):
                continue
            created = response.json()["id"]
            w.visible[key].add(created)
            w.visible["admin"].add(created)
            # The creator owns the new site: it sees it, and another site manager does not.
            self.expect(f"{label}, then reading it", w.call("GET", f"{API}/sites/{created}", key), 200)
            other = "manager_b" if key == "manager_a" else "manager_a"
            if key != "admin":
                self.expect_refusal(
                    f"{label}, then {other} reading it", w.call("GET", f"{API}/sites/{created}", other), 404
                )

    def mixed_ids(self) -> None:
        """A site the key may see, named with another site's file: 404, as the file is not in that site."""
        w = self.world
        a, b = w.sites["A"], w.sites["B"]
        for key in ("admin", "manager_a", "fleet_a"):
            for suffix in ("", "/content"):
                url = f"{API}/sites/{a.id}/files/{b.file_id}{suffix}"
                self.expect_refusal(f"GET {url} as {key} (site B's file under site A)", w.call("GET", url, key), 404)


def test_the_access_table_covers_every_route(service: Service) -> None:
    served = _openapi_routes(service)
    missing = sorted(served - set(ROUTES))
    assert not missing, f"routes with no access rule in ROUTES: {missing}"
    stale = sorted(set(ROUTES) - served)
    assert not stale, f"ROUTES names routes the app does not serve: {stale}"


def test_every_route_enforces_its_access_rule(service: Service) -> None:
    world = build_world(service)
    checker = Checker(world)
    assert _openapi_routes(service) == set(ROUTES)
    # Listings first, while the visible sets are the setup's; site creation last, as it adds sites.
    order = sorted(ROUTES, key=lambda route: route == ("POST", "/api/v1/sites"))
    for method, path in order:
        route = f"{method} {path}"
        for rule in ROUTES[(method, path)]:
            checker.unauthenticated(route, rule)
            if rule.kind in ("read", "write"):
                checker.site_route(route, rule)
            elif rule.kind == "any_key":
                checker.any_key(route, rule)
            elif rule.kind == "list":
                checker.listing(route, rule)
            elif rule.kind == "create_site":
                checker.create_site(route, rule)
            else:
                assert rule.kind == "public", rule.kind
    checker.mixed_ids()
    # The listings again, now that site creation gave the managers and the admin more sites.
    for rule in ROUTES[("GET", "/api/v1/sites")]:
        checker.listing("GET /api/v1/sites (after creating sites)", rule)
    assert not checker.failures, f"{len(checker.failures)} access violations:\n" + "\n".join(checker.failures)
