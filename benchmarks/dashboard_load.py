"""How fast the dashboard's result page is ready with a 10,000-point trajectory, and how much JavaScript it ships.

Run: python benchmarks/dashboard_load.py [--repeats 5]   (after ``bash scripts/build_frontend.sh``)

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

Printed: each run, the medians of ``--repeats`` loads, and the result page's median as a ratio to
the baseline's. Then the JavaScript each route loads (gzip -9 sizes of the built files, as the
service would send them compressed) and the total of every JS file in the build.

Targets (issue 16): result page ready within 1.5 s (median of 5); all JS at most 700 kB gzipped,
split by route. The script reports; it exits 0 whether the targets are met or not.
"""

from __future__ import annotations

import argparse
import gzip
import json
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

from benchmarks.api_load import free_port, prepare_database, start_server, stop_server, wait_until_healthy

REPO = Path(__file__).resolve().parents[1]
DIST = REPO / "frontend" / "dist"
DRIVER = REPO / "frontend" / "bench" / "dashboard_load.mjs"
READY_TARGET_S = 1.5
JS_TARGET_KB = 700.0


def gzip_kb(path: Path) -> float:
    return len(gzip.compress(path.read_bytes(), compresslevel=9)) / 1000.0


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    if not (DIST / "index.html").is_file():
        print("dashboard_load: no build in frontend/dist; run bash scripts/build_frontend.sh first", file=sys.stderr)
        return 2
    with tempfile.TemporaryDirectory() as folder:
        data_dir = Path(folder)
        database_url = f"sqlite:///{data_dir / 'worksite.db'}"
        fixture = prepare_database(database_url)
        port = free_port()
        base_url = f"http://127.0.0.1:{port}"
        server = start_server(port, data_dir, database_url, data_dir / "server.log")
        try:
            wait_until_healthy(server, base_url, data_dir / "server.log")
            command = ["node", str(DRIVER), base_url, fixture.admin_key]
            command += [str(fixture.site_id), str(fixture.job_id), str(args.repeats)]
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
