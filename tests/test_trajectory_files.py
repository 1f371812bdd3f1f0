"""The stored trajectory's rounding: float32-level precision for signals, positions and everything else untouched."""

from __future__ import annotations

import json
import math

from hypothesis import given
from hypothesis import strategies as st

from worksite_engine.trajectory_files import STORED_SIGNIFICANT_DIGITS, columns_csv, is_position, rounded_columns

finite = st.floats(allow_nan=False, allow_infinity=False, min_value=-1e12, max_value=1e12)


@given(st.lists(finite, min_size=1, max_size=50))
def test_rounding_keeps_the_value_to_its_significant_digits(values: list[float]) -> None:
    rounded = rounded_columns({"speed_m_s": values})["speed_m_s"]
    for original, kept in zip(values, rounded, strict=True):
        assert math.isclose(kept, original, rel_tol=0.5 * 10 ** (1 - STORED_SIGNIFICANT_DIGITS), abs_tol=1e-300)
        digits = json.dumps(kept).lstrip("-").split("e")[0].replace(".", "").strip("0")
        assert len(digits) <= STORED_SIGNIFICANT_DIGITS


def test_text_and_integers_are_unchanged() -> None:
    columns = {"stage": ["reverse", "forward"], "gear": [1, 2], "t_s": [0.0, 0.1234567891]}
    rounded = rounded_columns(columns)
    assert rounded["stage"] == ["reverse", "forward"] and rounded["gear"] == [1, 2]
    assert rounded["t_s"] == [0.0, 0.1234568]


@given(st.lists(finite, min_size=1, max_size=50))
def test_positions_are_stored_and_written_in_full_float64(values: list[float]) -> None:
    # docs/formats.md, "Positions": a UTM northing keeps every bit, in the stored JSON and in the CSV.
    columns = {"x_m": values, "dump_y_m": values, "speed_m_s": values}
    rounded = rounded_columns(columns)
    assert rounded["x_m"] == values and rounded["dump_y_m"] == values
    assert json.loads(json.dumps(rounded))["x_m"] == values
    rows = columns_csv(columns).splitlines()[1:]
    assert [float(row.split(",")[0]) for row in rows] == values
    assert [float(row.split(",")[1]) for row in rows] == values


def test_position_names() -> None:
    assert all(is_position(name) for name in ("x_m", "y_m", "z_m", "dig_x_m", "dump_y_m", "tip_z_m"))
    assert not any(is_position(name) for name in ("lift_cylinder_m", "t_s", "heading_rad", "max_m", "index_m"))
