"""The linkage's fits kept on disk: a later process reads the numbers an earlier one fitted, exactly."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from worksite_engine.vehicle.linkage_fit_store import stored_fit
from worksite_engine.vehicle.params import load_machine

MACHINE = load_machine("reference-midsize")
# A fresh interpreter's fits, printed to full precision (repr): what a later process would solve with.
CHILD = (
    "from worksite_engine.vehicle.bucket_pose import rack_back_limit, tip_reach_polynomial\n"
    "from worksite_engine.vehicle.params import load_machine\n"
    "m = load_machine('reference-midsize')\n"
    "print(repr(tip_reach_polynomial(m).coefficients), repr(rack_back_limit(m).coefficients))\n"
)


def _fits_in_a_new_process(cache: Path, mode: str) -> str:
    env = {"WORKSITE_SOLVER_CACHE_DIR": str(cache), "WORKSITE_SOLVER_CACHE": mode, "PATH": "/usr/bin:/bin"}
    done = subprocess.run([sys.executable, "-c", CHILD], env=env, capture_output=True, text=True, check=True)
    return done.stdout


def test_a_later_process_reads_the_fits_an_earlier_one_made(tmp_path: Path) -> None:
    first = _fits_in_a_new_process(tmp_path, "use")
    kept = sorted(path.name.split("_")[1] for path in tmp_path.glob("fit_*.json"))
    assert kept == ["rack", "tip"]
    assert _fits_in_a_new_process(tmp_path, "use") == first  # read back, to the last digit
    # Fitted afresh with the store off: the same numbers, and nothing written.
    off = tmp_path / "off"
    assert _fits_in_a_new_process(off, "off") == first
    assert not off.exists()


def test_a_stored_fit_is_computed_once_per_key(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("WORKSITE_SOLVER_CACHE_DIR", str(tmp_path))
    monkeypatch.setenv("WORKSITE_SOLVER_CACHE", "use")
    calls: list[int] = []

    def fit() -> dict[str, object]:
        calls.append(1)
        return {"coefficients": [0.1, 1 / 3]}

    assert stored_fit("probe", MACHINE, fit) == {"coefficients": [0.1, 1 / 3]}
    assert stored_fit("probe", MACHINE, fit) == {"coefficients": [0.1, 1 / 3]}
    assert len(calls) == 1
    assert stored_fit("probe", load_machine("large-30t"), fit) and len(calls) == 2  # another machine, another key
