"""Where the engine keeps what one process computes for the next: compiled NLPs and the linkage's fits.

Settings (environment, read at each use):

* ``WORKSITE_SOLVER_CACHE``: ``use`` (default: load what is cached, compile nothing), ``compile``
  (also compile the NLPs it misses) or ``off`` (keep and load nothing);
* ``WORKSITE_SOLVER_CACHE_DIR``: where they live (default ``~/.cache/worksite-planner/solvers``).
"""

from __future__ import annotations

import os
from pathlib import Path

CACHE_MODES = ("use", "compile", "off")


class SolverCacheError(RuntimeError):
    """The cache's settings are wrong, or a compile failed; the message says which."""


def cache_mode() -> str:
    mode = os.environ.get("WORKSITE_SOLVER_CACHE", "use").strip().lower()
    if mode not in CACHE_MODES:
        raise SolverCacheError(f"WORKSITE_SOLVER_CACHE={mode!r} is not one of {', '.join(CACHE_MODES)}")
    return mode


def cache_dir() -> Path:
    configured = os.environ.get("WORKSITE_SOLVER_CACHE_DIR", "").strip()
    return Path(configured) if configured else Path.home() / ".cache" / "worksite-planner" / "solvers"
