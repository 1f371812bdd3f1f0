"""A disk cache of compiled NLP functions, so a fresh process need not rebuild what an earlier one built.

Building the six-stage cycle's NLP costs about 1.4 s a process, three quarters of it CasADi
expanding the problem to scalar expressions and generating its Hessian. Those functions depend
only on the problem's structure, so they are generated as C once, compiled with the system's C
compiler into a shared library, and kept under a hash of the NLP itself (its serialized
expression graph, which holds the model, the mesh and every bound's place) and the CasADi
version. A later process builds only the expression graph (about 0.1 s), finds the library, and
hands it to IPOPT: any change to the physics or the transcription changes the hash, so a stale
library is never used.

Compiling is slow (about 40 s of CPU for the cycle at ``-O0``; ``-O1`` took 4 min and gained
nothing that matters, since IPOPT's linear algebra, not the function evaluations, dominates), so
it is never done per job: ``worksite compile-solvers`` fills the cache for the shipped scenarios,
and ``WORKSITE_SOLVER_CACHE=compile`` makes any build compile what it misses. Settings:
:mod:`worksite_engine.solver_cache_settings`.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import subprocess
import tempfile
from pathlib import Path
from typing import Any

import casadi as ca

from worksite_engine.solver_cache_settings import SolverCacheError, cache_dir, cache_mode

COMPILE_FLAGS = ("-O0", "-fPIC", "-shared")
COMPILE_TIMEOUT_S = 900.0


def nlp_key(nlp: dict[str, Any]) -> str:
    """A hash of the NLP's expression graph and the CasADi version that will generate its code."""
    graph = ca.Function("nlp", [nlp["x"], nlp["p"]], [nlp["f"], nlp["g"]])
    digest = hashlib.sha256(str(ca.CasadiMeta.version()).encode())
    digest.update(graph.serialize().encode())
    return digest.hexdigest()[:32]


def cached_library(key: str) -> Path | None:
    """The compiled library for ``key``, if the cache is in use and holds it."""
    if cache_mode() == "off":
        return None
    path = cache_dir() / f"nlp_{key}.so"
    return path if path.is_file() else None


def compile_library(key: str, solver: ca.Function) -> Path:
    """Generate ``solver``'s NLP functions as C and compile them into the cache; the library's path.

    Written under a temporary name and renamed into place, so a reader never sees half a library.
    """
    compiler = shutil.which(os.environ.get("CC", "gcc"))
    if compiler is None:
        raise SolverCacheError("no C compiler (gcc or $CC) on PATH; the solver cache cannot compile")
    target = cache_dir()
    target.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(dir=target) as work:
        name = f"nlp_{key}"
        generator = ca.CodeGenerator(name, {"with_header": False})
        generator.add(solver.oracle())  # the NLP itself ("nlp"), which IPOPT's interface looks up first
        for function in solver.get_function():
            generator.add(solver.get_function(function))
        source = Path(generator.generate(work + os.sep))
        library = Path(work) / f"{name}.so"
        try:
            subprocess.run(
                [compiler, *COMPILE_FLAGS, str(source), "-o", str(library)],
                check=True,
                capture_output=True,
                timeout=COMPILE_TIMEOUT_S,
            )
        except (subprocess.CalledProcessError, subprocess.TimeoutExpired) as exc:
            raise SolverCacheError(f"compiling the NLP's functions failed: {exc}") from exc
        final = target / library.name
        os.replace(library, final)
    return final
