"""Real python-can buses for the bridge tests: virtual (in-process) and udp_multicast (between processes)."""

from __future__ import annotations

import itertools
import os
import subprocess
import sys
import threading
import time
import uuid
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from tests.bridge.transfer_harness import KEY, VEHICLE
from worksite_engine.bridge import codec
from worksite_engine.bridge.bus.link import CanLink
from worksite_engine.bridge.bus.settings import BusSettings
from worksite_engine.bridge.bus.vehicle_process import VehicleNode
from worksite_engine.bridge.errors import FrameError
from worksite_engine.bridge.faults import FaultSettings
from worksite_engine.bridge.telemetry import TelemetryAssembler

REPO = Path(__file__).resolve().parents[2]
_groups = itertools.count(1)


def virtual_settings() -> BusSettings:
    return BusSettings("virtual", f"test-{uuid.uuid4().hex[:8]}")


def multicast_settings() -> BusSettings:
    # A group of its own per test run, so parallel runs never hear each other (239/8 is site-local).
    return BusSettings("udp_multicast", f"239.{os.getpid() % 250}.{next(_groups) % 250}.{(os.getpid() >> 8) % 250 + 1}")


def write_key(folder: Path) -> Path:
    path = folder / "vehicle.key"
    path.write_text(KEY.hex() + "\n")
    return path


@contextmanager
def vehicle_thread(
    settings: BusSettings,
    state_path: Path,
    faults: FaultSettings | None = None,
    stream_timeout_s: float = 0.3,
    key: bytes = KEY,
) -> Iterator[VehicleNode]:
    link = CanLink(settings, faults=faults)
    node = VehicleNode(link, VEHICLE, key, state_path, stream_timeout_s=stream_timeout_s)
    thread = threading.Thread(target=node.run, daemon=True)
    thread.start()
    node.wait_claimed()
    try:
        yield node
    finally:
        node.stop()
        thread.join(5)
        link.close()


def start_vehicle_process(settings: BusSettings, key_file: Path, *extra: str) -> subprocess.Popen[str]:
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    return subprocess.Popen(
        [sys.executable, "-m", "backend.cli", "vehicle", "--bus", settings.label, "--vehicle-id", str(VEHICLE),
         "--key-file", str(key_file), *extra],
        env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip


def wait_until_up(process: subprocess.Popen[str], timeout_s: float = 60.0) -> None:
    """Until ``worksite vehicle`` prints its start line (its node is made; it claims its address next).

    A fixed sleep was too short on a loaded machine: start-up took over 20 s at load average 19.
    """
    assert process.stdout is not None
    ready = threading.Event()
    threading.Thread(target=lambda: (process.stdout.readline(), ready.set()), daemon=True).start()  # type: ignore[union-attr]
    assert ready.wait(timeout_s), f"the vehicle process printed nothing in {timeout_s} s"


def listen_telemetry(link: CanLink, seconds: float) -> TelemetryAssembler:
    """The telemetry heard on ``link`` for ``seconds`` (frames that fail their checks are dropped)."""
    heard = TelemetryAssembler()
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        frame = link.recv(0.01)
        if frame is not None:
            try:
                heard.on_decoded(codec.decode(frame))
            except FrameError:
                pass
    return heard
