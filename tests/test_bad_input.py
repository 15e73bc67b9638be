"""Bad input gets a specific DeltatolError that names the bad value and the valid choices."""

from __future__ import annotations

import numpy as np
import pytest

import deltatol
from deltatol import closed_form


def test_unknown_robot_lists_bundled() -> None:
    with pytest.raises(deltatol.UnknownRobotError) as info:
        deltatol.load("delta_revolutee")
    assert "delta_revolute" in str(info.value) and "kuka_kr6" in str(info.value)
    assert info.value.name == "delta_revolutee"


def test_unknown_parameter_lists_valid() -> None:
    with pytest.raises(deltatol.UnknownParameterError) as info:
        deltatol.load("abb_irb2600", d2=0.1)
    assert info.value.name == "d2"
    assert {"d1", "a1", "a2", "a3", "d4", "d6"} <= set(info.value.choices)
    assert "d1" in str(info.value)


@pytest.mark.parametrize("value", [0.0, -0.1, float("nan"), float("inf"), "abc", True, "0.4deg", None])
def test_bad_lengths(value: object) -> None:
    with pytest.raises(deltatol.InvalidParameterError) as info:
        deltatol.load("delta_revolute", upper_arm_1=value)  # type: ignore[arg-type]
    assert info.value.name == "upper_arm_1"


def test_geometry_that_cannot_assemble() -> None:
    # rods far too short to reach the platform from the elbows
    with pytest.raises(deltatol.AssemblyError, match="cannot assemble"):
        deltatol.load("delta_revolute", lower_arm=0.05)


@pytest.mark.parametrize("q", [[0.1, 0.2], [[0.1, 0.2, 0.3, 0.4]], [[[0.1, 0.2, 0.3]]], []])
def test_q_of_the_wrong_shape(delta_revolute: deltatol.Robot, q: object) -> None:
    with pytest.raises(deltatol.ShapeError, match=r"\(3,\) or \(N, 3\)"):
        delta_revolute.fk(q)


def test_q_with_nan_names_the_rows(delta_revolute: deltatol.Robot) -> None:
    q = np.zeros((4, 3))
    q[2, 1] = np.nan
    with pytest.raises(deltatol.NonFiniteError) as info:
        delta_revolute.fk(q)
    assert info.value.rows == [2]


def test_q_outside_limits(delta_revolute: deltatol.Robot) -> None:
    q = np.radians([[10.0, 10.0, 10.0], [10.0, 95.0, 10.0]])
    with pytest.raises(deltatol.JointLimitError) as info:
        delta_revolute.fk(q)
    err = info.value
    assert err.rows == [1] and err.joint == "motor_2"
    assert err.upper == pytest.approx(np.radians(80.0))
    assert "motor_2" in str(err)


def test_unreachable_target(delta_revolute: deltatol.Robot) -> None:
    targets = np.array([[0.0, 0.0, -1.2], [0.0, 0.0, -3.0], [0.05, 0.0, -1.1]])
    sol = delta_revolute.solve_ik(targets)
    assert sol.ok.tolist() == [True, False, True] and sol.reasons[1]
    with pytest.raises(deltatol.UnreachableError) as info:
        delta_revolute.ik(targets)
    assert info.value.rows == [1]


def test_target_reachable_only_outside_the_limits(delta_revolute: deltatol.Robot) -> None:
    # high above: the closed form says the arms would have to point up beyond -40 deg
    target = np.array([[0.0, 0.0, -0.58]])
    q_cf, ok = closed_form.inverse(delta_revolute.closed_form(), target)
    assert ok[0] and np.all(q_cf < np.radians(-40.0))
    sol = delta_revolute.solve_ik(target)
    assert not sol.ok[0] and "limits" in sol.reasons[0]


def test_every_error_is_a_deltatol_error() -> None:
    for cls in (
        deltatol.UnknownRobotError,
        deltatol.UnknownParameterError,
        deltatol.InvalidParameterError,
        deltatol.ShapeError,
        deltatol.NonFiniteError,
        deltatol.JointLimitError,
        deltatol.AssemblyError,
        deltatol.UnreachableError,
        deltatol.ModelError,
        deltatol.UnitError,
    ):
        assert issubclass(cls, deltatol.DeltatolError)


def test_study_sizes_must_be_sensible(delta_revolute: deltatol.Robot) -> None:
    from deltatol.studies import delta_tolerance as dt
    from deltatol.studies import serial_links as sl
    from deltatol.tolerance import ToleranceSpec

    with pytest.raises(deltatol.InvalidParameterError, match=">= 2"):
        dt.motor_grid(delta_revolute, 0)
    arm = deltatol.load("kuka_kr6")
    with pytest.raises(deltatol.InvalidParameterError, match="points"):
        sl.survey_points(arm, 0)
    spec = ToleranceSpec.symmetric({"d1": 1e-4})
    with pytest.raises(deltatol.InvalidParameterError, match="samples"):
        sl.sweep(arm, sl.survey_points(arm, 2), spec, samples=0)
