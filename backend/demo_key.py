"""The admin key ``serve --demo`` prints: one key, the same at every demo start (decision #502).

Keys are stored only as hashes, so the demo keeps its key's secret in a file in the data folder
(``demo-admin-key``, readable by its owner only). That folder already holds the database and every
upload, so whoever can read the file could read everything the key opens anyway. A restart prints the
kept key again instead of minting another; only when the kept key no longer works (the file or the
database was replaced, or the key was revoked) is a new one made, and then every earlier demo key
is revoked, so at most one demo key is ever valid.
"""

from __future__ import annotations

import os
from pathlib import Path

from sqlalchemy import delete
from sqlalchemy.orm import Session

from backend.auth import caller_for_key, create_key
from backend.orm import ApiKey

DEMO_KEY_FILE = "demo-admin-key"
DEMO_KEY_LABEL = "demo admin key (serve --demo)"
# What demo starts before decision #502 labelled the key each of them made.
LEGACY_DEMO_KEY_LABELS = ("demo start",)


def _kept_secret(path: Path) -> str | None:
    try:
        return path.read_text(encoding="utf-8").strip() or None
    except FileNotFoundError:
        return None


def _keep(path: Path, secret: str) -> None:
    staged = path.with_name(path.name + ".partial")
    descriptor = os.open(staged, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
    with os.fdopen(descriptor, "w", encoding="utf-8") as handle:
        handle.write(secret + "\n")
    os.replace(staged, path)


def demo_admin_key(session: Session, data_dir: Path) -> tuple[str, bool]:
    """The demo's admin key, and whether it was made now (False: the kept one, printed again)."""
    path = data_dir / DEMO_KEY_FILE
    kept = _kept_secret(path)
    if kept is not None:
        caller = caller_for_key(session, kept)
        if caller is not None and caller.role == "admin":
            return kept, False
    session.execute(delete(ApiKey).where(ApiKey.label.in_((DEMO_KEY_LABEL, *LEGACY_DEMO_KEY_LABELS))))
    session.commit()
    _key, secret = create_key(session, "admin", label=DEMO_KEY_LABEL)
    _keep(path, secret)
    return secret, True
