"""'Proven' carries the model's inexactness: the as-built description's FK at the reported worst
corners is within the stated bound of the reported worst errors."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

import deltatol
from deltatol.analysis.engine import analyze
from deltatol.tolerance.spec import ToleranceSpec

ANGLES = ["twist_2", "twist_3", "offset_2", "offset_3"]


def test_abb_twists_and_offsets_are_proven_to_within_the_stated_bound() -> None:
    robot = deltatol.load("abb_irb2600")
    spec = ToleranceSpec.parse([f"{n}=0.05deg" for n in ANGLES] + ["a2=50um", "d4=50um"], robot.description)
    q = np.random.default_rng(0).uniform(robot.lower, robot.upper, size=(8, 6))
    found = analyze(robot, spec, q)
    assert found.method["inexact_geometry"]  # the model says its edits are not exact here
    turn = found.worst_rotation
    assert turn is not None
    nominal = robot.solve_fk(found.q)
    differences, turned = [], []
    for i in range(len(found.q)):
        for worst, rotation in ((found.worst, False), (turn, True)):
            deviation = spec.centre + worst.signs[i] * spec.half_width
            built = robot.variant(**{n: robot.parameters[n] + d for n, d in zip(spec.names, deviation, strict=True)})
            sol = built.solve_fk(found.q[i : i + 1])
            if rotation:
                r0 = robot.solver.tool_pose(nominal.configuration[i]).rotation
                r = built.solver.tool_pose(sol.configuration[0]).rotation
                error = float(np.linalg.norm(pin.log3(r @ r0.T)))
            else:
                error = float(np.linalg.norm(sol.value[0] - nominal.value[i]))
            assert worst.proven[i]
            assert abs(worst.error[i] - error) <= worst.within[i]  # the claim holds to within its bound
            assert worst.upper_bound[i] >= error
            (turned if rotation else differences).append(abs(worst.error[i] - error))
    # the bound is not vacuous: a few times the largest difference seen, far below the errors
    assert 0 < max(differences) <= found.worst.within.max() <= 10 * max(differences) + 1e-9
    assert found.worst.within.max() < 0.01 * found.worst.error.min()
    assert turn.within.max() < 0.01 * turn.error.min()  # (the angles agree to rounding here)


def test_exact_edits_claim_exactly() -> None:
    robot = deltatol.load("abb_irb2600")
    spec = ToleranceSpec.parse(["a2=50um", "d4=50um", "twist_2=0.01deg"], robot.description)
    q = np.random.default_rng(1).uniform(robot.lower, robot.upper, size=(4, 6))
    found = analyze(robot, spec, q)
    assert found.method["inexact_geometry"] == []
    assert (found.worst.within == 0).all() and found.worst.proven.all()
