"""The stored trajectory's rounding: float32-level precision, everything else untouched."""

from __future__ import annotations

import json
import math

from hypothesis import given
from hypothesis import strategies as st

from worksite_engine.trajectory_files import STORED_SIGNIFICANT_DIGITS, rounded_columns

finite = st.floats(allow_nan=False, allow_infinity=False, min_value=-1e12, max_value=1e12)


@given(st.lists(finite, min_size=1, max_size=50))
def test_rounding_keeps_the_value_to_its_significant_digits(values: list[float]) -> None:
    rounded = rounded_columns({"x_m": values})["x_m"]
    for original, kept in zip(values, rounded, strict=True):
        assert math.isclose(kept, original, rel_tol=0.5 * 10 ** (1 - STORED_SIGNIFICANT_DIGITS), abs_tol=1e-300)
        digits = json.dumps(kept).lstrip("-").split("e")[0].replace(".", "").strip("0")
        assert len(digits) <= STORED_SIGNIFICANT_DIGITS


def test_text_and_integers_are_unchanged() -> None:
    columns = {"stage": ["reverse", "forward"], "gear": [1, 2], "t_s": [0.0, 0.1234567891]}
    rounded = rounded_columns(columns)
    assert rounded["stage"] == ["reverse", "forward"] and rounded["gear"] == [1, 2]
    assert rounded["t_s"] == [0.0, 0.1234568]
