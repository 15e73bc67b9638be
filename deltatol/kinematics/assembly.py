"""Assembly of a closed-loop variant on the branch of its nominal model, by continuation in geometry.

A closed-loop mechanism assembles in several ways at the same actuated joints (a Delta's
platform can hang below the elbows or fold over, turned half a turn). Assembling a variant
from an arbitrary configuration (Levenberg-Marquardt from the neutral one) can land on any of
them. Instead, the nominal model is assembled once, and the variant is reached by moving the
geometry: the joint and frame placements of the Pinocchio model are interpolated from the
nominal model's to the variant's (translation linearly, rotation along the geodesic), the loop
closures re-solved by Newton on the passive joints at each step, and a step rejected (halved)
when Newton's correction says it jumped to another assembly. No description is re-expanded:
both models have the same tree, only placements move.

Pure math on Pinocchio models (no I/O).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pinocchio as pin

from deltatol.kinematics.loop_solver import LoopSolver, SolveReport, solve_linear

_FIRST_STEP = 0.125  # fraction of the nominal-to-variant path tried first
_MIN_STEP = 1.0 / 4096  # smallest fraction tried before giving up
_MAX_PREDICTED = 0.05  # [rad or m] largest passive-joint change of one geometry step
_CORRECTION_RATIO = 0.25  # Newton's correction allowed beyond the first-order step, relative
_CORRECTION_FLOOR = 1e-6  # [rad or m] correction always allowed (quadratic term of tiny steps)

ConstraintBuilder = Callable[[pin.Model], list[object]]


def same_structure(a: pin.Model, b: pin.Model) -> bool:
    """True when ``a`` and ``b`` have the same tree (joints, types, axes, frames): only placements differ."""
    if a.njoints != b.njoints or a.nframes != b.nframes or a.nq != b.nq or a.nv != b.nv:
        return False
    if list(a.names) != list(b.names) or [f.name for f in a.frames] != [f.name for f in b.frames]:
        return False
    for ja, jb in zip(a.joints, b.joints, strict=True):
        if ja.shortname() != jb.shortname() or ja.idx_q != jb.idx_q:
            return False
        axis_a, axis_b = getattr(ja, "axis", None), getattr(jb, "axis", None)
        if axis_a is not None and (axis_b is None or not np.allclose(axis_a, axis_b, atol=1e-12)):
            return False
    if list(a.parents) != list(b.parents):
        return False
    return all(fa.parentJoint == fb.parentJoint for fa, fb in zip(a.frames, b.frames, strict=True))


def interpolate_se3(a: pin.SE3, b: pin.SE3, t: float) -> pin.SE3:
    """Placement a fraction ``t`` of the way from ``a`` to ``b``: translation linear, rotation geodesic."""
    translation = (1.0 - t) * a.translation + t * b.translation
    if np.array_equal(a.rotation, b.rotation):  # length parameters move origins only
        return pin.SE3(a.rotation, translation)
    return pin.SE3(a.rotation @ pin.exp3(t * pin.log3(a.rotation.T @ b.rotation)), translation)


class GeometryPath:
    """Models between ``nominal`` and ``variant`` (same structure): ``model_at(t)``, t in [0, 1]."""

    def __init__(self, nominal: pin.Model, variant: pin.Model) -> None:
        self.joints_a = [pin.SE3(p) for p in nominal.jointPlacements]
        self.joints_b = [pin.SE3(p) for p in variant.jointPlacements]
        self.frames_a = [pin.SE3(f.placement) for f in nominal.frames]
        self.frames_b = [pin.SE3(f.placement) for f in variant.frames]
        #: the model moved along the path (a copy of the variant's)
        self.model = pin.Model(variant)
        self._moving_joints = [
            j for j, (a, b) in enumerate(zip(self.joints_a, self.joints_b, strict=True)) if not a.isApprox(b, 0.0)
        ]
        self._moving_frames = [
            f for f, (a, b) in enumerate(zip(self.frames_a, self.frames_b, strict=True)) if not a.isApprox(b, 0.0)
        ]

    def model_at(self, t: float) -> pin.Model:
        """The path's model with placements a fraction ``t`` of the way (modified in place)."""
        for j in self._moving_joints:
            self.model.jointPlacements[j] = interpolate_se3(self.joints_a[j], self.joints_b[j], t)
        for f in self._moving_frames:
            self.model.frames[f].placement = interpolate_se3(self.frames_a[f], self.frames_b[f], t)
        return self.model


def continue_geometry(
    path: GeometryPath,
    q_nominal: np.ndarray,
    build_constraints: ConstraintBuilder,
    actuated: list[str],
    tool_frame: str,
) -> tuple[np.ndarray, SolveReport]:
    """Assembled configuration of ``path``'s variant (t = 1) followed from ``q_nominal`` (assembled at t = 0).

    Actuated joints held. Each step: the first Newton step from the last assembly is the
    predictor (at most ``_MAX_PREDICTED`` on any passive joint), Newton converges, and the step
    is accepted only if Newton's correction beyond the predictor is small against it (else a
    branch jump is possible and the step is halved). The step grows again after successes.
    """
    q = q_nominal.copy()
    t, dt = 0.0, _FIRST_STEP
    steps = 0
    while t < 1.0:
        t_new = min(1.0, t + dt)
        model = path.model_at(t_new)
        solver = LoopSolver(model, build_constraints(model), actuated, tool_frame)
        trial, reason = _guarded_newton(solver, q)
        if trial is None:
            dt *= 0.5
            if dt < _MIN_STEP:
                return q, SolveReport(False, f"geometry continuation stuck at {t:.4f} of the way: {reason}", steps)
            continue
        q, t = trial, t_new
        steps += 1
        dt = min(2.0 * dt, 0.5)
    return q, SolveReport(True, iterations=steps)


def _guarded_newton(solver: LoopSolver, q: np.ndarray) -> tuple[np.ndarray | None, str]:
    r, jc = solver.closure(q)
    try:
        first = -solve_linear(jc[:, solver.passive_idx], r)
    except np.linalg.LinAlgError:
        return None, "singular closure Jacobian"
    size = float(np.max(np.abs(first))) if first.size else 0.0
    if size > _MAX_PREDICTED:
        return None, f"passive joints move {size:.3g} in one step"
    predicted = q.copy()
    predicted[solver.passive_idx] += first
    corrected, report = solver.assemble(predicted)
    if not report.ok:
        return None, report.reason
    correction = float(np.max(np.abs(corrected - predicted)))
    if correction > _CORRECTION_RATIO * size + _CORRECTION_FLOOR:
        return None, f"Newton correction {correction:.3g} against a step of {size:.3g}: possible branch jump"
    return corrected, ""
