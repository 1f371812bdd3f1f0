"""The ``worksite`` command with the service's subcommands: ``serve`` and ``keys create``.

Every other subcommand is the engine's (:mod:`worksite_engine.cli`).
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from typing import Any

from pydantic import ValidationError

from backend.auth import ROLES, create_key, ensure_admin_key
from backend.database import make_engine, migrate, session_factory
from backend.settings import Settings
from backend.vehicle_keys import service_key_source
from worksite_engine import cli as engine_cli


def _settings(args: argparse.Namespace) -> Settings:
    overrides = {name: getattr(args, name) for name in ("host", "port") if getattr(args, name, None) is not None}
    try:
        return Settings(**overrides)
    except ValidationError as exc:
        problems = "; ".join(f"WORKSITE_{'_'.join(map(str, e['loc'])).upper()}: {e['msg']}" for e in exc.errors())
        raise SystemExit(f"worksite: error: bad configuration: {problems}") from exc


def _serve(args: argparse.Namespace) -> int:
    import uvicorn

    from backend.app import create_app
    from backend.demo_key import DEMO_KEY_FILE, demo_admin_key
    from backend.seed import seed_demo_plan_site, seed_demo_site

    settings = _settings(args)
    settings.data_dir.mkdir(parents=True, exist_ok=True)
    engine = make_engine(settings.sqlalchemy_url)
    migrate(engine, service_key_source(settings))
    sessions = session_factory(engine)
    key_line = None
    with sessions() as session:
        if args.demo:
            # The demo's one key, kept across restarts; on a new database it is also the first key.
            demo_secret, made = demo_admin_key(session, settings.data_dir)
            where = settings.data_dir.resolve() / DEMO_KEY_FILE
            state = "made now" if made else "the same as at the last demo start"
            key_line = f"admin API key ({state}; kept in {where}): {demo_secret}"
            site, added = seed_demo_site(session)
            print(f"demo site {site.id} ({site.name}): {len(added)} scenario(s) added", file=sys.stderr)
            plan_site, plan = seed_demo_plan_site(session, settings.upload_dir)
            if plan is not None:
                print(f"demo site {plan_site.id} ({plan_site.name}): plan {plan.id} queued", file=sys.stderr)
        else:
            secret = ensure_admin_key(session)
            if secret is not None:
                key_line = f"admin API key (shown once; keep it): {secret}"
    engine.dispose()
    url = f"http://{settings.host}:{settings.port}"
    print(
        f"Worksite Planner dashboard at {url}/ (API docs: {url}/docs; data in {settings.data_dir.resolve()})",
        flush=True,
    )
    if key_line is not None:
        print(key_line, flush=True)  # the key last on its line: tests and scripts read it from there
    uvicorn.run(create_app(settings), host=settings.host, port=settings.port, log_level="info")
    return engine_cli.EXIT_OK


def _worker(args: argparse.Namespace) -> int:
    """Run jobs from the database without serving HTTP (the compose file's worker container)."""
    import signal
    import threading

    from backend.app import make_runner, recover_jobs

    settings = _settings(args)
    engine = make_engine(settings.sqlalchemy_url)
    migrate(engine, service_key_source(settings))
    sessions = session_factory(engine)
    with sessions() as session:
        recover_jobs(session, settings)
    pool = make_runner(settings, sessions)
    stop = threading.Event()
    signal.signal(signal.SIGTERM, lambda *_: stop.set())
    signal.signal(signal.SIGINT, lambda *_: stop.set())
    pool.start()
    engine_name = f"the Dask cluster at {settings.dask_scheduler}" if settings.job_engine == "dask" else None
    print(f"worksite worker: running jobs on {engine_name or f'{settings.workers} local process(es)'}", flush=True)
    stop.wait()
    pool.stop()
    engine.dispose()
    return engine_cli.EXIT_OK


def _gateway(args: argparse.Namespace) -> int:
    from backend.gateway import run_gateway  # imports python-can: only for this command

    return run_gateway(_settings(args))


def _create_key(args: argparse.Namespace) -> int:
    settings = _settings(args)
    settings.data_dir.mkdir(parents=True, exist_ok=True)
    engine = make_engine(settings.sqlalchemy_url)
    migrate(engine, service_key_source(settings))
    with session_factory(engine)() as session:
        try:
            key, secret = create_key(session, args.role, label=args.label, site_ids=tuple(args.site))
        except ValueError as exc:
            print(f"worksite: error: {exc}", file=sys.stderr)
            return engine_cli.EXIT_BAD_INPUT
    engine.dispose()
    scope = "every site" if key.role == "admin" else f"sites {', '.join(map(str, args.site)) or '(its own)'}"
    print(f"created a {key.role} key (id {key.id}) for {scope}; it is shown only now:")
    print(secret)
    return engine_cli.EXIT_OK


def add_service_commands(commands: Any) -> None:
    serve = commands.add_parser("serve", help="run the web service (settings from WORKSITE_* variables)")
    serve.add_argument("--host", default=None, help="address to listen on (default 127.0.0.1)")
    serve.add_argument("--port", type=int, default=None, help="port (default 8000)")
    serve.add_argument("--demo", action="store_true", help="seed the demo site and print an admin key")
    serve.set_defaults(run=_serve)
    worker = commands.add_parser("worker", help="run queued jobs without serving HTTP (with WORKSITE_RUN_JOBS=false)")
    worker.set_defaults(run=_worker)
    keys = commands.add_parser("keys", help="manage API keys")
    key_commands = keys.add_subparsers(dest="keys_command", required=True)
    create = key_commands.add_parser("create", help="create an API key and print it (alone, on the last line)")
    create.add_argument("--role", choices=ROLES, required=True)
    create.add_argument("--site", type=int, action="append", default=[], help="site id the key may see (repeatable)")
    create.add_argument("--label", default="", help="a note saying whose key this is")
    create.set_defaults(run=_create_key)
    gateway = commands.add_parser("gateway", help="send queued plan deliveries over CAN (settings: WORKSITE_CAN_*)")
    gateway.set_defaults(run=_gateway)


def main(argv: Sequence[str] | None = None) -> int:
    return engine_cli.main(argv, more_commands=add_service_commands)


if __name__ == "__main__":
    sys.exit(main())
