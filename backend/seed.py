"""The demo site: the report's scene (pile at (0, 0), truck at (14, -4)) with its reference scenarios."""

from __future__ import annotations

import hashlib
import json
from pathlib import Path
from typing import Any

from sqlalchemy import select
from sqlalchemy.orm import Session

from api_schemas.plan_request import PlanRequest, load_site_plan_file
from backend.file_store import FileStore
from backend.orm import Job, Plan, Scenario, Site, SiteFile
from worksite_engine import api
from worksite_engine.errors import WorksiteInputError
from worksite_engine.site.terrain_surface import TerrainSurface

DEMO_SITE_NAME = "Demo: the report's loading scene"
SCENARIO_DIR = Path(__file__).resolve().parents[1] / "scenarios"


def seed_demo_site(session: Session, scenario_dir: Path = SCENARIO_DIR) -> tuple[Site, list[str]]:
    """Create the demo site once (idempotent) and add every plannable scenario file in ``scenario_dir``."""
    site = session.scalar(select(Site).where(Site.name == DEMO_SITE_NAME))
    if site is None:
        site = Site(
            name=DEMO_SITE_NAME,
            notes="The reference report's scene (sec. 4.2.2): material pile at (0, 0), truck at (14, -4), "
            "1500 kg of medium-density material per cycle. Site coordinates in metres.",
        )
        session.add(site)
        session.flush()
    have = set(session.scalars(select(Scenario.name).where(Scenario.site_id == site.id)))
    added: list[str] = []
    for path in sorted(scenario_dir.glob("*.json")):
        document = json.loads(path.read_text(encoding="utf-8"))
        if document.get("kind") not in ("transport", "cycle"):  # evaluation files are CLI-only
            continue
        try:
            scenario = api.validate_scenario(document, source=str(path))
        except WorksiteInputError:
            continue
        if scenario.name in have:
            continue
        session.add(
            Scenario(site_id=site.id, name=scenario.name, kind=scenario.kind, document=scenario.model_dump(mode="json"))
        )
        added.append(scenario.name)
    session.commit()
    return site, added


DEMO_PLAN_SITE_NAME = "Demo: clearing two spoil mounds"
DEMO_PLAN_DIR = SCENARIO_DIR / "demo_site"


def seed_demo_plan_site(session: Session, upload_dir: Path, plan_dir: Path = DEMO_PLAN_DIR) -> tuple[Site, Plan | None]:
    """Create once the planning demo: a site with its terrain and design uploaded and a shift plan asked.

    The plan is a job like any other; the service's workers make it (about a minute on two cores the
    first time, at once later: its cycles are kept in the database). Returns the plan added, if any.
    """
    site = session.scalar(select(Site).where(Site.name == DEMO_PLAN_SITE_NAME))
    if site is not None:
        return site, None
    site_file = load_site_plan_file(plan_dir / "site.json")
    site = Site(
        name=DEMO_PLAN_SITE_NAME,
        notes="A generated 160 x 120 m pad with two spoil mounds to clear into trucks (scenarios/demo_site). "
        "Site coordinates in metres, on a local grid.",
    )
    session.add(site)
    session.flush()
    store = FileStore(upload_dir)
    rows: dict[str, SiteFile] = {}
    terrain: TerrainSurface | None = None
    for kind, ref in (("terrain", site_file.terrain), ("design", site_file.design)):
        data = (plan_dir / ref.path).read_bytes()
        given = {"surface_name": ref.surface_name, "cell_size_m": ref.cell_size_m, "linear_unit": ref.linear_unit}
        options: dict[str, Any] = {k: v for k, v in given.items() if v is not None}
        # The summaries the upload routes would store: the terrain's, and the design's against it.
        if terrain is None:
            summary: dict[str, Any] = api.summarize_terrain_upload(
                ref.path, data, surface_name=ref.surface_name, cell_size_m=ref.cell_size_m, linear_unit=ref.linear_unit
            )
            terrain = api.parse_stored_terrain(ref.path, data, options)
        else:
            summary = api.summarize_design_upload(ref.path, data, options, terrain)
        summary["upload_options"] = options
        stored_name = store.new_name(site.id, ref.path)
        store.publish(store.stage(stored_name, data), stored_name)
        rows[kind] = SiteFile(
            site_id=site.id,
            kind=kind,
            filename=ref.path,
            stored_name=stored_name,
            size_bytes=len(data),
            sha256=hashlib.sha256(data).hexdigest(),
            summary=summary,
        )
        session.add(rows[kind])
    session.flush()
    request = PlanRequest.model_validate(site_file.model_dump(exclude={"terrain", "design", "materials"}))
    plan = Plan(
        site_id=site.id,
        name=request.name,
        request=request.model_dump(mode="json"),
        terrain_file_id=rows["terrain"].id,
        design_file_id=rows["design"].id,
    )
    session.add(plan)
    session.flush()
    session.add(Job(site_id=site.id, scenario_id=None, plan_id=plan.id))
    session.commit()
    return site, plan
