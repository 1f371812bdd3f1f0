"""The linkage's fits, kept on disk between processes: a fresh process should not pay for them again.

The tip-reach and rack-back fits (:mod:`.bucket_pose`) sample the linkage's own poses, about 12,000
of them through :mod:`.linkage` in Python: 2.2 s per machine model, every process (profiled on the
reference cycle's cold solve: 2.25 s of a 4.8 s solve, against 2.2 s of IPOPT). The numbers depend only
on the machine's parameters and on the code that samples and fits, so they are kept under a hash of
both (the machine's repr, this module's and the fitting modules' source), beside the compiled NLPs
(:mod:`worksite_engine.solver_cache_settings`; ``WORKSITE_SOLVER_CACHE=off`` keeps nothing). A file is
written whole under a temporary name and renamed, so a reader never sees half of one.
"""

from __future__ import annotations

import hashlib
import inspect
import json
import os
import sys
import tempfile
from collections.abc import Callable
from typing import Any

from worksite_engine.solver_cache_settings import cache_dir, cache_mode
from worksite_engine.vehicle.params import MachineParams

# The modules whose code decides the fits' numbers.
FIT_SOURCES = ("worksite_engine.vehicle.bucket_pose", "worksite_engine.vehicle.linkage", __name__)


def _key(name: str, machine: MachineParams) -> str:
    digest = hashlib.sha256(name.encode())
    digest.update(repr(machine).encode())
    for module in FIT_SOURCES:
        digest.update(inspect.getsource(sys.modules[module]).encode())
    return digest.hexdigest()[:32]


def stored_fit(name: str, machine: MachineParams, compute: Callable[[], dict[str, Any]]) -> dict[str, Any]:
    """``compute()``'s JSON document for this machine, from the store if an earlier process kept it."""
    if cache_mode() == "off":
        return compute()
    path = cache_dir() / f"fit_{name}_{_key(name, machine)}.json"
    try:
        return dict(json.loads(path.read_text()))
    except (OSError, ValueError):
        pass
    document = compute()
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile("w", dir=path.parent, delete=False, suffix=".tmp") as handle:
            json.dump(document, handle)
        os.replace(handle.name, path)
    except OSError:  # a read-only or full disk: the fit is still right, only not kept
        pass
    return document
