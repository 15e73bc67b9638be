"""Every analysis is estimated before it runs: chunked to fit a (small, artificial) memory
limit with the same result, or refused with its estimate and what to change."""

from __future__ import annotations

import numpy as np
import pytest

import deltatol
from deltatol import limits
from deltatol.analysis import engine
from deltatol.errors import TooLargeError
from deltatol.limits import Estimate, plan_chunks
from deltatol.tolerance.spec import ToleranceSpec

ARMS = [f"upper_arm_{i}" for i in (1, 2, 3)] + [f"lower_arm_{i}" for i in (1, 2, 3)]


def _estimate(held: float, per_unit: float, units: int = 1000, chunk: int = 4096) -> Estimate:
    return Estimate("a test job", units, held, per_unit, chunk, 1.0)


def test_plan_chunks_keeps_fits_shrinks_and_refuses(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(limits, "MEMORY_LIMIT", 10_000)
    assert plan_chunks(_estimate(1_000, 5.0), "advice") == 1000  # 6,000 bytes fit: one chunk of all
    assert plan_chunks(_estimate(1_000, 100.0), "advice") == 90  # (10,000 - 1,000) / 100
    with pytest.raises(TooLargeError) as refused:
        plan_chunks(_estimate(9_950, 100.0), "use fewer poses")
    message = str(refused.value)
    assert "a test job" in message and "use fewer poses" in message and "MEMORY_LIMIT" in message
    assert refused.value.estimate == 10_050 and refused.value.limit == 10_000


def test_analysis_is_chunked_to_the_limit_with_the_same_result(monkeypatch: pytest.MonkeyPatch) -> None:
    robot = deltatol.load("delta_revolute")
    q = np.random.default_rng(3).uniform(robot.lower, robot.upper, size=(300, 3))
    spec = ToleranceSpec.symmetric({n: 50e-6 for n in ARMS})
    whole = engine.analyze(robot, spec, q)
    assert whole.estimate is not None and whole.estimate.peak < 64 * 2**20
    calls: list[int] = []
    original = engine.worst_case

    def counted(model: object, qs: np.ndarray, *args: object, **kwargs: object) -> object:
        calls.append(len(qs))
        return original(model, qs, *args, **kwargs)  # type: ignore[arg-type]

    monkeypatch.setattr(engine, "worst_case", counted)
    # room for the held arrays and about 70 poses' working arrays
    monkeypatch.setattr(limits, "MEMORY_LIMIT", int(whole.estimate.held + 70.5 * whole.estimate.per_unit))
    chunked = engine.analyze(robot, spec, q)
    assert len(calls) == 5 and max(calls) == 70  # 300 poses in 70s
    for name in ("error", "signs", "proven", "upper_bound"):
        assert np.array_equal(getattr(chunked.worst, name), getattr(whole.worst, name), equal_nan=True)


def test_analysis_too_large_for_the_limit_is_refused_with_its_estimate(monkeypatch: pytest.MonkeyPatch) -> None:
    robot = deltatol.load("delta_revolute")
    q = np.random.default_rng(3).uniform(robot.lower, robot.upper, size=(300, 3))
    spec = ToleranceSpec.symmetric({n: 50e-6 for n in ARMS})
    # over the robot's own row checks (161 kB), under the 300 poses' results alone (240 kB)
    monkeypatch.setattr(limits, "MEMORY_LIMIT", 200_000)
    with pytest.raises(TooLargeError) as refused:
        engine.analyze(robot, spec, q)
    message = str(refused.value)
    assert "an analysis of 300 poses, 6 parameters" in message
    assert "fewer poses" in message and "deltatol.limits.MEMORY_LIMIT" in message
    assert refused.value.limit == 200_000 and refused.value.estimate > 200_000


def test_monte_carlo_chunk_shrinks_to_the_limit_with_the_same_result(monkeypatch: pytest.MonkeyPatch) -> None:
    """A limit under the default Monte Carlo chunk (2*10^6 cases, about 420 MB for 6 lengths) but
    over the analysis's other arrays: fewer (pose, sample) cases at once, the same probabilities."""
    robot = deltatol.load("delta_revolute")
    q = np.random.default_rng(4).uniform(robot.lower, robot.upper, size=(200, 3))
    spec = ToleranceSpec.symmetric({n: 50e-6 for n in ARMS})
    whole = engine.analyze(robot, spec, q, requirement=150e-6, samples=500)
    chunks: list[int] = []
    original = engine.probability

    def recorded(*args: object, **kwargs: object) -> object:
        chunks.append(int(kwargs["chunk"]))  # type: ignore[call-overload]
        return original(*args, **kwargs)  # type: ignore[arg-type]

    monkeypatch.setattr(engine, "probability", recorded)
    small = engine.analysis_estimate(200, 6, 500, True, cases=500)
    monkeypatch.setattr(limits, "MEMORY_LIMIT", int(small.peak + 40_000 * 8 * 26))  # about 40,000 cases
    chunked = engine.analyze(robot, spec, q, requirement=150e-6, samples=500)
    assert chunks and 500 <= chunks[0] < 100_000  # 200 x 500 cases would be one chunk unlimited
    assert whole.probability is not None and chunked.probability is not None
    assert np.array_equal(chunked.probability.p_within, whole.probability.p_within, equal_nan=True)
    assert np.array_equal(chunked.probability.samples, whole.probability.samples)
