"""How fast the dashboard's result page is ready with a 10,000-point trajectory, when the site pages' main thread
is free, and how much JavaScript the dashboard ships.

Run: python -m benchmarks.dashboard_load [--repeats 5] [--data-dir DIR]   (after ``bash scripts/build_frontend.sh``)

The real service runs in a subprocess on loopback over SQLite in a temporary folder, serving the
built dashboard (``frontend/dist``). Its database holds a finished job whose result has a 10,000-point
trajectory, resampled from a real solve of the reference scenario (``benchmarks/api_load.py`` builds
the same fixture: a real solution's columns and number formats). ``frontend/bench/dashboard_load.mjs``
then drives Debian's Chromium (``/usr/bin/chromium``) through Playwright, each load in a fresh browser
context (a cold cache, the key in session storage):

* **result page**: from navigation start to ready, on the page's own clock (``performance.now()`` when a
  MutationObserver sees every ready mark; Playwright's polling over CDP notices later, by seconds on a
  loaded machine, and that wall time is printed too, unjudged): the trajectory fetched, the five synchronized plots
  rendered (ECharts' ``finished``), and the path drawn on the map (deck.gl's first render with its
  layers). Then one move of the time slider, to the next frame after it (the page responds);
* **baseline**, in the same run and interleaved with it: the sites list page, from navigation to its
  list drawn: the floor any page pays (the app shell, the service's answers, the browser).

* **site pages** (issue 24), in the same run: the demo's planning site (``serve --demo``: terrain, design and a
  finished shift plan for three loaders, its paths and faces on the map) and a site on EPSG:32613 with the gully
  survey (``tests/data/terrain/landlab_west_bijou_gully.asc``) and a design 0.5 m below it. Each is timed from
  navigation to its **main thread free**: the end of the last long task (50 ms or more) once none has run for
  3 s, or the map drawn when that is later. The sites page is timed the same way, as the floor. The demo plan is
  made by the service's workers at its start (minutes on a cold cycle cache); ``--data-dir`` keeps the data folder,
  so a later run finds the plan made.

Printed: each run, the medians of ``--repeats`` loads, and the result page's median as a ratio to
the baseline's. Then the JavaScript each route loads (gzip -9 sizes of the built files, as the
service would send them compressed) and the total of every JS file in the build.

Targets (issue 16): result page ready within 1.5 s (median of 5); all JS at most 700 kB gzipped,
split by route. Issue 24: each site page's main thread free within 3 s. The script reports; it exits 0 whether
the targets are met or not.
"""

from __future__ import annotations

import argparse
import gzip
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from contextlib import ExitStack
from pathlib import Path

import httpx

from benchmarks.api_load import free_port, prepare_database, stop_server, wait_until_healthy

REPO = Path(__file__).resolve().parents[1]
DIST = REPO / "frontend" / "dist"
DRIVER = REPO / "frontend" / "bench" / "dashboard_load.mjs"
READY_TARGET_S = 1.5
JS_TARGET_KB = 700.0
FREE_TARGET_S = 3.0
GULLY = REPO / "tests" / "data" / "terrain" / "landlab_west_bijou_gully.asc"
DEMO_PLAN_SITE = "Demo: clearing two spoil mounds"
UTM_SITE = "dashboard_load: UTM 13N gully"
PLAN_WAIT_S = 1800.0  # the demo plan on a cold cycle cache and a shared 2-core machine
DESIGN_DEPTH_M = 0.5


def design_below(survey: bytes, depth_m: float) -> bytes:
    """The ESRI grid ``survey`` with every valid height lowered by ``depth_m`` (no-data cells kept)."""
    lines = survey.decode().splitlines()
    header = {line.split()[0].lower(): line.split()[1] for line in lines[:6]}
    nodata = float(header["nodata_value"])
    body = [
        " ".join(v if float(v) == nodata else f"{float(v) - depth_m:.6f}" for v in line.split()) for line in lines[6:]
    ]
    return ("\n".join(lines[:6] + body) + "\n").encode()


def start_demo_server(port: int, data_dir: Path, database_url: str, log_path: Path) -> subprocess.Popen[bytes]:
    """``serve --demo``: the demo sites seeded and the demo plan queued for the workers."""
    env = {**os.environ, "WORKSITE_DATA_DIR": str(data_dir), "WORKSITE_DATABASE_URL": database_url}
    env["WORKSITE_WORKERS"] = "2"
    with log_path.open("ab") as log:
        return subprocess.Popen(
            [sys.executable, "-m", "backend.cli", "serve", "--demo", "--port", str(port)],
            cwd=REPO,
            env=env,
            stdout=log,
            stderr=subprocess.STDOUT,
            start_new_session=True,
        )


def site_pages(base_url: str, key: str) -> dict[str, int]:
    """The demo planning site once its plan is made, and the UTM site (made here once, kept in the data folder)."""
    client = httpx.Client(base_url=f"{base_url}/api/v1", headers={"Authorization": f"Bearer {key}"}, timeout=120.0)
    sites = {site["name"]: site["id"] for site in client.get("/sites", params={"limit": 100}).json()["data"]}
    demo = sites[DEMO_PLAN_SITE]
    deadline = time.monotonic() + PLAN_WAIT_S
    while True:
        plans = client.get(f"/sites/{demo}/plans").json()["data"]
        if plans and plans[-1]["status"] == "succeeded":
            break
        if plans and plans[-1]["status"] in ("failed", "cancelled"):
            raise SystemExit(f"dashboard_load: the demo plan {plans[-1]['status']}: {plans[-1]['message']}")
        if time.monotonic() > deadline:
            raise SystemExit("dashboard_load: the demo plan was not made in time")
        time.sleep(5.0)
    utm = sites.get(UTM_SITE)
    if utm is None:
        utm = client.post("/sites", json={"name": UTM_SITE, "crs": {"epsg": 32613}}).raise_for_status().json()["id"]
    site = client.get(f"/sites/{utm}").json()
    survey = GULLY.read_bytes()
    for kind, data in (("terrain", survey), ("design", design_below(survey, DESIGN_DEPTH_M))):
        if site[f"{kind}_file_id"] is not None:
            continue
        upload = {"file": (f"gully-{kind}.asc", data)}
        answer = client.post(f"/sites/{utm}/{kind}", files=upload, data={"crs": "EPSG:32613"})
        if answer.status_code != 201:
            raise SystemExit(f"dashboard_load: the UTM site's {kind} was refused: {answer.text}")
    return {"demo": demo, "utm": utm}


def gzip_kb(path: Path) -> float:
    return len(gzip.compress(path.read_bytes(), compresslevel=9)) / 1000.0


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--data-dir", type=Path, default=None, help="keep the service's data here (the demo plan)")
    args = parser.parse_args()
    if not (DIST / "index.html").is_file():
        print("dashboard_load: no build in frontend/dist; run bash scripts/build_frontend.sh first", file=sys.stderr)
        return 2
    with ExitStack() as stack:
        data_dir = args.data_dir or Path(stack.enter_context(tempfile.TemporaryDirectory()))
        data_dir.mkdir(parents=True, exist_ok=True)
        database_url = f"sqlite:///{data_dir / 'worksite.db'}"
        fixture = prepare_database(database_url)
        port = free_port()
        base_url = f"http://127.0.0.1:{port}"
        server = start_demo_server(port, data_dir, database_url, data_dir / "server.log")
        try:
            wait_until_healthy(server, base_url, data_dir / "server.log")
            pages = site_pages(base_url, fixture.admin_key)
            command = ["node", str(DRIVER), base_url, fixture.admin_key]
            command += [str(fixture.site_id), str(fixture.job_id), str(args.repeats)]
            command += [",".join(f"{name}={site_id}" for name, site_id in pages.items())]
            answer = subprocess.run(command, cwd=REPO / "frontend", capture_output=True, text=True, check=False)
        finally:
            stop_server(server)
    if answer.returncode != 0:
        print(f"dashboard_load: the browser run failed:\n{answer.stderr[-3000:]}", file=sys.stderr)
        return 1
    if answer.stderr.strip():
        print(answer.stderr.strip())
    measured = json.loads(answer.stdout.strip().splitlines()[-1])
    report(measured, args.repeats)
    return 0


def report(measured: dict[str, object], repeats: int) -> None:
    runs = measured["runs"]
    assert isinstance(runs, dict)
    result = [run["ready_s"] for run in runs["result"]]
    baseline = [run["ready_s"] for run in runs["sites"]]
    slider = [run["slider_s"] for run in runs["result"]]
    observed = [run["observed_s"] for run in runs["result"]]
    errors = [error for run in runs["result"] + runs["sites"] for error in run["errors"]]
    print(f"result page, 10,000-point trajectory, ready (s): {', '.join(f'{v:.3f}' for v in result)}")
    print(f"baseline: sites page, ready (s):                  {', '.join(f'{v:.3f}' for v in baseline)}")
    print(f"result page as Playwright saw it (s):            {', '.join(f'{v:.3f}' for v in observed)}")
    print(f"time slider move to next frame (s):              {', '.join(f'{v:.3f}' for v in slider)}")
    for name in sorted({name for run in runs["result"] for name in run["marks"]}):
        times = [run["marks"][name] for run in runs["result"] if name in run["marks"]]
        print(f"  result page milestone {name}: median {statistics.median(times):.3f} s after navigation")
    for run in runs["result"][:1]:
        tasks = ", ".join(f"{start:.2f}+{duration:.2f}" for start, duration in run["long_tasks"])
        print(f"  first result load's long tasks (start+duration s): {tasks}")
    median_result, median_baseline = statistics.median(result), statistics.median(baseline)
    verdict = "meets" if median_result <= READY_TARGET_S else "MISSES"
    print(
        f"median of {repeats}: result page {median_result:.3f} s ({verdict} the {READY_TARGET_S} s target), "
        f"baseline {median_baseline:.3f} s, ratio {median_result / median_baseline:.2f}; "
        f"slider {statistics.median(slider) * 1000:.0f} ms"
    )
    sites_free = [run["free_s"] for run in runs["sites"]]
    print(f"sites page, main thread free (s):                {', '.join(f'{v:.3f}' for v in sites_free)}")
    site_runs = runs.get("site_pages", {})
    assert isinstance(site_runs, dict)
    for name, loads in site_runs.items():
        free = [run["free_s"] for run in loads]
        drawn = [run["ready_s"] for run in loads]
        print(f"site page ({name}), map drawn (s):             {', '.join(f'{v:.3f}' for v in drawn)}")
        print(f"site page ({name}), main thread free (s):      {', '.join(f'{v:.3f}' for v in free)}")
        tasks = ", ".join(f"{start:.2f}+{duration:.2f}" for start, duration in loads[0]["long_tasks"])
        print(f"  first {name} site load's long tasks (start+duration s): {tasks}")
        errors += [error for run in loads for error in run["errors"]]
        verdict = "meets" if statistics.median(free) <= FREE_TARGET_S else "MISSES"
        print(
            f"median of {repeats}: {name} site page free at {statistics.median(free):.3f} s ({verdict} the "
            f"{FREE_TARGET_S} s target), sites page free at {statistics.median(sites_free):.3f} s"
        )
    if errors:
        print(f"page errors: {errors}")
    routes = measured["routes"]
    assert isinstance(routes, dict)
    for route, scripts in routes.items():
        files = [DIST / name.lstrip("/") for name in scripts]
        total = sum(gzip_kb(path) for path in files if path.is_file())
        print(f"route {route}: {len(files)} JS files, {total:.1f} kB gzipped")
    every = sorted((DIST / "assets").glob("*.js"))
    total_kb = sum(gzip_kb(path) for path in every)
    verdict = "meets" if total_kb <= JS_TARGET_KB else "MISSES"
    target = f"{verdict} the {JS_TARGET_KB:.0f} kB target"
    print(f"all JS in the build: {len(every)} files, {total_kb:.1f} kB gzipped ({target})")


if __name__ == "__main__":
    sys.exit(main())
