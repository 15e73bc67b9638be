"""Numbers for people: significant digits and the unit that fits the value."""

from __future__ import annotations

import pytest

from deltatol._format import fixed, length, seconds, significant


@pytest.mark.parametrize(
    ("value", "text"),
    [
        (8.808515668e-6, "8.81 um"),  # the Table 1 difference of the 10 um row
        (1.1428541e-3, "1.14 mm"),
        (0.2e-3, "200 um"),
        (6.9e-9, "6.90 nm"),
        (1.3684066, "1.37 m"),
        (-2.5e-5, "-25.0 um"),
        (6.7e-16, "6.7e-16 m"),  # below a picometre: numerically zero, shown as such
        (0.0, "0 m"),
        (float("nan"), "n/a"),
    ],
)
def test_length(value: float, text: str) -> None:
    assert length(value) == text


def test_significant_fixed_and_seconds() -> None:
    assert [significant(v) for v in (1142.854, 8.8085, 0.070312, 0.0)] == ["1143", "8.81", "0.0703", "0"]
    assert fixed(-0.0001, 2, "mm") == "0.00 mm" and fixed(114.28286, 2, "um") == "114.28 um"
    assert [seconds(v) for v in (0.273, 26.2, 130.6)] == ["0.27 s", "26 s", "2 min 11 s"]
