"""``write_csv_columns`` writes the text a cell-by-cell CSV writer writes (the reference here is
Python's ``csv`` module fed ``repr`` of each float, written in this test), and every float reads
back as the same float64."""

from __future__ import annotations

import csv
import io
import math
from pathlib import Path

import numpy as np
import pytest

from deltatol.io.files import write_csv, write_csv_columns

HARD = [0.1, -0.0, 0.0, 5e-324, 2.2250738585072014e-308, 1e300, -1.7976931348623157e308, 1 / 3, 123456.789e-9]


def _reference(header: list[str], rows: list[list[object]]) -> str:
    """The CSV text, each float as ``repr`` (empty if not finite), by Python's csv module."""
    buffer = io.StringIO(newline="")
    writer = csv.writer(buffer)
    writer.writerow(header)
    for row in rows:
        writer.writerow([(repr(float(v)) if math.isfinite(v) else "") if isinstance(v, float) else v for v in row])
    return buffer.getvalue()


def test_the_same_text_as_the_cells_written_one_by_one(tmp_path: Path) -> None:
    rng = np.random.default_rng(5)
    floats = np.concatenate([np.array(HARD), rng.normal(size=30) * 10.0 ** rng.integers(-12, 12, 30)])
    n = len(floats)
    special = floats.copy()
    special[[1, 4, 7]] = [math.nan, math.inf, -math.inf]
    flags = rng.random(n) > 0.5
    signs = rng.choice([-1, 1], n)
    text = [f'pose {i}, "quoted"' if i % 3 else "" for i in range(n)]
    header = ["value_mm", "special_um", "proven", "sign_a", "reason"]
    out = write_csv_columns(tmp_path / "t.csv", header, [floats, special, flags, signs, text])
    rows = [[float(floats[i]), float(special[i]), bool(flags[i]), int(signs[i]), text[i]] for i in range(n)]
    assert out.read_bytes().decode() == _reference(header, rows)
    write_csv(tmp_path / "rows.csv", header, rows)  # the row writer, for the same floats
    assert (tmp_path / "rows.csv").read_bytes() == out.read_bytes()


def test_every_float_reads_back_as_itself(tmp_path: Path) -> None:
    rng = np.random.default_rng(9)
    values = rng.normal(size=1000) * np.logspace(-300, 300, 1000)
    single = (rng.normal(size=1000) * np.logspace(-30, 30, 1000)).astype(np.float32)  # written as its float64
    write_csv_columns(tmp_path / "t.csv", ["a", "b"], [values, single])
    with (tmp_path / "t.csv").open(newline="") as handle:
        rows = list(csv.reader(handle))[1:]
    got = np.array([[float(a), float(b)] for a, b in rows])
    assert np.array_equal(got[:, 0], values)
    assert np.array_equal(got[:, 1], single.astype(np.float64))


def test_columns_must_match_the_header_and_each_other(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="2 columns for 3 header names"):
        write_csv_columns(tmp_path / "t.csv", ["a", "b", "c"], [np.zeros(2), np.zeros(2)])
    with pytest.raises(ValueError, match="different lengths"):
        write_csv_columns(tmp_path / "t.csv", ["a", "b"], [np.zeros(2), np.zeros(3)])
    assert not (tmp_path / "t.csv").exists()  # nothing written


def test_no_rows(tmp_path: Path) -> None:
    out = write_csv_columns(tmp_path / "t.csv", ["a", "b"], [np.zeros(0), []])
    assert out.read_bytes() == b"a,b\r\n"
