"""A robot model: Pinocchio model, loop closures and tool point behind a small API.

``deltatol.load`` builds one from a bundled name or a user's URDF / xacro file, with
parameter overrides giving perturbed (as-built) variants. SI units throughout:
metres for lengths and prismatic joints, radians for revolute joints.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pinocchio as pin

from . import closed_form, rod_platform
from .arrays import as_rows
from .description import Description, describe
from .errors import AssemblyError, JointLimitError, ModelError, ShapeError, UnreachableError
from .loop_solver import LoopSolver, SolveReport
from .structure import (
    LoopClosure,
    actuated_joints,
    build_model,
    constraint_models,
    parse_closures,
    parse_joints,
    tool_frame_id,
)

_LIMIT_SLACK = 1e-9  # [rad or m] rounding allowed at a joint limit


@dataclass(frozen=True)
class Solution:
    """Per-row outcome of a batched solve.

    Attributes:
        value: (N, k) result rows (tool points [m] or joint values); NaN where not ok.
        configuration: (N, nq) full tree configurations; NaN where not ok.
        ok: (N,) True where the row was solved.
        reasons: (N,) why a row failed ("" where ok).
    """

    value: np.ndarray
    configuration: np.ndarray
    ok: np.ndarray
    reasons: list[str] = field(default_factory=list)

    @property
    def failed_rows(self) -> list[int]:
        return np.flatnonzero(~self.ok).tolist()


class Robot:
    """Kinematics of one robot (nominal or as-built) on Pinocchio.

    Args:
        description: the robot description and its parameters.
        overrides: parameter name -> value [m] for a perturbed variant.
        tool_frame: frame whose origin is the tool point.
    """

    def __init__(
        self,
        description: Description,
        overrides: dict[str, float] | None = None,
        tool_frame: str | None = None,
        lock: Mapping[str, float | str] | None = None,
    ) -> None:
        overrides = description.check_overrides(dict(overrides or {}))
        self.description = description
        self.overrides = overrides
        #: joints held at fixed values [rad or m] (removed from the Pinocchio model)
        self.lock: dict[str, float | str] = dict(lock or {})
        self.urdf = description.urdf(overrides)
        built = build_model(self.urdf, self.lock)
        self.model = built.model
        #: continuous joints (unbounded revolute)
        self.continuous = built.continuous
        self.closures: list[LoopClosure] = parse_closures(self.urdf)
        if self.closures and any(j.mimic for j in parse_joints(self.urdf)):
            raise ModelError(
                f"{description.path}: mimic joints in a closed-loop model are not supported "
                "(Pinocchio 4.1's constraint Jacobians are wrong with mimic joints)"
            )
        tool = tool_frame_id(self.model, self.urdf, tool_frame)
        self.actuated: list[str] = actuated_joints(built, self.urdf, tool, bool(self.closures))
        self.constraints = constraint_models(self.model, self.closures)
        self.solver = LoopSolver(self.model, self.constraints, self.actuated, tool)
        self.home = self._assemble_home()
        self._home_mode = self._working_mode(self.home)
        self._warm = self.home.copy()

    # ----------------------------------------------------------------- description
    @property
    def name(self) -> str:
        return self.description.name

    @property
    def parameters(self) -> dict[str, float]:
        """Parameter name -> value [m] of this model (nominal unless overridden)."""
        return self.description.values(self.overrides)

    @property
    def nominal_parameters(self) -> dict[str, float]:
        """Parameter name -> nominal value [m]."""
        return dict(self.description.defaults)

    @property
    def data(self) -> pin.Data:
        return self.solver.data

    @property
    def lower(self) -> np.ndarray:
        """Lower limits of the actuated joints [rad or m]."""
        return self.solver.lower.copy()

    @property
    def upper(self) -> np.ndarray:
        """Upper limits of the actuated joints [rad or m]."""
        return self.solver.upper.copy()

    @property
    def n_actuated(self) -> int:
        return len(self.actuated)

    @property
    def is_closed_loop(self) -> bool:
        return bool(self.constraints)

    def variant(self, **overrides: float) -> Robot:
        """The same robot with further parameter overrides (an as-built variant)."""
        return Robot(self.description, {**self.overrides, **overrides}, self.tool_name, self.lock)

    @property
    def tool_name(self) -> str:
        """Name of the tool frame."""
        return str(self.model.frames[self.solver.tool_frame].name)

    @property
    def rod_platform(self) -> rod_platform.RodPlatform | None:
        """Rod-platform (Delta-type) geometry read from the model's structure, or None (computed once)."""
        return rod_platform.extract(self)

    def closed_form(self) -> closed_form.DeltaGeometry:
        """Closed-form geometry of a Delta-type model (equal rods in each parallelogram), from its structure.

        Raises:
            ClosedFormError: a ModelError naming why the model has none.
        """
        return rod_platform.closed_form_of(self)

    # ----------------------------------------------------------------- checks
    def check_limits(self, q: np.ndarray) -> None:
        """Raise :class:`JointLimitError` naming the rows of ``q`` (N, n) outside the limits."""
        low = q < self.solver.lower - _LIMIT_SLACK
        high = q > self.solver.upper + _LIMIT_SLACK
        bad = low | high
        rows = np.flatnonzero(bad.any(axis=1))
        if rows.size:
            row = int(rows[0])
            j = int(np.flatnonzero(bad[row])[0])
            raise JointLimitError(
                rows.tolist(),
                self.actuated[j],
                float(q[row, j]),
                float(self.solver.lower[j]),
                float(self.solver.upper[j]),
            )

    def _joints(self, q: object, check_limits: bool) -> tuple[np.ndarray, bool]:
        arr, single = as_rows(q, self.n_actuated, "q (actuated joints)")
        if check_limits:
            self.check_limits(arr)
        return arr, single

    # ----------------------------------------------------------------- forward kinematics
    def solve_fk(self, q: object, check_limits: bool = True) -> Solution:
        """Tool points of poses ``q`` (N, n), reported per row (failed rows are NaN)."""
        arr, _ = self._joints(q, check_limits)
        n = arr.shape[0]
        points = np.full((n, 3), np.nan)
        configs = np.full((n, self.model.nq), np.nan)
        ok = np.zeros(n, dtype=bool)
        reasons = [""] * n
        for i, qa in enumerate(arr):
            full, report = self._assemble_at(qa)
            if report.ok:
                points[i] = self.solver.tool(full)
                configs[i] = full
                ok[i] = True
            else:
                reasons[i] = report.reason
        return Solution(points, configs, ok, reasons)

    def fk(self, q: object, check_limits: bool = True) -> np.ndarray:
        """Tool point [m]: ``q`` (n,) -> (3,); ``q`` (N, n) -> (N, 3).

        Raises:
            AssemblyError: the loops cannot close at some rows (all such rows are named).
            JointLimitError: ``q`` outside the joint limits (unless ``check_limits=False``).
        """
        _, single = as_rows(q, self.n_actuated, "q (actuated joints)")
        sol = self.solve_fk(q, check_limits)
        if not sol.ok.all():
            rows = sol.failed_rows
            raise AssemblyError(rows, sol.reasons[rows[0]])
        return sol.value[0] if single else sol.value

    def configurations(self, q: object, check_limits: bool = True) -> np.ndarray:
        """Full tree configurations (N, nq) with the loops closed (for drawing)."""
        sol = self.solve_fk(q, check_limits)
        if not sol.ok.all():
            raise AssemblyError(sol.failed_rows, sol.reasons[sol.failed_rows[0]])
        return sol.configuration

    def jacobian(self, q: object, check_limits: bool = True) -> np.ndarray:
        """d tool point / d actuated joints: ``q`` (n,) -> (3, n); (N, n) -> (N, 3, n)."""
        _, single = as_rows(q, self.n_actuated, "q (actuated joints)")
        full = self.configurations(q, check_limits)
        jac = np.stack([self.solver.loop_jacobian(c)[:3] for c in full])
        return jac[0] if single else jac

    def _assemble_at(self, qa: np.ndarray) -> tuple[np.ndarray, SolveReport]:
        full, report = self.solver.move_actuators(self._warm, qa)
        if not report.ok:  # retry from home before giving up
            full, report = self.solver.move_actuators(self.home, qa)
        if report.ok:
            self._warm = full
        return full, report

    def _assemble_home(self) -> np.ndarray:
        q = pin.neutral(self.model)
        qa = np.clip(0.0, self.solver.lower, self.solver.upper)
        q[self.solver.actuated_idx] = qa
        full, report = self.solver.assemble_from_scratch(q)
        if not report.ok:
            raise AssemblyError(
                [0],
                f"{self.name} cannot assemble at its home pose ({report.reason}); "
                f"check the parameters {self.overrides or '(nominal)'}",
            )
        return full

    # ----------------------------------------------------------------- inverse kinematics
    def solve_ik(self, p: object, q0: object | None = None, check_limits: bool = True) -> Solution:
        """Actuated joints reaching tool points ``p`` (N, 3), reported per row.

        With ``check_limits=False`` a solution outside the joint limits is returned too (to
        see how far a compensation would have to go); ``q0`` is then not limit-checked either.
        """
        targets, _ = as_rows(p, 3, "p (tool points)")
        n = targets.shape[0]
        starts = None
        if q0 is not None:
            starts, _ = as_rows(q0, self.n_actuated, "q0 (initial actuated joints)")
            if starts.shape[0] not in (1, n):
                raise ShapeError("q0 (initial actuated joints)", starts.shape, f"1 or {n} rows, one per target")
        values = np.full((n, self.n_actuated), np.nan)
        configs = np.full((n, self.model.nq), np.nan)
        ok = np.zeros(n, dtype=bool)
        reasons = [""] * n
        home_point = self.solver.tool(self.home)
        for i, target in enumerate(targets):
            # the last solution when it is nearer the target than home is (grids, paths),
            # else home: a long way from the last pose may cross a singular pose
            start = self._warm
            if np.linalg.norm(target - home_point) < np.linalg.norm(target - self.solver.tool(start)):
                start = self.home
            if starts is not None:
                assembled, report = self._assemble_at(starts[min(i, starts.shape[0] - 1)])
                if not report.ok:
                    reasons[i] = f"q0 does not assemble: {report.reason}"
                    continue
                start = assembled
            found, reason = self._reach_within_limits(start, target, check_limits)
            if found is None and start is not self.home:
                found, reason = self._reach_within_limits(self.home, target, check_limits)
            if found is None:
                reasons[i] = reason
                continue
            self._warm = found
            values[i], configs[i], ok[i] = found[self.solver.actuated_idx], found, True
        return Solution(values, configs, ok, reasons)

    def _working_mode(self, full: np.ndarray) -> float:
        """Sign of det of the 3 x 3 closed-loop Jacobian (0 when the robot is not 3-DOF).

        It changes sign only through a singular pose; for a Delta it tells the IK branch
        (elbows out or in, carriage above or below), which FK alone cannot.
        """
        if not self.is_closed_loop or self.n_actuated != 3:
            return 0.0
        return float(np.sign(np.linalg.det(self.solver.loop_jacobian(full)[:3])))

    def _reach_within_limits(
        self, start: np.ndarray, target: np.ndarray, check_limits: bool = True
    ) -> tuple[np.ndarray | None, str]:
        full, report = self.solver.reach(start, target)
        if not report.ok:
            return None, report.reason
        if self._working_mode(full) != self._home_mode:
            return None, "the only solution found is in another working mode (IK branch) than home's"
        if not check_limits:
            return full, ""
        qa = full[self.solver.actuated_idx]
        outside = (qa < self.solver.lower - _LIMIT_SLACK) | (qa > self.solver.upper + _LIMIT_SLACK)
        if outside.any():
            j = int(np.flatnonzero(outside)[0])
            return None, (
                f"solution leaves the joint limits: {self.actuated[j]} = {qa[j]:.6g} "
                f"not in [{self.solver.lower[j]:.6g}, {self.solver.upper[j]:.6g}]"
            )
        return full, ""

    def ik(self, p: object, q0: object | None = None, check_limits: bool = True) -> np.ndarray:
        """Actuated joints that reach tool point ``p`` [m]: (3,) -> (n,); (N, 3) -> (N, n).

        Constrained IK on Pinocchio (loop closures held, tool point on target), started
        from ``q0`` when given, else from the last solved pose.

        Raises:
            UnreachableError: some targets cannot be reached within the joint limits.
        """
        _, single = as_rows(p, 3, "p (tool points)")
        sol = self.solve_ik(p, q0, check_limits)
        if not sol.ok.all():
            rows = sol.failed_rows
            raise UnreachableError(rows, sol.reasons[rows[0]])
        return sol.value[0] if single else sol.value

    def pose(self, q: object, check_limits: bool = True) -> np.ndarray:
        """Tool frame as 4 x 4 homogeneous matrices [m]: ``q`` (n,) -> (4, 4); (N, n) -> (N, 4, 4)."""
        _, single = as_rows(q, self.n_actuated, "q (actuated joints)")
        full = self.configurations(q, check_limits)
        out = np.stack([self.solver.tool_pose(c).homogeneous for c in full])
        return out[0] if single else out

    def solve_ik_pose(self, target: object, q0: object) -> Solution:
        """Joints putting the tool frame on ``target`` (N, 4, 4) from ``q0`` (N, n): 6-D IK, serial arms."""
        poses = np.asarray(target, dtype=float)
        if poses.ndim == 2:
            poses = poses[None]
        if poses.ndim != 3 or poses.shape[1:] != (4, 4):
            raise ShapeError("target (tool poses)", poses.shape, "(4, 4) or (N, 4, 4)")
        starts, _ = as_rows(q0, self.n_actuated, "q0 (initial joints)")
        if starts.shape[0] != poses.shape[0]:
            raise ShapeError("q0 (initial joints)", starts.shape, f"{poses.shape[0]} rows, one per target")
        n = poses.shape[0]
        values = np.full((n, self.n_actuated), np.nan)
        configs = np.full((n, self.model.nq), np.nan)
        ok = np.zeros(n, dtype=bool)
        reasons = [""] * n
        for i in range(n):
            start = self.home.copy()
            start[self.solver.actuated_idx] = starts[i]
            target_se3 = pin.SE3(poses[i, :3, :3], poses[i, :3, 3])
            full, report = self.solver.reach_pose(start, target_se3)
            qa = full[self.solver.actuated_idx]
            outside = (qa < self.solver.lower - _LIMIT_SLACK) | (qa > self.solver.upper + _LIMIT_SLACK)
            if not report.ok:
                reasons[i] = report.reason
            elif outside.any():
                j = int(np.flatnonzero(outside)[0])
                reasons[i] = f"solution leaves the joint limits: {self.actuated[j]} = {qa[j]:.6g}"
            else:
                values[i], configs[i], ok[i] = qa, full, True
        return Solution(values, configs, ok, reasons)

    def __repr__(self) -> str:
        changed = ", ".join(f"{k}={v:g}" for k, v in self.overrides.items())
        return f"Robot({self.name!r}{', ' + changed if changed else ''})"


def load(
    name_or_path: str | Path,
    tool_frame: str | None = None,
    lock: Mapping[str, float | str] | None = None,
    package_paths: Sequence[str | Path] = (),
    **overrides: float,
) -> Robot:
    """Load a bundled robot by name, or a ``.urdf`` / ``.xacro`` file, with overrides [m or rad].

    Args:
        name_or_path: a bundled model's name or a description file.
        tool_frame: the frame whose origin is the tool point (default: ``tool0``, else the
            one end link of a serial chain).
        lock: joint name -> value [rad or m] for joints to hold (a gripper, a second arm).
        package_paths: folders holding ROS packages, for ``$(find pkg)`` in xacros (besides
            ROS_PACKAGE_PATH and AMENT_PREFIX_PATH).
        overrides: parameter name -> value [m or rad].
    """
    return Robot(describe(name_or_path, package_paths), overrides, tool_frame, lock)
