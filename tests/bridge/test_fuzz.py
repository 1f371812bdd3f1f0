"""A smaller seeded fuzz of the vehicle's pure protocol (the 100,000-frame run is benchmarks/can_fuzz.py)."""

from __future__ import annotations

import pytest

from worksite_engine.bridge.fuzz import fuzz_vehicle
from worksite_engine.bridge.transfer_codes import ResultCode


@pytest.mark.parametrize("seed", [11, 12])
def test_random_and_mutated_frames_never_crash_the_vehicle_and_every_refusal_is_answered(seed: int) -> None:
    report = fuzz_vehicle(seed, 6000)
    assert report.crashes == 0, report.first_crash
    assert report.unanswered_refusals == 0
    assert report.mutated_frames > 1000 and report.random_frames > 1000
    # It reached behind the integrity checks: plans taken, refused for each reason, setpoints acted on, restarts.
    assert report.plans_accepted > 10 and report.setpoints_acted > 0 and report.restarts > 0
    for code in (ResultCode.BAD_AUTH, ResultCode.BAD_FRAME, ResultCode.WRONG_SOURCE, ResultCode.BAD_COMMAND):
        assert report.results_by_code.get(code, 0) > 0, code


def test_the_fuzz_is_deterministic() -> None:
    assert fuzz_vehicle(3, 1500) == fuzz_vehicle(3, 1500)
