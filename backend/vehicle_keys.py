"""Vehicle keys at rest, sealed under the service key (Fernet), so a database dump alone cannot drive a machine.

A vehicle's HMAC key signs every plan it is sent (issue 26, item 8). The database keeps it only
sealed: Fernet (AES-128-CBC and HMAC-SHA256, from ``cryptography``) under the service key. The
service key comes from ``WORKSITE_VEHICLE_KEY_SECRET`` (one or more Fernet keys, comma-separated: the
first seals, every one opens, so a key can be rotated), or, without that setting, from the file
``vehicle-key-secret`` in the data folder (readable by its owner only), made on first use. The
demo and the default setup use the file: it sits beside the SQLite database, like the demo's admin
key, so it protects a dump of a PostgreSQL database or a copied database file, not a copied data
folder; a deployment sets the variable from its secret store (docs/can-bridge.md).

A wrong or missing service key is a :class:`ServiceKeyError` with a sentence naming the setting.
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Callable
from functools import partial
from pathlib import Path

from cryptography.fernet import Fernet, InvalidToken, MultiFernet

from backend.settings import Settings

SERVICE_KEY_FILE = "vehicle-key-secret"
SETTING = "WORKSITE_VEHICLE_KEY_SECRET"


class ServiceKeyError(RuntimeError):
    """The service key is missing, malformed, or not the one the vehicles' keys were sealed with (a set-up
    problem of the service, never the caller's: the routes answer 503 with the sentence)."""


def _parse(text: str, where: str) -> MultiFernet:
    try:
        return MultiFernet([Fernet(part.strip().encode()) for part in text.split(",") if part.strip()])
    except (ValueError, TypeError) as exc:
        raise ServiceKeyError(
            f"{where} does not hold Fernet keys (44 URL-safe base64 characters each, comma-separated); make one "
            'with: python -c "from cryptography.fernet import Fernet; print(Fernet.generate_key().decode())"'
        ) from exc


def _create_private(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` readable by its owner only, unless the file exists: the first writer wins.

    Written to a temporary file and hard-linked into place, which fails if ``path`` exists, so two racing first
    registrations never end with two keys (one of them having sealed a vehicle's key under the loser's).
    """
    descriptor, staged = tempfile.mkstemp(dir=path.parent, prefix=path.name + ".")
    try:
        with os.fdopen(descriptor, "w", encoding="utf-8") as handle:  # mkstemp makes it 0600
            handle.write(text + "\n")
        try:
            os.link(staged, path)
        except FileExistsError:
            pass
    finally:
        os.unlink(staged)


def service_key(settings: Settings, may_create: bool = False) -> MultiFernet:
    """The service key: the setting, else the data folder's file (made now if ``may_create`` and missing)."""
    secret = settings.vehicle_key_secret.get_secret_value()
    if secret:
        return _parse(secret, SETTING)
    path = settings.data_dir / SERVICE_KEY_FILE
    try:
        return _parse(path.read_text(encoding="utf-8"), str(path))
    except FileNotFoundError:
        if not may_create:
            raise ServiceKeyError(
                f"there is no service key to open the vehicles' keys: set {SETTING}, or restore {path} "
                "(the file the service made when the first vehicle key was stored)"
            ) from None
    settings.data_dir.mkdir(parents=True, exist_ok=True)
    _create_private(path, Fernet.generate_key().decode())
    return _parse(path.read_text(encoding="utf-8"), str(path))


def seal(keys: MultiFernet, key: bytes) -> str:
    return keys.encrypt(key).decode()


def unseal(keys: MultiFernet, sealed: str, vehicle: str) -> bytes:
    try:
        return keys.decrypt(sealed.encode())
    except InvalidToken:
        raise ServiceKeyError(
            f"{vehicle}'s key cannot be opened with the service key ({SETTING} or the data folder's "
            f"{SERVICE_KEY_FILE}): it was sealed under another one; set the key it was sealed with"
        ) from None


ServiceKeySource = Callable[[], MultiFernet]


def service_key_source(settings: Settings) -> ServiceKeySource:
    """What migration 0010 calls, only if it has clear keys to seal (then the data folder's file may be made)."""
    return partial(service_key, settings, True)
