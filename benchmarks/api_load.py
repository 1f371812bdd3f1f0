"""Latency of the web service under 50 concurrent clients: trajectory reads and job submissions.

Run: python benchmarks/api_load.py [--clients 50] [--requests-per-client 10] [--repeats 5] [--interval-s 1]
                                   [--database-url postgresql://postgres@127.0.0.1:5432/<db>]

The real service (``python -m backend.cli serve``, one uvicorn process, ``WORKSITE_WORKERS=1``)
runs in a subprocess on loopback, over a database prepared here: SQLite in a temporary data
folder by default, or the database ``--database-url`` names (migrated; the rows added here are
deleted at the end). The database holds an admin key, a site, the reference scenario
(``scenarios/transport_reference.json``) and a finished job whose result has a 10,000-point
trajectory.

That trajectory is a *resampled real solution*: the reference scenario is solved once with
``worksite_engine.api.optimize`` and each numeric column is interpolated onto 10,000 evenly
spaced times (``stage`` takes the nearest previous sample), so it has a real solution's columns
and number formatting. Solving a 10,000-point mesh is not what this measures.

Each simulated client is its own ``httpx.AsyncClient`` with one keep-alive connection. Two loads,
both at 50 clients:

* **polling** (the targets are judged here): each client sends a request every ``--interval-s``
  (default 1 s, a fleet system or dashboard polling), its first at a random offset within the
  interval. Latency counts from when a request was *due* to having read the whole body, so a
  client held up behind a slow answer is charged for the wait;
* **back to back** (closed loop, no think time): each client sends its next request the moment the
  last one is read. This measures capacity: latency is then about clients / throughput, and on two
  shared cores even ``/health`` has a p95 near 100 ms, so no endpoint could meet a 50 ms target
  under it. It is printed, not judged.

Phases, interleaved in every repeat so that machine load affects each alike:

* baseline: ``GET /api/v1/health`` (no database, no key), the service's floor under that load;
* ``GET /api/v1/jobs/{id}/result/trajectory`` with ``Accept-Encoding: identity`` (plain JSON);
* the same with ``Accept-Encoding: gzip`` (httpx's default asks for it too): the service sends the
  stored gzip, read to its last byte as sent. **The target applies to this one.** Inflating it is
  the fleet system's own work, on its own machine; the script measures it once, outside the load,
  and prints it beside the figures, because here it would run on the server's two cores and
  serialize 50 clients behind one Python thread;
* ``POST /api/v1/jobs`` of the reference scenario. The service's dispatcher claims the submitted
  jobs and solves them in a worker process, so solves run in the background during this phase
  (one at a time). After the phase (outside the measurement) the script cancels the jobs it
  submitted and waits for the worker to go idle, so the next phase starts on a quiet machine.

Every phase runs once unmeasured to warm up, then ``--repeats`` times under each load. Printed:
per-repeat p50 and p95 in ms, throughput, the server process's CPU time per request and the
client's, then per load the median over repeats of p50 and p95, each divided by the health
baseline's median p95 under the same load.

Targets: trajectory GET p95 <= 100 ms, job submission p95 <= 50 ms (50 clients, polling load). The script
reports; it exits 0 whether the targets are met or not.
"""

from __future__ import annotations

import argparse
import asyncio
import gzip
import os
import shutil
import signal
import socket
import statistics
import subprocess
import sys
import tempfile
import time
from collections import Counter
from collections.abc import Awaitable, Callable
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path

import httpx
import numpy as np
from sqlalchemy import delete

from backend.auth import create_key
from backend.database import make_engine, migrate, session_factory
from backend.jobs.worker import result_row
from backend.orm import ApiKey, Job, Scenario, Site
from backend.settings import Settings
from worksite_engine import api

REPO = Path(__file__).resolve().parents[1]
SCENARIO = REPO / "scenarios" / "transport_reference.json"
POINTS = 10_000
TRAJECTORY_TARGET_MS, SUBMIT_TARGET_MS = 100.0, 50.0
SERVER_START_TIMEOUT_S = 60.0
SERVER_STOP_TIMEOUT_S = 15.0
DRAIN_TIMEOUT_S = 180.0
# Well below uvicorn's keep-alive timeout (5 s), which starts when a response is handed to the kernel, not when
# the client has read it: a client drops an idle connection before the server closes it under its feet.
KEEPALIVE_EXPIRY_S = 2.0
FINISHED = ("succeeded", "failed", "cancelled")
OFFSET_SEED = 2026  # the polling clients' phase offsets: the same in every run
CLOCK_TICKS_PER_S = os.sysconf("SC_CLK_TCK")


# -- the database -----------------------------------------------------------------------------
def resample(trajectory: dict[str, list[float] | list[str]], points: int) -> dict[str, list[float] | list[str]]:
    """Every numeric column interpolated onto ``points`` evenly spaced times; text by previous sample."""
    t_s = np.asarray(trajectory["t_s"], dtype=float)
    new_t_s = np.linspace(t_s[0], t_s[-1], points)
    previous = np.clip(np.searchsorted(t_s, new_t_s, side="right") - 1, 0, len(t_s) - 1)
    resampled: dict[str, list[float] | list[str]] = {}
    for name, values in trajectory.items():
        if name == "t_s":
            resampled[name] = new_t_s.tolist()
        elif all(isinstance(v, int | float) for v in values):
            resampled[name] = np.interp(new_t_s, t_s, np.asarray(values, dtype=float)).tolist()
        else:
            resampled[name] = [values[i] for i in previous]
    return resampled


@dataclass(frozen=True)
class Fixture:
    admin_key: str
    key_id: int
    site_id: int
    scenario_id: int
    job_id: int
    plain_bytes: int
    gzip_bytes: int


def prepare_database(sqlalchemy_url: str) -> Fixture:
    scenario = api.load_scenario(SCENARIO)
    solution = api.optimize(scenario)
    if solution.status != "optimal" or solution.trajectory is None:
        raise SystemExit(f"api_load: the reference scenario did not solve: {solution.message}")
    dense = solution.model_copy(update={"trajectory": resample(solution.trajectory, POINTS)})
    engine = make_engine(sqlalchemy_url)
    try:
        migrate(engine)
        with session_factory(engine)() as session:
            key, secret = create_key(session, "admin", label="benchmarks/api_load.py")
            site = Site(name="api_load benchmark", notes="made by benchmarks/api_load.py; deleted when it ends")
            session.add(site)
            session.flush()
            row = Scenario(
                site_id=site.id, name=scenario.name, kind=scenario.kind, document=scenario.model_dump(mode="json")
            )
            session.add(row)
            session.flush()
            now = datetime.now(UTC)
            job = Job(
                site_id=site.id,
                scenario_id=row.id,
                status="succeeded",
                progress=1.0,
                message=f"optimal: {POINTS}-point trajectory resampled from a real solution",
                attempts=1,
                started_at=now,
                finished_at=now,
            )
            session.add(job)
            session.flush()
            result = result_row(job.id, dense)
            session.add(result)
            session.commit()
            assert result.trajectory_json is not None and result.trajectory_json_gzip is not None
            return Fixture(
                secret,
                key.id,
                site.id,
                row.id,
                job.id,
                len(result.trajectory_json),
                len(result.trajectory_json_gzip),
            )
    finally:
        engine.dispose()


def remove_rows(sqlalchemy_url: str, fixture: Fixture) -> None:
    """Delete what the run added (the site's scenarios, jobs and results go with it, by cascade)."""
    engine = make_engine(sqlalchemy_url)
    try:
        with session_factory(engine)() as session:
            session.execute(delete(Site).where(Site.id == fixture.site_id))
            session.execute(delete(ApiKey).where(ApiKey.id == fixture.key_id))
            session.commit()
    finally:
        engine.dispose()


# -- the server -------------------------------------------------------------------------------
def free_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return int(probe.getsockname()[1])


def start_server(port: int, data_dir: Path, database_url: str, log_path: Path) -> subprocess.Popen[bytes]:
    env = {
        **os.environ,
        "WORKSITE_DATA_DIR": str(data_dir),
        "WORKSITE_DATABASE_URL": database_url,
        "WORKSITE_WORKERS": "1",
    }
    with log_path.open("wb") as log:
        return subprocess.Popen(
            [sys.executable, "-m", "backend.cli", "serve", "--port", str(port)],
            cwd=REPO,
            env=env,
            stdout=log,
            stderr=subprocess.STDOUT,
            start_new_session=True,  # its own process group, so its job workers can be stopped with it
        )


def wait_until_healthy(server: subprocess.Popen[bytes], base_url: str, log_path: Path) -> None:
    deadline = time.monotonic() + SERVER_START_TIMEOUT_S
    while time.monotonic() < deadline:
        if server.poll() is not None:
            raise SystemExit(f"api_load: the server exited with {server.returncode}:\n{log_path.read_text()[-3000:]}")
        try:
            if httpx.get(f"{base_url}/api/v1/health", timeout=1.0).status_code == 200:
                return
        except httpx.TransportError:
            pass
        time.sleep(0.2)
    raise SystemExit(f"api_load: the server did not answer within {SERVER_START_TIMEOUT_S:.0f} s")


def stop_server(server: subprocess.Popen[bytes]) -> None:
    if server.poll() is None:
        server.send_signal(signal.SIGTERM)
        try:
            server.wait(timeout=SERVER_STOP_TIMEOUT_S)
        except subprocess.TimeoutExpired:
            server.kill()
            server.wait()
    try:  # job workers the server left behind
        os.killpg(server.pid, signal.SIGKILL)
    except ProcessLookupError:
        pass


def cpu_s(pid: int) -> float:
    """User + system CPU time of one process, from /proc (Linux)."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / CLOCK_TICKS_PER_S


# -- the load ---------------------------------------------------------------------------------
Request = Callable[[httpx.AsyncClient], Awaitable[httpx.Response]]


@dataclass(frozen=True)
class Phase:
    name: str
    request: Request
    expect_status: int
    target_ms: float | None = None


@dataclass(frozen=True)
class Measured:
    p50_ms: float
    p95_ms: float
    throughput_per_s: float
    server_cpu_ms: float  # per request
    client_cpu_ms: float  # per request
    errors: Counter[str]  # what went wrong ("RemoteProtocolError", "HTTP 500"), and how often


@dataclass(frozen=True)
class Load:
    """How the clients send: every ``interval_s`` each (polling), or back to back (``interval_s`` None)."""

    name: str
    interval_s: float | None


async def run_phase(
    clients: list[httpx.AsyncClient],
    phase: Phase,
    load: Load,
    per_client: int,
    server_pid: int,
    submitted: list[int],
) -> Measured:
    latencies: list[float] = []
    errors: Counter[str] = Counter()
    random = np.random.default_rng(OFFSET_SEED)

    async def user(client: httpx.AsyncClient, offset_s: float) -> None:
        first = time.perf_counter() + offset_s
        for i in range(per_client):
            if load.interval_s is None:
                scheduled = time.perf_counter()
            else:
                # Latency counts from when the request was due, so a client held up by a slow answer is
                # charged for the wait (no coordinated omission).
                scheduled = first + i * load.interval_s
                await asyncio.sleep(max(0.0, scheduled - time.perf_counter()))
            try:
                response = await phase.request(client)
            except httpx.TransportError as exc:
                errors[type(exc).__name__] += 1
                continue
            latencies.append(time.perf_counter() - scheduled)
            if response.status_code != phase.expect_status:
                errors[f"HTTP {response.status_code}"] += 1
            elif response.status_code == 202:
                submitted.append(int(response.json()["id"]))

    offsets = np.zeros(len(clients)) if load.interval_s is None else random.uniform(0.0, load.interval_s, len(clients))
    server_cpu, client_cpu = cpu_s(server_pid), time.process_time()
    started = time.perf_counter()
    await asyncio.gather(*(user(client, float(offset)) for client, offset in zip(clients, offsets, strict=True)))
    wall = time.perf_counter() - started
    server_cpu, client_cpu = cpu_s(server_pid) - server_cpu, time.process_time() - client_cpu
    n = len(latencies)
    if n == 0:
        raise SystemExit(f"api_load: every request of {phase.name} failed")
    return Measured(
        p50_ms=float(np.percentile(latencies, 50)) * 1e3,
        p95_ms=float(np.percentile(latencies, 95)) * 1e3,
        throughput_per_s=n / wall,
        server_cpu_ms=server_cpu / n * 1e3,
        client_cpu_ms=client_cpu / n * 1e3,
        errors=errors,
    )


async def drain(client: httpx.AsyncClient, job_ids: list[int]) -> None:
    """Cancel the submitted jobs (queued ones at once, a running one at its next iteration); wait for idle.

    One at a time: each cancellation holds two database connections in the service (see the report).
    """
    unfinished: list[int] = []
    for job_id in job_ids:
        response = await client.post(f"/api/v1/jobs/{job_id}/cancel")
        response.raise_for_status()
        if response.json()["status"] not in FINISHED:
            unfinished.append(job_id)
    job_ids.clear()
    deadline = time.monotonic() + DRAIN_TIMEOUT_S
    for job_id in unfinished:
        while (await client.get(f"/api/v1/jobs/{job_id}")).json()["status"] not in FINISHED:
            if time.monotonic() > deadline:
                print(f"  (warning: job {job_id} still running after {DRAIN_TIMEOUT_S:.0f} s; going on)")
                return
            await asyncio.sleep(0.2)


def describe(errors: Counter[str]) -> str:
    return ", ".join(f"{count} {kind}" for kind, count in errors.most_common())


def fmt(m: Measured) -> str:
    errors = f"  ERRORS: {describe(m.errors)}" if m.errors else ""
    return (
        f"p50 {m.p50_ms:7.1f} ms  p95 {m.p95_ms:7.1f} ms  {m.throughput_per_s:6.0f} req/s  "
        f"CPU/req server {m.server_cpu_ms:5.2f} ms, client {m.client_cpu_ms:5.2f} ms{errors}"
    )


async def measure(args: argparse.Namespace, base_url: str, fixture: Fixture, server_pid: int) -> None:
    trajectory_url = f"/api/v1/jobs/{fixture.job_id}/result/trajectory"
    identity = {"Accept-Encoding": "identity"}

    def health(c: httpx.AsyncClient) -> Awaitable[httpx.Response]:
        return c.get("/api/v1/health")

    def trajectory_plain(c: httpx.AsyncClient) -> Awaitable[httpx.Response]:
        return c.get(trajectory_url, headers=identity)

    async def trajectory_gzip(c: httpx.AsyncClient) -> httpx.Response:
        async with c.stream("GET", trajectory_url, headers={"Accept-Encoding": "gzip"}) as response:
            async for _ in response.aiter_raw():  # to the last byte, as sent: the client's inflating is its own
                pass
        return response

    def submit(c: httpx.AsyncClient) -> Awaitable[httpx.Response]:
        return c.post("/api/v1/jobs", json={"scenario_id": fixture.scenario_id})

    phases = [
        Phase("health (baseline)", health, 200),
        Phase("trajectory, identity", trajectory_plain, 200),
        Phase("trajectory, gzip", trajectory_gzip, 200, TRAJECTORY_TARGET_MS),
        Phase("job submission (POST)", submit, 202, SUBMIT_TARGET_MS),
    ]
    width = max(len(p.name) for p in phases)
    headers = {"Authorization": f"Bearer {fixture.admin_key}"}
    clients = [
        httpx.AsyncClient(
            base_url=base_url,
            headers=headers,
            timeout=120.0,
            limits=httpx.Limits(max_connections=1, keepalive_expiry=KEEPALIVE_EXPIRY_S),
        )
        for _ in range(args.clients)
    ]
    try:
        await check_trajectory(clients[0], trajectory_url)
        submitted: list[int] = []
        loads = [Load(f"polling, each client every {args.interval_s:g} s", args.interval_s), Load("back to back", None)]
        print(f"warm-up: every phase once, back to back, {args.warmup} request(s) per client")
        for phase in phases:
            await run_phase(clients, phase, loads[1], args.warmup, server_pid, submitted)
        await drain(clients[0], submitted)
        results: dict[tuple[str, str], list[Measured]] = {(lo.name, p.name): [] for lo in loads for p in phases}
        for repeat in range(args.repeats):
            print(f"repeat {repeat + 1}/{args.repeats}")
            for load in loads:
                for phase in phases:
                    await run_phase(clients, phases[0], loads[1], 1, server_pid, submitted)  # connections alive
                    measured = await run_phase(clients, phase, load, args.requests_per_client, server_pid, submitted)
                    results[(load.name, phase.name)].append(measured)
                    print(f"  {load.name[:7]} {phase.name:<{width}}  {fmt(measured)}")
                    await drain(clients[0], submitted)
    finally:
        await asyncio.gather(*(client.aclose() for client in clients))
    for load in loads:
        report(load, phases, {p.name: results[(load.name, p.name)] for p in phases}, width, judged=load is loads[0])


async def check_trajectory(client: httpx.AsyncClient, url: str) -> None:
    plain = await client.get(url, headers={"Accept-Encoding": "identity"})
    default = await client.get(url)
    for response in (plain, default):
        response.raise_for_status()
        if response.json()["point_count"] != POINTS:
            raise SystemExit(f"api_load: the trajectory served has {response.json()['point_count']} points")
    if "content-encoding" in plain.headers or default.headers.get("content-encoding") != "gzip":
        raise SystemExit("api_load: the service did not choose the encodings expected (identity, then gzip)")
    if default.content != plain.content:
        raise SystemExit("api_load: the gzip trajectory does not inflate to the plain one")
    inflate_s = []
    async with client.stream("GET", url, headers={"Accept-Encoding": "gzip"}) as response:
        raw = b"".join([chunk async for chunk in response.aiter_raw()])
    for _ in range(5):
        started = time.perf_counter()
        gzip.decompress(raw)
        inflate_s.append(time.perf_counter() - started)
    print(
        f"client side, outside the load: inflating the {len(raw) / 1e6:.2f} MB gzip takes "
        f"{statistics.median(inflate_s) * 1e3:.1f} ms (median of 5); not in the gzip phase's latency"
    )


def report(load: Load, phases: list[Phase], results: dict[str, list[Measured]], width: int, judged: bool) -> None:
    base_p95 = statistics.median(m.p95_ms for m in results[phases[0].name])
    print()
    print(
        f"{load.name}: medians over {len(results[phases[0].name])} repeats; ratios are to the health baseline's "
        "p95 under the same load"
    )
    print(
        f"  {'phase':<{width}}  {'p50 ms':>7}  {'p95 ms':>7}  {'p50/base':>8}  {'p95/base':>8}  {'req/s':>6}  "
        f"{'CPU/req: server':>15}  {'client':>8}  target"
    )
    verdicts = []
    for phase in phases:
        runs = results[phase.name]
        p50 = statistics.median(m.p50_ms for m in runs)
        p95 = statistics.median(m.p95_ms for m in runs)
        rate = statistics.median(m.throughput_per_s for m in runs)
        cpu = statistics.median(m.server_cpu_ms for m in runs)
        client_cpu = statistics.median(m.client_cpu_ms for m in runs)
        verdict = ""
        if phase.target_ms is not None and judged:
            ok = p95 <= phase.target_ms
            verdict = f"p95 <= {phase.target_ms:.0f} ms: {'PASS' if ok else 'FAIL'} ({p95 / phase.target_ms:.2f} of it)"
            verdicts.append(f"{phase.name}: {'PASS' if ok else 'FAIL'}")
        print(
            f"  {phase.name:<{width}}  {p50:7.1f}  {p95:7.1f}  {p50 / base_p95:8.2f}  {p95 / base_p95:8.2f}  "
            f"{rate:6.0f}  {cpu:12.2f} ms  {client_cpu:5.2f} ms  {verdict}"
        )
        errors = sum((m.errors for m in runs), Counter[str]())
        if errors:
            print(f"    requests that failed, left out of the figures: {describe(errors)}")
    if not judged:
        print("  (saturation: latency ~ clients / throughput; shown for capacity, not judged against the targets)")
        return
    print(
        f"targets, judged under '{load.name}': trajectory GET p95 <= 100 ms (gzip, to the last byte), "
        "job submission p95 <= 50 ms; identity is shown for comparison"
    )
    print("RESULT: " + "; ".join(verdicts))


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--clients", type=int, default=50, help="concurrent simulated clients (default 50)")
    parser.add_argument("--requests-per-client", type=int, default=10, help="requests per client per phase")
    parser.add_argument(
        "--interval-s", type=float, default=1.0, help="polling load: each client sends every this many s (default 1)"
    )
    parser.add_argument("--repeats", type=int, default=5, help="measured repeats of every phase")
    parser.add_argument("--warmup", type=int, default=2, help="unmeasured requests per client per phase")
    parser.add_argument("--database-url", default="", help="e.g. postgresql://postgres@127.0.0.1:5432/<db>")
    parser.add_argument("--port", type=int, default=0, help="port for the service (default: a free one)")
    args = parser.parse_args()

    data_dir = Path(tempfile.mkdtemp(prefix="worksite-api-load-"))
    server: subprocess.Popen[bytes] | None = None
    fixture: Fixture | None = None
    sqlalchemy_url = Settings(data_dir=data_dir, database_url=args.database_url).sqlalchemy_url
    try:
        print(f"database: {sqlalchemy_url.split('@')[-1] if args.database_url else 'SQLite in ' + str(data_dir)}")
        fixture = prepare_database(sqlalchemy_url)
        print(
            f"trajectory: {POINTS} points (a resampled real solution), "
            f"{fixture.plain_bytes / 1e6:.2f} MB JSON, {fixture.gzip_bytes / 1e6:.2f} MB gzipped"
        )
        port = args.port or free_port()
        base_url = f"http://127.0.0.1:{port}"
        log_path = data_dir / "server.log"
        server = start_server(port, data_dir, args.database_url, log_path)
        wait_until_healthy(server, base_url, log_path)
        print(
            f"service: pid {server.pid} at {base_url}, WORKSITE_WORKERS=1; {args.clients} clients x "
            f"{args.requests_per_client} requests per phase; {os.cpu_count()} CPUs shared by server, "
            "clients and background solves"
        )
        try:
            asyncio.run(measure(args, base_url, fixture, server.pid))
        except BaseException:
            print(f"api_load: failed; the server's log ends:\n{log_path.read_text()[-4000:]}", file=sys.stderr)
            raise
        print(
            "note: during the job-submission phase the dispatcher was solving the submitted jobs in a worker "
            "process (one at a time); they were cancelled after each phase"
        )
    finally:
        if server is not None:
            stop_server(server)
        if fixture is not None and args.database_url:
            remove_rows(sqlalchemy_url, fixture)
        shutil.rmtree(data_dir, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
