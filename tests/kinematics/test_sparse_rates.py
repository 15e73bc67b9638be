"""The rod-platform rates from few all-parameter probes (``_sparse_rates``) equal the forward
differences of each parameter alone (``_affine_rates``, k + 1 expansions), with 4 expansions
where each geometry entry moves with one parameter (a Delta's six arm lengths), and fall back
to the forward differences where entries move with two."""

from __future__ import annotations

import numpy as np
import pytest

import deltatol
from deltatol.kinematics.rod_platform import rates as rate_module

ARMS = [f"upper_arm_{i}" for i in (1, 2, 3)] + [f"lower_arm_{i}" for i in (1, 2, 3)]
#: a leg's base and platform radii both move its horizontal offset: two per entry there
SHARED = [f"{n}_radius_{i}" for n in ("platform", "base") for i in (1, 2, 3)]


def _counted(monkeypatch: pytest.MonkeyPatch) -> list[int]:
    calls: list[int] = []
    moved = rate_module._moved

    def counted(*args: object) -> object:
        calls.append(1)
        return moved(*args)  # type: ignore[arg-type]

    monkeypatch.setattr(rate_module, "_moved", counted)
    return calls


def test_six_arm_lengths_from_four_expansions(monkeypatch: pytest.MonkeyPatch) -> None:
    robot = deltatol.load("delta_revolute")
    geom = robot.rod_platform
    assert geom is not None
    calls = _counted(monkeypatch)
    sparse = rate_module._sparse_rates(robot, geom, ARMS)
    assert sparse is not None and len(calls) == 4
    forward = rate_module._affine_rates(robot, geom, ARMS)
    assert forward is not None and len(calls) == 4 + len(ARMS) + 1
    a = np.array([sparse[n][0] for n in ARMS]).T
    b = np.array([forward[n][0] for n in ARMS]).T
    assert np.array_equal(a != 0, b != 0) and (b != 0).any()
    assert np.abs(a - b).max() < 1e-11 * np.abs(b).max()


def test_entries_moved_by_two_parameters_fall_back(monkeypatch: pytest.MonkeyPatch) -> None:
    robot = deltatol.load("delta_revolute")
    geom = robot.rod_platform
    assert geom is not None
    forward = rate_module._affine_rates(robot, geom, SHARED)
    assert forward is not None
    b = np.array([forward[n][0] for n in SHARED]).T
    assert ((b != 0).sum(axis=1) == 2).any()  # the premise: some entry moves with two of them
    calls = _counted(monkeypatch)
    assert rate_module._sparse_rates(robot, geom, SHARED) is None  # 3 probes: no one-parameter fit
    assert len(calls) == 3
    robot.rod_platform_cache.pop("parameter_rates", None)
    rates = rate_module.parameter_rates(robot, SHARED).matrix
    assert np.abs(rates - b).max() < 1e-11 * np.abs(b).max()
