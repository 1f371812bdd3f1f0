"""``Content-Disposition`` for downloads: a safe ASCII ``filename`` and the exact name as RFC 6266 ``filename*``.

An uploaded file keeps the name its client sent (``../../x.asc``, ``Höhen modell.asc``), which is
shown in its summary; a download header never carries a directory part, a quote, a control
character or a non-ASCII byte in ``filename`` (decision #503).
"""

from __future__ import annotations

import re
from pathlib import PurePosixPath
from urllib.parse import quote

FALLBACK_NAME = "download"
# RFC 5987 attr-char besides letters and digits: what ``filename*`` may carry unencoded.
_ATTR_CHARS = "!#$&+-.^_`|~"
_MAX_NAME_CHARS = 200


def download_basename(filename: str) -> str:
    """The name without any directories (either slash) or control characters, and not a dot-file name."""
    name = PurePosixPath(filename.replace("\\", "/")).name
    name = "".join(ch for ch in name if ch.isprintable()).strip().lstrip(".")
    return name[:_MAX_NAME_CHARS] or FALLBACK_NAME


def ascii_filename(name: str) -> str:
    """Letters, digits, ``.``, ``_`` and ``-`` only; any other run becomes one ``_``."""
    return re.sub(r"[^A-Za-z0-9._-]+", "_", name).strip("._") or FALLBACK_NAME


def content_disposition(filename: str) -> str:
    name = download_basename(filename)
    return f"attachment; filename=\"{ascii_filename(name)}\"; filename*=UTF-8''{quote(name, safe=_ATTR_CHARS)}"
