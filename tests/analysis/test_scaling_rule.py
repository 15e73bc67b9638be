"""Dask only where it pays: the size rule as a pure function of estimates (the cluster's start,
the work that stays in this process, the chunks at the cluster's speed-up), and no cluster for
a Delta's Monte Carlo, which stays in this process."""

from __future__ import annotations

import psutil
import pytest

import deltatol
from deltatol.analysis import distributed
from deltatol.analysis.distributed import Work, distribute
from deltatol.tolerance.spec import ToleranceSpec


def _by_hand(chunks: float, stays: float, cores: int) -> bool:
    """The rule written out: this process against MARGIN x (start + stays + chunks / speed-up)."""
    speed = 1.0 + distributed.GAIN_PER_CORE * (cores - 1)
    return chunks + stays > distributed.MARGIN * (distributed.CLUSTER_START_SECONDS + stays + chunks / speed)


@pytest.mark.parametrize(
    ("chunks", "stays", "cores", "expected"),
    [
        (1.0, 0.0, 16, False),  # under the cluster's start
        (100.0, 0.0, 16, True),  # 100 s against 6.6 + 100 / 4 s
        (10.0, 0.0, 16, False),  # 10 s against 1.25 x (6.6 + 2.5) s
        (30.0, 0.0, 16, True),
        (10_000.0, 0.0, 2, False),  # two cores: 1.2x never beats the 1.25 margin
        (0.2, 9.0, 16, False),  # the Delta's Monte Carlo: the work stays, the cluster would idle
        (0.0, 1e6, 64, False),  # nothing for a cluster
        (100.0, 0.0, 1, False),  # one core
    ],
)
def test_rule_decisions(chunks: float, stays: float, cores: int, expected: bool) -> None:
    assert distribute(Work(chunks, stays), None, False, None, cores=cores) is expected
    assert _by_hand(chunks, stays, cores) is expected or chunks == 0.0 or cores == 1


def test_flags_force_the_choice() -> None:
    assert distribute(Work(0.0), 2, False, None) and distribute(Work(0.0), None, False, "tcp://x:1")
    assert not distribute(Work(1e9), None, True, None, cores=64)
    assert distribute(100.0, None, False, None, cores=16)  # seconds alone: all chunks


def test_delta_monte_carlo_stays_and_starts_no_cluster(monkeypatch: pytest.MonkeyPatch) -> None:
    """The issue's case: 15 lengths, 31^3 poses, 10^4 samples; the Monte Carlo is decided in this
    process (its remainder bound), so however many cores, no cluster is started for it."""
    monkeypatch.delenv(distributed.SCHEDULER_VARIABLE, raising=False)
    work = distributed.analysis_work(31**3, 10_000, 15, closed_loop=True)
    assert work.stays > 10 * work.chunks  # the Monte Carlo stays
    for cores in (2, 4, 8, 16, 64):
        assert not distribute(work, None, False, None, cores=cores)
    robot = deltatol.load("delta_revolute")
    spec = ToleranceSpec.symmetric({"upper_arm_1": 30e-6, "lower_arm_1a": 30e-6})
    monkeypatch.setattr(distributed.os, "cpu_count", lambda: 16)
    before = psutil.Process().children(recursive=True)
    with distributed.cluster(robot, spec, work) as chunks:
        assert chunks is None
        assert psutil.Process().children(recursive=True) == before
    # a serial arm's Monte Carlo of the same size is chunks: worth a cluster on 16 cores
    serial = distributed.analysis_work(31**3, 10_000, 15, closed_loop=False)
    assert distribute(serial, None, False, None, cores=16)
