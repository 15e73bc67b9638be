"""Kinematics of a Pinocchio model with loop closures: assembly, tool point, Jacobians, IK.

Pure math on a Pinocchio model (no I/O). A configuration ``q`` is the full tree
configuration (every joint, actuated and passive); the model must have ``nq == nv``
(revolute and prismatic joints). With no closures the same code serves serial arms.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from scipy.linalg import lapack

from deltatol.errors import ModelError

_RESIDUAL_TOL = 1e-12  # [m] closure / target residual accepted as solved
_POLISHED_TOL = 1e-14  # [m] Newton goes on to this residual while it still improves
_MAX_NEWTON = 30
_MAX_PASSIVE_STEP = 0.3  # [rad] largest predicted passive-joint change of one continuation step
_CORRECTION_FLOOR = 1e-4  # [rad] Newton correction always allowed in one continuation step
_MAX_JOINT_STEP = 0.05  # [rad or m] largest joint change of one stacked IK Newton step
_NEAR_PASSIVE_CHANGE = 0.05  # [rad or m] largest passive change of an assembly from a nearby start
_MAX_HALVINGS = 10  # a continuation step is halved at most this often (1/1024 of it, near singular poses)


def _norm(x: np.ndarray) -> float:
    """``np.linalg.norm`` of a real vector, the same bits (it is ``sqrt(x . x)``) in a quarter of the time."""
    return math.sqrt(float(x.dot(x)))


def _solve(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``a^-1 b`` by LAPACK's dgesv (a third of numpy.linalg.solve's overhead on 15 x 15 systems).

    Raises numpy.linalg.LinAlgError for a singular ``a``, like numpy.
    """
    _, _, x, info = lapack.dgesv(a, b)
    if info != 0:
        raise np.linalg.LinAlgError("singular matrix")
    solution: np.ndarray = x
    return solution


solve_linear = _solve


@dataclass(frozen=True)
class SolveReport:
    """Outcome of one solve: ``ok`` and, when not, the reason."""

    ok: bool
    reason: str = ""
    iterations: int = 0


class LoopSolver:
    """Closed-loop kinematics of ``model`` with ``constraints`` and a tool frame.

    Args:
        model: Pinocchio model (``nq == nv``).
        constraints: anchor-constraint models (point or frame) of the loop closures.
        actuated: names of the actuated joints.
        tool_frame: name of the frame whose origin is the tool point.
    """

    def __init__(
        self,
        model: pin.Model,
        constraints: list[object],
        actuated: list[str],
        tool_frame: int | str,
    ) -> None:
        if model.nq != model.nv:
            raise ModelError(
                f"model {model.name!r} has nq={model.nq} != nv={model.nv}; deltatol supports "
                "revolute and prismatic joints only (no continuous, spherical or floating joints)"
            )
        if isinstance(tool_frame, str):
            if not model.existFrame(tool_frame):
                raise ModelError(f"model {model.name!r} has no frame {tool_frame!r}")
            tool_frame = model.getFrameId(tool_frame)
        self.model = model
        self.data = model.createData()
        self.constraints = constraints
        self.constraint_datas = [c.createData() for c in constraints]  # type: ignore[attr-defined]
        self._stacked = self._stacked_jacobian(constraints)
        self.tool_frame = int(tool_frame)
        self._closure_cache: tuple[bytes, tuple[np.ndarray, np.ndarray] | None] = (b"", None)
        names = list(model.names)
        for name in actuated:
            if name not in names:
                raise ModelError(f"actuated joint {name!r} is not a joint of {model.name!r}")
        self.actuated_idx = np.array([model.joints[names.index(n)].idx_v for n in actuated], dtype=int)
        passive = np.ones(model.nv, dtype=bool)
        passive[self.actuated_idx] = False
        self.passive_idx = np.flatnonzero(passive)
        self._sizes = [int(c.residualSize()) for c in constraints]  # type: ignore[attr-defined]
        self.n_rows = sum(self._sizes)
        if constraints and self.n_rows != self.passive_idx.size:
            raise ModelError(
                f"{model.name!r}: {self.n_rows} closure equations for {self.passive_idx.size} passive "
                "joints; deltatol needs a square closure system (no redundant or missing closures)"
            )
        kinds = [model.joints[names.index(n)].shortname() for n in actuated]
        #: True for each prismatic actuated joint (its unit is m, else rad)
        self.prismatic = np.array(["JointModelP" in k for k in kinds])
        #: largest actuator step of one continuation step [rad or m]
        self.max_step = np.where(self.prismatic, 0.02, 0.1)
        self.lower = model.lowerPositionLimit[self.actuated_idx].copy()
        self.upper = model.upperPositionLimit[self.actuated_idx].copy()

    # ----------------------------------------------------------------- evaluations
    def closure(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Closure residual (n_rows,) [m] and its Jacobian (n_rows, nv); runs forward kinematics.

        The last evaluation is kept: continuation asks again for the point it ended on.
        """
        key = q.tobytes()  # the same bits; cheaper than np.array_equal on every call
        cached_key, cached = self._closure_cache
        if cached is not None and key == cached_key:
            return cached
        pin.computeJointJacobians(self.model, self.data, q)
        result = self._closure_after_fk()
        self._closure_cache = (key, result)
        return result

    def _stacked_jacobian(self, constraints: list[object]) -> tuple[object, object] | None:
        """Pinocchio's generic constraint vectors for one ``getConstraintsJacobian`` call over all
        closures (a third of the time of one ``jacobian`` call per closure), with
        ``constraint_datas`` made the generic datas' own (``calc`` on them updates what that call
        reads). None where Pinocchio cannot stack these closures (the per-closure calls are used)."""
        if not constraints:
            return None
        try:
            models = pin.StdVec_ConstraintModel()
            datas = pin.StdVec_ConstraintData()
            for c in constraints:
                models.append(pin.ConstraintModel(c))
            for c in models:
                datas.append(c.createData())
            own = [d.extract() for d in datas]
            q = pin.neutral(self.model)
            pin.computeJointJacobians(self.model, self.data, q)
            rows = []
            for cm, cd in zip(constraints, own, strict=True):
                cm.calc(self.model, self.data, cd)  # type: ignore[attr-defined]
                rows.append(cm.jacobian(self.model, self.data, cd))  # type: ignore[attr-defined]
            stacked = pin.getConstraintsJacobian(self.model, self.data, models, datas)
            if not np.array_equal(stacked, np.vstack(rows)):
                return None
        except (ArithmeticError, RuntimeError, TypeError, ValueError):
            return None
        self.constraint_datas = own
        return models, datas

    def _closure_after_fk(self) -> tuple[np.ndarray, np.ndarray]:
        if not self.constraints:
            return np.zeros(0), np.zeros((0, self.model.nv))
        r = np.empty(self.n_rows)
        row = 0
        if self._stacked is not None:
            for cm, cd, size in zip(self.constraints, self.constraint_datas, self._sizes, strict=True):
                cm.calc(self.model, self.data, cd)  # type: ignore[attr-defined]
                r[row : row + size] = cd.constraint_position_error
                row += size
            return r, pin.getConstraintsJacobian(self.model, self.data, *self._stacked)
        jac = np.empty((self.n_rows, self.model.nv))
        for cm, cd, size in zip(self.constraints, self.constraint_datas, self._sizes, strict=True):
            cm.calc(self.model, self.data, cd)  # type: ignore[attr-defined]
            r[row : row + size] = cd.constraint_position_error
            jac[row : row + size] = cm.jacobian(self.model, self.data, cd)  # type: ignore[attr-defined]
            row += size
        return r, jac

    def tool(self, q: np.ndarray) -> np.ndarray:
        """Tool point (3,) [m] at configuration ``q``."""
        pin.forwardKinematics(self.model, self.data, q)
        out: np.ndarray = pin.updateFramePlacement(self.model, self.data, self.tool_frame).translation.copy()
        return out

    def _tool_after_fk(self) -> tuple[np.ndarray, np.ndarray]:
        """Tool placement and its 6 x nv frame Jacobian (LOCAL_WORLD_ALIGNED) after FK."""
        placement = pin.updateFramePlacement(self.model, self.data, self.tool_frame)
        jac = pin.getFrameJacobian(self.model, self.data, self.tool_frame, pin.LOCAL_WORLD_ALIGNED)
        return placement.translation.copy(), jac

    def tool_placement(self, q: np.ndarray) -> pin.SE3:
        """Tool frame placement at ``q`` (a view into ``data``, valid until the next evaluation)."""
        pin.forwardKinematics(self.model, self.data, q)
        return pin.updateFramePlacement(self.model, self.data, self.tool_frame)

    def tool_pose(self, q: np.ndarray) -> pin.SE3:
        """Tool frame placement in the world at configuration ``q``."""
        pin.forwardKinematics(self.model, self.data, q)
        return pin.updateFramePlacement(self.model, self.data, self.tool_frame).copy()

    def loop_jacobian(self, q: np.ndarray) -> np.ndarray:
        """Closed-loop Jacobian (6, n_actuated) of the tool frame at an assembled ``q``.

        ``J = Jf_a - Jf_p Jc_p^-1 Jc_a``: rows 0-2 linear [m per joint unit], rows 3-5
        angular [rad per joint unit], world-aligned.
        """
        pin.computeJointJacobians(self.model, self.data, q)
        _, jc = self._closure_after_fk()
        _, jf = self._tool_after_fk()
        ja = jf[:, self.actuated_idx]
        if not self.constraints:
            return ja.copy()
        jc_p = jc[:, self.passive_idx]
        jc_a = jc[:, self.actuated_idx]
        out: np.ndarray = ja - jf[:, self.passive_idx] @ _solve(jc_p, jc_a)
        return out

    # ----------------------------------------------------------------- assembly
    def assemble(self, q: np.ndarray) -> tuple[np.ndarray, SolveReport]:
        """Newton on the passive joints from ``q`` (actuated joints held). Returns a copy."""
        q = q.copy()
        if not self.constraints:
            return q, SolveReport(True)
        r, jc = self.closure(q)
        norm = _norm(r)
        for it in range(_MAX_NEWTON):
            if norm < _POLISHED_TOL:
                return q, SolveReport(True, iterations=it)
            try:
                step = _solve(jc[:, self.passive_idx], r)
            except np.linalg.LinAlgError:
                return q, SolveReport(False, "singular closure Jacobian", it)
            for _ in range(8):  # backtracking: accept a step that lowers the residual
                trial = q.copy()
                trial[self.passive_idx] -= step
                r_new, jc_new = self.closure(trial)
                norm_new = _norm(r_new)
                if norm_new < norm:
                    break
                step *= 0.5
            else:
                if norm < _RESIDUAL_TOL:  # converged to rounding: no step improves further
                    return q, SolveReport(True, iterations=it)
                return q, SolveReport(False, f"Newton stalled at closure residual {norm:.3g} m", it)
            q, r, jc, norm = trial, r_new, jc_new, norm_new
        ok = norm < _RESIDUAL_TOL
        return q, SolveReport(ok, "" if ok else f"no convergence, residual {norm:.3g} m", _MAX_NEWTON)

    def assemble_near(self, q: np.ndarray, largest: float = _NEAR_PASSIVE_CHANGE) -> tuple[np.ndarray, SolveReport]:
        """The assembly at ``q``'s actuated joints from a configuration ``q`` near it: an
        as-built variant at a pose started from the nominal model's assembly at that pose.

        One Newton solve on the passive joints instead of a continuation from the last pose or
        home (the same point; docs/speed.md has the figures). Refused (not ok) when Newton moves a
        passive joint more than ``largest`` [rad or m]: so far from ``q`` it may have reached
        another assembly branch, and the caller solves the pose the usual way. Returns a copy.
        """
        full, report = self.assemble(q)
        if report.ok and self.passive_idx.size:
            moved = float(np.abs(full[self.passive_idx] - q[self.passive_idx]).max())
            if moved > largest:
                return full, SolveReport(
                    False, f"Newton moved a passive joint {moved:.3g} from the start", report.iterations
                )
        return full, report

    def assemble_from_scratch(self, q: np.ndarray, iterations: int = 500) -> tuple[np.ndarray, SolveReport]:
        """Levenberg-Marquardt on the passive joints from an arbitrary (unassembled) ``q``."""
        q = q.copy()
        if not self.constraints:
            return q, SolveReport(True)
        lam = 1e-2
        r, jc = self.closure(q)
        cost = float(r @ r)
        for _ in range(iterations):
            if np.sqrt(cost) < 1e-6:
                return self.assemble(q)
            jp = jc[:, self.passive_idx]
            hess = jp.T @ jp
            grad = jp.T @ r
            step = np.linalg.solve(hess + lam * np.diag(np.diag(hess) + 1e-9), grad)
            trial = q.copy()
            trial[self.passive_idx] -= step
            r_new, jc_new = self.closure(trial)
            cost_new = float(r_new @ r_new)
            if cost_new < cost:
                q, r, jc, cost = trial, r_new, jc_new, cost_new
                lam = max(lam / 3.0, 1e-9)
            else:
                lam *= 4.0
                if lam > 1e9:
                    break
        return q, SolveReport(False, f"no assembly found, closure residual {np.sqrt(cost):.3g} m", iterations)

    def move_actuators(self, q: np.ndarray, qa: np.ndarray, depth: int = 0) -> tuple[np.ndarray, SolveReport]:
        """From an assembled ``q``, drive the actuated joints to ``qa`` keeping the loops closed.

        Continuation: the move is cut into steps of at most ``max_step``; each step takes a
        first-order predictor ``dq_p = -Jc_p^-1 Jc_a dq_a`` and Newton corrections. A step
        whose Newton fails is halved (up to ``_MAX_HALVINGS`` times).
        """
        if not self.constraints:
            out = q.copy()
            out[self.actuated_idx] = qa
            return out, SolveReport(True)
        delta = qa - q[self.actuated_idx]
        # a retry (depth > 0) is of one failed step: cut it in two at least
        n_steps = max(1 if depth == 0 else 2, int(np.ceil((np.abs(delta) / self.max_step).max())))
        current = q.copy()
        for k in range(1, n_steps + 1):
            target = q[self.actuated_idx] + delta * (k / n_steps)
            trial, report = self._predict_correct(current, target)
            if not report.ok:
                if depth >= _MAX_HALVINGS:
                    return current, report
                trial, report = self.move_actuators(current, target, depth + 1)
                if not report.ok:
                    return current, report
            current = trial
        return current, SolveReport(True)

    def _predict_correct(self, q: np.ndarray, qa: np.ndarray) -> tuple[np.ndarray, SolveReport]:
        """One continuation step; rejected when it might have jumped to another assembly.

        The predictor's passive change is at most ``_MAX_PASSIVE_STEP`` and Newton's
        correction at most a quarter of it (plus ``_CORRECTION_FLOOR``): a larger correction
        means Newton left the branch being followed, and the caller halves the step.
        """
        _, jc = self.closure(q)
        dqa = qa - q[self.actuated_idx]
        try:
            dqp = -_solve(jc[:, self.passive_idx], jc[:, self.actuated_idx] @ dqa)
        except np.linalg.LinAlgError:
            return q, SolveReport(False, "singular closure Jacobian")
        predicted_change = float(np.abs(dqp).max()) if dqp.size else 0.0
        if predicted_change > _MAX_PASSIVE_STEP:
            reason = f"passive joints move {predicted_change:.3g} in one step (near a singular pose)"
            return q, SolveReport(False, reason)
        trial = q.copy()
        trial[self.actuated_idx] = qa
        trial[self.passive_idx] += dqp
        corrected, report = self.assemble(trial)
        correction = float(np.abs(corrected - trial).max())
        if report.ok and correction > 0.25 * predicted_change + _CORRECTION_FLOOR:
            return q, SolveReport(False, f"Newton correction {correction:.3g} too large: possible branch jump")
        return corrected, report

    # ----------------------------------------------------------------- inverse kinematics
    def reach(self, q: np.ndarray, target: np.ndarray, max_step: float = 0.3) -> tuple[np.ndarray, SolveReport]:
        """From an assembled ``q``, move the tool point to ``target`` [m] keeping the loops closed.

        Outer Newton on the actuated joints, ``dq_a = J^+ (target - p)`` with the closed-loop
        Jacobian ``J`` (minimum-norm for a redundant arm), each iterate assembled by
        :meth:`move_actuators` and accepted only if it brings the tool closer (steps of at
        most ``max_step`` [rad or m], halved otherwise). It ends with Newton on the stacked
        residual [closures; tool - target] with Jacobian [Jc; Jf] on all joints.
        """
        current = q.copy()
        error = target - self.tool(current)
        norm = _norm(error)
        for _ in range(_MAX_NEWTON):
            if norm < 1e-9:
                break
            jac = self.loop_jacobian(current)[:3]
            step = np.linalg.lstsq(jac, error, rcond=None)[0]
            biggest = float(np.abs(step).max())
            if biggest > max_step:
                step *= max_step / biggest
            for _ in range(8):
                trial, report = self.move_actuators(current, current[self.actuated_idx] + step)
                if report.ok:
                    error_new = target - self.tool(trial)
                    norm_new = _norm(error_new)
                    if norm_new < norm:
                        break
                step *= 0.5
            else:
                return current, SolveReport(False, f"no step brings the tool closer: {norm:.3g} m from the target")
            current, error, norm = trial, error_new, norm_new
        else:
            return current, SolveReport(False, f"no convergence: {norm:.3g} m from the target")
        return self._newton_reach(current, target)

    def _newton_reach(self, q: np.ndarray, goal: np.ndarray) -> tuple[np.ndarray, SolveReport]:
        def evaluate(qq: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
            pin.computeJointJacobians(self.model, self.data, qq)
            rc, jc = self._closure_after_fk()
            p, jf = self._tool_after_fk()
            return np.concatenate([rc, p - goal]), np.vstack([jc, jf[:3]])

        return _damped_newton(q, evaluate, _MAX_JOINT_STEP, _POLISHED_TOL, "residual")

    def reach_pose(self, q: np.ndarray, target: pin.SE3, max_step: float = 0.2) -> tuple[np.ndarray, SolveReport]:
        """6-D IK of a serial model (no closures): tool frame onto ``target`` from ``q``.

        Newton on ``log6(T(q)^-1 T_target)`` with its exact Jacobian ``-Jlog6 J_local`` (steps of
        at most ``max_step`` [rad]), to 1e-12 (m and rad).
        """
        if self.constraints:
            raise ModelError("6-D tool-pose IK is for serial models; a closed-loop Delta has 3 DOF")
        model, data, frame = self.model, self.data, self.tool_frame

        def evaluate(qq: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
            pin.forwardKinematics(model, data, qq)
            offset = pin.updateFramePlacement(model, data, frame).actInv(target)
            jac = pin.computeFrameJacobian(model, data, qq, frame, pin.LOCAL)
            return pin.log6(offset).vector, -pin.Jlog6(offset) @ jac

        return _damped_newton(q, evaluate, max_step, _POLISHED_TOL * 100, "pose error", 2 * _MAX_NEWTON)


Evaluation = Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]]


def _damped_newton(
    q: np.ndarray, evaluate: Evaluation, max_step: float, tolerance: float, what: str, iterations: int = _MAX_NEWTON
) -> tuple[np.ndarray, SolveReport]:
    """Newton on all joints: steps ``J^+ r`` of at most ``max_step``, halved until ``|r|`` drops.

    ``evaluate(q)`` returns the residual and its Jacobian. Stops at ``tolerance``; a stall
    below ``_RESIDUAL_TOL`` still counts as converged (rounding).
    """
    r, jac = evaluate(q)
    norm = _norm(r)
    for it in range(iterations):
        if norm < tolerance:
            return q, SolveReport(True, iterations=it)
        step = _least_squares_step(jac, r)
        biggest = float(np.abs(step).max())
        if biggest > max_step:  # stay in the basin of the current assembly mode or IK branch
            step *= max_step / biggest
        for _ in range(10):
            trial = q - step
            r_new, jac_new = evaluate(trial)
            norm_new = _norm(r_new)
            if norm_new < norm:
                break
            step *= 0.5
        else:
            if norm < _RESIDUAL_TOL:
                return q, SolveReport(True, iterations=it)
            return q, SolveReport(False, f"Newton stalled at {what} {norm:.3g}", it)
        q, r, jac, norm = trial, r_new, jac_new, norm_new
    ok = norm < _RESIDUAL_TOL
    return q, SolveReport(ok, "" if ok else f"no convergence, {what} {norm:.3g}", iterations)


def _least_squares_step(jac: np.ndarray, r: np.ndarray) -> np.ndarray:
    """Newton step ``jac^+ r``: a plain solve when square and regular, minimum-norm otherwise."""
    if jac.shape[0] == jac.shape[1]:
        try:
            return _solve(jac, r)
        except np.linalg.LinAlgError:
            pass
    out: np.ndarray = np.linalg.lstsq(jac, r, rcond=None)[0]
    return out
