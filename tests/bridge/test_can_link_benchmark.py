"""benchmarks/can_link.py ends at once, with the child's own error, when one of its processes dies."""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

from benchmarks.can_link import supervise

REPO = Path(__file__).resolve().parents[2]


def test_a_child_that_dies_ends_the_run_with_its_error_and_stops_its_partner() -> None:
    waiting = [sys.executable, "-c", "import time; time.sleep(60)"]  # like the sender waiting for "ready"
    dying = [sys.executable, "-c", "raise ImportError('udp_multicast needs msgpack')"]
    start = time.monotonic()
    with pytest.raises(SystemExit, match="(?s)receiver child exited 1: .*udp_multicast needs msgpack"):
        supervise({"receiver": dying, "sender": waiting}, dict(os.environ))
    assert time.monotonic() - start < 10


def test_the_benchmark_exits_non_zero_when_its_receiver_fails(tmp_path: Path) -> None:
    # The receiver cannot write its "ready" file (its folder is missing), so the sender would wait for it forever.
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    command = [sys.executable, "-m", "benchmarks.can_link", "--child", "pair", "--frames", "10",
               "--out", str(tmp_path / "missing")]  # fmt: skip
    done = subprocess.run(command, env=env, capture_output=True, text=True, timeout=60)
    assert done.returncode == 1 and "receiver child exited 1" in done.stderr and "missing" in done.stderr
