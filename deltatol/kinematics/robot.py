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

from deltatol import _arguments
from deltatol.arrays import as_rows, real_array
from deltatol.description.models import Description, describe
from deltatol.description.structure import (
    LoopClosure,
    actuated_joints,
    build_model,
    constraint_models,
    parse_closures,
    parse_joints,
    tool_frame_id,
)
from deltatol.description.urdf_checks import MAX_COORDINATE, check_urdf
from deltatol.errors import (
    AssemblyError,
    InvalidParameterError,
    JointLimitError,
    ModelError,
    NonFiniteError,
    RotationError,
    ShapeError,
    UnreachableError,
)
from deltatol.kinematics import closed_form, rod_platform
from deltatol.kinematics.assembly import GeometryPath, continue_geometry, rotation_angle, same_structure
from deltatol.kinematics.loop_solver import LoopSolver, SolveReport

_LIMIT_SLACK = 1e-9  # [rad or m] rounding allowed at a joint limit
#: [rad] largest turn of a translational mechanism's tool frame from the nominal model's
#: orientation; more means another assembly branch. A Delta's other assemblies at home turn
#: the platform 117-180 deg (found by Levenberg-Marquardt from 600 random starts), while
#: unequal rods tilt it legitimately: 0.6 deg at home per mm of difference on the revolute
#: Delta, up to 16 deg over its workspace with 10 mm.
MAX_TILT = np.radians(30.0)
_WARM_STEPS = 2.0  # a pose within this many continuation steps of the last solved one may start there
_TRANSLATIONAL_TOL = 1e-9  # [rad per joint unit] angular closed-loop Jacobian taken as zero
_NOMINAL_TILT_TOL = 1e-7  # [rad] turn of an exactly translational model's tool frame taken as rounding
#: directions of the waypoints tried when the straight way fails (times _DETOUR_SIZE of the range)
_DETOURS = np.array(
    [[1.0, -1.0, 0.0, 1.0, -1.0, 0.0], [-1.0, 0.0, 1.0, -1.0, 0.0, 1.0], [0.0, 1.0, -1.0, 0.0, 1.0, -1.0]]
)
_DETOUR_SIZE = 0.15
_SAME_ASSEMBLY_TOL = 1e-6  # [rad or m] two assemblies this close in the passive joints are one
_SUSPECT_FACTOR = 2.0  # a tool frame turned more than this times the home turn is verified
#: [s] rough cost of one row of a batch in this process, by (work, closed loop): a lower estimate,
#: so that the size rule (``limits.TIME_LIMIT``) refuses only calls that would surely run long.
#: A closed loop is assembled by Newton continuation row by row, IK is an iterative solve.
ROW_SECONDS = {
    ("fk", False): 4e-6,
    ("fk", True): 1e-3,
    ("ik", False): 5e-4,
    ("ik", True): 2e-3,
}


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
        overrides: Mapping[str, float | str] | None = None,
        tool_frame: str | None = None,
        lock: Mapping[str, float | str] | None = None,
    ) -> None:
        self.description = description
        #: parameter name -> value [m or rad] of this variant (checked, units applied)
        self.overrides: dict[str, float] = description.check_overrides(dict(overrides or {}))
        #: joints held at fixed values [rad or m] (removed from the Pinocchio model)
        self.lock: dict[str, float | str] = dict(lock or {})
        for key, value in self.overrides.items():
            if abs(value) > MAX_COORDINATE:
                unit = "rad" if description.kind(key) == "angle" else "m"
                raise InvalidParameterError(
                    key, value, f"more than {MAX_COORDINATE:g} {unit} is no robot's dimension (a unit slip?)"
                )
        self.urdf = description.urdf(self.overrides)
        check_urdf(self.urdf, description.path, self.lock)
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
        #: tool-frame rotation every assembly must keep within MAX_TILT (translational
        #: closed-loop mechanisms: the nominal model's at home), else None
        self.reference_rotation: np.ndarray | None = None
        self._nominal: _Nominal | None = None
        self._path: GeometryPath | None = None
        self._translational_variant = False  # the tool frame of this very model keeps its orientation
        self._suspect_tilt = np.inf  # [rad] a turn above this is re-solved through the nominal model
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

    def variant(self, **overrides: float | str) -> Robot:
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

    def _rows(self, values: object, width: int, what: str, work: str) -> tuple[np.ndarray, bool]:
        """``as_rows`` of a batch for ``work`` (``fk`` or ``ik``), its size checked against the
        limits before any solve: per row a result and a configuration, and ``ROW_SECONDS``."""
        row_bytes = 8.0 * (width + 2 * (self.model.nq + 3 + self.n_actuated)) + 64.0
        seconds = ROW_SECONDS[work, bool(self.solver.constraints)]
        label = f"{self.name}'s {'forward' if work == 'fk' else 'inverse'} kinematics of {what}"
        return as_rows(values, width, label, row_bytes=row_bytes, row_seconds=seconds)

    def _joints(self, q: object, check_limits: bool) -> tuple[np.ndarray, bool]:
        arr, single = self._rows(q, self.n_actuated, "q (actuated joints)", "fk")
        if check_limits:
            self.check_limits(arr)
        return arr, single

    # ----------------------------------------------------------------- forward kinematics
    def solve_fk(self, q: object, check_limits: bool = True, near: np.ndarray | None = None) -> Solution:
        """Tool points of poses ``q`` (N, n), reported per row (failed rows are NaN).

        ``near`` (N, nq): configurations close to the answers, such as the nominal robot's at
        the same poses (``nominal.solve_fk(q).configuration``) for an as-built variant of it.
        A closed loop then takes one Newton solve from there (``LoopSolver.assemble_near``,
        its branch checked as usual) instead of a continuation; rows where that is refused,
        or whose ``near`` is NaN, are solved the usual way.
        """
        arr, _ = self._joints(q, check_limits)
        n = arr.shape[0]
        if near is not None:
            near = np.asarray(near, dtype=float)
            if near.shape != (n, self.model.nq):
                raise InvalidParameterError("near", near.shape, f"configurations of shape ({n}, {self.model.nq})")
        points = np.full((n, 3), np.nan)
        configs = np.full((n, self.model.nq), np.nan)
        ok = np.zeros(n, dtype=bool)
        reasons = [""] * n
        for i, qa in enumerate(arr):
            if near is not None and self.solver.constraints and np.isfinite(near[i]).all():
                start = near[i].copy()
                start[self.solver.actuated_idx] = qa
                full, report = self.solver.assemble_near(start)
                if report.ok:
                    report, tool, tilt = self._checked(full)
                    if report.ok and tilt <= self._suspect_tilt:
                        points[i], configs[i], ok[i] = tool, full, True
                        continue
            full, report, tool = self._assemble_at(qa)
            if report.ok:
                points[i] = tool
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
        _, single = self._rows(q, self.n_actuated, "q (actuated joints)", "fk")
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
        _, single = self._rows(q, self.n_actuated, "q (actuated joints)", "fk")
        full = self.configurations(q, check_limits)
        jac = np.stack([self.solver.loop_jacobian(c)[:3] for c in full])
        return jac[0] if single else jac

    def _assemble_at(self, qa: np.ndarray) -> tuple[np.ndarray, SolveReport, np.ndarray]:
        """Assembled configuration at actuated joints ``qa``, its report and the tool point [m].

        Followed from the nearer of the last solved pose and home, then the other. The tool frame of
        a translational mechanism is checked: turned past :data:`MAX_TILT` is another branch;
        turned more than the home assembly is (a variant's tilt grows with the pose, a jump to
        another branch turns it too) and the pose is re-solved on the way that defines the branch:
        the nominal model at ``qa`` (exactly translational, so any turn is a wrong branch), then
        continuation in geometry from it to this model.
        """
        solver = self.solver
        if not solver.constraints:  # a serial arm: nothing to assemble
            full = self.home.copy()
            full[solver.actuated_idx] = qa
            return full, SolveReport(True), solver.tool_placement(full).translation.copy()
        home_qa = self.home[solver.actuated_idx]
        from_warm = float((np.abs(qa - self._warm[solver.actuated_idx]) / solver.max_step).max())
        from_home = float((np.abs(qa - home_qa) / solver.max_step).max())
        # the nearer of the last solved pose (grids, paths) and home: a long way from a random
        # earlier pose passes near more singular poses, where branches meet
        starts = [self._warm, self.home] if from_warm <= max(from_home, _WARM_STEPS) else [self.home, self._warm]
        tool = np.full(3, np.nan)
        for start in starts:
            full, report = solver.move_actuators(start, qa)
            if report.ok:
                report, tool, tilt = self._checked(full)
                if report.ok and tilt > self._suspect_tilt:
                    full, report, tool = self._verified(full, qa)
            if report.ok:
                break
        if not report.ok and self._nominal is not None:
            # the straight way from home can turn back at a fold near a singular pose (unequal
            # rods): the nominal model (translational, its branch passes) at qa, then geometry
            full, report, tool = self._from_nominal(qa, report)
        if report.ok:
            self._warm = full
        return full, report, tool

    def _from_nominal(self, qa: np.ndarray, failed: SolveReport) -> tuple[np.ndarray, SolveReport, np.ndarray]:
        """The assembly at ``qa`` followed from the nominal model's, when the direct way ``failed``.

        Accepted when its tool frame turns no more than a direct answer may without a
        cross-check (else two nearby assemblies cannot be told apart: reported failed).
        """
        full, report = self._via_nominal(qa)
        tool = np.full(3, np.nan)
        if not report.ok:
            return full, SolveReport(False, f"{failed.reason}; from the nominal model: {report.reason}"), tool
        report, tool, tilt = self._checked(full)
        if report.ok and tilt > self._suspect_tilt and not self._translational_variant:
            reason = (
                f"{failed.reason}; the assembly followed from the nominal model is turned "
                f"{np.degrees(tilt):.3g} deg, more than {_SUSPECT_FACTOR:g} times the home turn, with no "
                "second way to confirm it (near a singular pose)"
            )
            return full, SolveReport(False, reason), tool
        return full, report, tool

    def _checked(self, full: np.ndarray) -> tuple[SolveReport, np.ndarray, float]:
        """Report, tool point and tool-frame turn [rad] of an assembled ``full`` (failed on another branch)."""
        placement = self.solver.tool_placement(full)
        ref = self.reference_rotation
        if ref is None:
            return SolveReport(True), placement.translation.copy(), 0.0
        # angle between the rotations from the trace of ref^T R (no log3 on the fast path)
        cos_angle = min(1.0, 0.5 * (float(np.sum(ref * placement.rotation)) - 1.0))
        tilt = float(np.arccos(max(-1.0, cos_angle)))
        reason = self.branch_error(placement.rotation) if tilt > MAX_TILT else ""
        report = SolveReport(False, reason) if reason else SolveReport(True)
        return report, placement.translation.copy(), tilt

    def _verified(self, full: np.ndarray, qa: np.ndarray) -> tuple[np.ndarray, SolveReport, np.ndarray]:
        """A suspiciously turned assembly ``full`` at ``qa`` against the one on the nominal model's branch.

        A variant that is itself translational (it does not turn at home) takes the nominal
        branch's assembly. Otherwise both must agree: they differ near a singular pose, where
        several assemblies lie close together and which one the robot is in depends on its path.
        """
        tool = np.full(3, np.nan)
        alt, report = self._via_nominal(qa)
        if not report.ok:
            return alt, report, tool
        if self._translational_variant:
            report, tool, _ = self._checked(alt)
            return alt, report, tool
        gap = float(np.abs(alt - full).max())
        if gap > _SAME_ASSEMBLY_TOL:
            reason = (
                f"two assemblies {gap:.3g} apart in the passive joints (near a singular pose): the one "
                "followed here and the one followed from the nominal model in geometry"
            )
            return full, SolveReport(False, reason), tool
        report, tool, _ = self._checked(full)
        return full, report, tool

    def _via_nominal(self, qa: np.ndarray) -> tuple[np.ndarray, SolveReport]:
        """Assembly at ``qa`` on the branch of the nominal model: nominal at ``qa``, then geometry continuation."""
        nominal = self._nominal
        assert nominal is not None and nominal.solver is not None
        solver = nominal.solver
        q_home = nominal.home[solver.actuated_idx]
        span = solver.upper - solver.lower
        for waypoint in [None, *_DETOURS[: len(qa)]]:
            # the straight way from home, then ways through a waypoint beside it: the nominal
            # model keeps its orientation exactly, so a turned assembly is a wrong branch for sure
            q_nominal = nominal.home
            report = SolveReport(True)
            if waypoint is not None:
                middle = np.clip(
                    0.5 * (q_home + qa) + _DETOUR_SIZE * span * waypoint[: len(qa)], solver.lower, solver.upper
                )
                q_nominal, report = solver.move_actuators(q_nominal, middle)
            if report.ok:
                q_nominal, report = solver.move_actuators(q_nominal, qa)
            if not report.ok:
                report = SolveReport(False, f"the nominal model does not assemble here: {report.reason}")
                continue
            turned = rotation_angle(nominal.rotation, solver.tool_pose(q_nominal).rotation)
            if turned <= _NOMINAL_TILT_TOL:
                break
            report = SolveReport(
                False,
                f"the nominal model left its assembly branch on the way here (turned {np.degrees(turned):.3g} deg)",
            )
        if not report.ok:
            return q_nominal, report
        if self._path is None:  # this is the nominal model
            return q_nominal, report
        closures = self.closures
        full, report = continue_geometry(
            self._path, q_nominal, lambda m: constraint_models(m, closures), self.actuated, self.tool_name
        )
        if not report.ok:
            return full, report
        return self.solver.assemble(full)

    def branch_error(self, rotation: np.ndarray) -> str:
        """Why a tool-frame ``rotation`` is on another assembly branch ("" when it is not).

        Only for translational closed-loop mechanisms (the nominal model's tool frame keeps its
        orientation, a Delta's platform stays parallel to the base): an assembly turned more than
        :data:`MAX_TILT` from the nominal orientation is another branch (platform folded over).
        """
        ref = self.reference_rotation
        if ref is None:
            return ""
        # cos of the angle between the rotations from the trace of ref^T R
        cos_angle = 0.5 * (float(np.sum(ref * rotation)) - 1.0)
        if cos_angle >= np.cos(MAX_TILT):
            return ""
        angle = np.degrees(rotation_angle(ref, rotation))
        return (
            f"the tool frame is turned {angle:.3g} deg from the nominal model's orientation "
            f"(more than {np.degrees(MAX_TILT):.3g} deg): another assembly branch, not this robot's"
        )

    def _assemble_home(self) -> np.ndarray:
        """Assembly at home (actuated joints at 0, clipped to the limits) on the nominal model's branch.

        A closed-loop variant is reached from the nominal model's home assembly by continuation
        in geometry (:mod:`deltatol.kinematics.assembly`); the nominal model (cached per description) is
        assembled from the neutral configuration.
        """
        q = pin.neutral(self.model)
        qa = np.clip(0.0, self.solver.lower, self.solver.upper)
        q[self.solver.actuated_idx] = qa
        if not self.is_closed_loop:
            return q
        nominal = _nominal_assembly(self.description, self.tool_name, self.lock)
        if nominal is not None and nominal.urdf == self.urdf:
            full, report = self.solver.assemble(nominal.home)
        elif nominal is not None and nominal.matches(self):
            path = GeometryPath(nominal.model, self.model)
            closures = self.closures
            full, report = continue_geometry(
                path,
                nominal.home,
                lambda m: constraint_models(m, closures),
                self.actuated,
                self.tool_name,
            )
            if report.ok:  # the end of the path is this model, up to the interpolation's rounding
                full, report = self.solver.assemble(full)
        else:  # no nominal model of the same structure: assemble from scratch
            full, report = self.solver.assemble_from_scratch(q)
        if report.ok and nominal is not None and nominal.translational:
            self.reference_rotation = nominal.rotation
            self._nominal = nominal
            self._path = None if nominal.urdf == self.urdf else GeometryPath(nominal.model, self.model)
            home_tilt = rotation_angle(nominal.rotation, self.solver.tool_pose(full).rotation)
            self._translational_variant = bool(
                home_tilt < _NOMINAL_TILT_TOL and np.abs(self.solver.loop_jacobian(full)[3:]).max() < _TRANSLATIONAL_TOL
            )
            self._suspect_tilt = _SUSPECT_FACTOR * home_tilt + _NOMINAL_TILT_TOL
            reason = self.branch_error(self.solver.tool_pose(full).rotation)
            if reason:
                report = SolveReport(False, reason)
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
        targets, _ = self._rows(p, 3, "p (tool points)", "ik")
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
                assembled, report, _ = self._assemble_at(starts[min(i, starts.shape[0] - 1)])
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
        branch = self.branch_error(self.solver.tool_pose(full).rotation)
        if branch:
            return None, branch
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
        _, single = self._rows(p, 3, "p (tool points)", "ik")
        sol = self.solve_ik(p, q0, check_limits)
        if not sol.ok.all():
            rows = sol.failed_rows
            raise UnreachableError(rows, sol.reasons[rows[0]])
        return sol.value[0] if single else sol.value

    def pose(self, q: object, check_limits: bool = True) -> np.ndarray:
        """Tool frame as 4 x 4 homogeneous matrices [m]: ``q`` (n,) -> (4, 4); (N, n) -> (N, 4, 4)."""
        _, single = self._rows(q, self.n_actuated, "q (actuated joints)", "fk")
        full = self.configurations(q, check_limits)
        out = np.stack([self.solver.tool_pose(c).homogeneous for c in full])
        return out[0] if single else out

    def solve_ik_pose(self, target: object, q0: object) -> Solution:
        """Joints putting the tool frame on ``target`` (N, 4, 4) from ``q0`` (N, n): 6-D IK, serial arms."""
        poses = _rigid_transforms(target, "target (tool poses)")
        starts, _ = self._rows(q0, self.n_actuated, "q0 (initial joints)", "ik")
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


#: largest |R^T R - I| and |det R - 1| of a target's rotation block taken as rounding
ROTATION_TOLERANCE = 1e-6


def _rigid_transforms(target: object, what: str) -> np.ndarray:
    """``target`` (4, 4) or (N, 4, 4) as (N, 4, 4) homogeneous transforms, checked: finite
    (``NonFiniteError``), last row ``0 0 0 1`` and a rotation block that is orthonormal with
    det +1 (``RotationError``, naming the rows)."""
    poses = real_array(target, what, "(4, 4) or (N, 4, 4)")
    if poses.ndim == 2:
        poses = poses[None]
    if poses.ndim != 3 or poses.shape[1:] != (4, 4) or poses.shape[0] == 0:
        raise ShapeError(what, poses.shape, "(4, 4) or (N, 4, 4)")
    bad = np.flatnonzero(~np.isfinite(poses).all(axis=(1, 2)))
    if bad.size:
        raise NonFiniteError(what, bad.tolist())
    rows = np.flatnonzero(np.abs(poses[:, 3] - [0.0, 0.0, 0.0, 1.0]).max(axis=1) > ROTATION_TOLERANCE)
    if rows.size:
        raise RotationError(what, rows.tolist(), f"the last row is {poses[rows[0], 3].tolist()}, not [0, 0, 0, 1]")
    rot = poses[:, :3, :3]
    gram = np.abs(np.swapaxes(rot, 1, 2) @ rot - np.eye(3)).max(axis=(1, 2))
    det = np.linalg.det(rot)
    rows = np.flatnonzero((gram > ROTATION_TOLERANCE) | (np.abs(det - 1.0) > ROTATION_TOLERANCE))
    if rows.size:
        i = int(rows[0])
        detail = (
            f"the rotation block has det {det[i]:.6g} (a reflection, not a rotation)"
            if gram[i] <= ROTATION_TOLERANCE
            else f"the rotation block is not orthonormal (|R^T R - I| = {gram[i]:.3g}, det {det[i]:.6g})"
        )
        raise RotationError(what, rows.tolist(), detail)
    return poses


@dataclass(frozen=True)
class _Nominal:
    """A description's nominal (default-parameter) model assembled at home: the branch variants follow."""

    urdf: str
    model: pin.Model
    closures: list[LoopClosure]
    actuated: list[str]
    home: np.ndarray
    rotation: np.ndarray  # tool frame at home
    translational: bool  # the tool frame keeps its orientation (closed-loop Jacobian has no angular part)
    solver: LoopSolver | None = None  # on ``model``

    def matches(self, robot: Robot) -> bool:
        """True when ``robot``'s model differs from this one in placements only."""
        return (
            self.closures == robot.closures
            and self.actuated == robot.actuated
            and same_structure(self.model, robot.model)
        )


_NOMINALS: dict[tuple[str, str, str], _Nominal | None] = {}


def _nominal_assembly(description: Description, tool_frame: str, lock: Mapping[str, float | str]) -> _Nominal | None:
    """The nominal model of ``description`` assembled at home (cached); None if it has no closures or fails."""
    urdf = description.urdf({})
    key = (urdf, tool_frame, repr(sorted(lock.items())))
    if key not in _NOMINALS:
        _NOMINALS[key] = _build_nominal(urdf, tool_frame, lock)
    return _NOMINALS[key]


def _build_nominal(urdf: str, tool_frame: str, lock: Mapping[str, float | str]) -> _Nominal | None:
    try:
        built = build_model(urdf, lock)
        model = built.model
        closures = parse_closures(urdf)
        tool = tool_frame_id(model, urdf, tool_frame)
        actuated = actuated_joints(built, urdf, tool, bool(closures))
        solver = LoopSolver(model, constraint_models(model, closures), actuated, tool)
    except (RuntimeError, ValueError, ModelError):
        return None
    if not closures:
        return None
    q = pin.neutral(model)
    q[solver.actuated_idx] = np.clip(0.0, solver.lower, solver.upper)
    home, report = solver.assemble_from_scratch(q)
    if not report.ok:
        return None
    rotation = solver.tool_pose(home).rotation.copy()
    # translational when the tool frame does not turn at home nor at a few poses around it
    translational = bool(np.abs(solver.loop_jacobian(home)[3:]).max() < _TRANSLATIONAL_TOL)
    span = solver.upper - solver.lower
    for k in range(len(actuated)):
        if not translational:
            break
        qa = home[solver.actuated_idx].copy()
        qa[k] = np.clip(qa[k] + 0.25 * span[k], solver.lower[k], solver.upper[k])
        probe, probe_report = solver.move_actuators(home, qa)
        if probe_report.ok:
            turned = rotation_angle(rotation, solver.tool_pose(probe).rotation)
            translational = turned < 1e-9 and np.abs(solver.loop_jacobian(probe)[3:]).max() < _TRANSLATIONAL_TOL
    return _Nominal(urdf, model, closures, actuated, home, rotation, translational, solver)


def load(
    name_or_path: str | Path,
    tool_frame: str | None = None,
    lock: Mapping[str, float | str] | None = None,
    package_paths: Sequence[str | Path] = (),
    trusted: bool = False,
    **overrides: float | str,
) -> Robot:
    """Load a bundled robot by name, or a ``.urdf`` / ``.xacro`` file, with overrides [m or rad].

    Args:
        name_or_path: a bundled model's name or a description file.
        tool_frame: the frame whose origin is the tool point (default: ``tool0``, else the
            one end link of a serial chain).
        lock: joint name -> value [rad or m] for joints to hold (a gripper, a second arm).
        package_paths: folders holding ROS packages, for ``$(find pkg)`` in xacros (besides
            ROS_PACKAGE_PATH and AMENT_PREFIX_PATH).
        trusted: expand a xacro with xacro's own evaluator and unrestricted reads (only for
            descriptions you trust); by default expressions are restricted and reads stay in
            the description's folder and the package folders (``deltatol.description.xacro_sandbox``).
        overrides: parameter name -> value [m or rad].

    Raises:
        InvalidParameterError: an argument of the wrong type (``package_paths="/tmp"``,
            ``trusted="false"``, a tool frame that is not a str, a lock that is not a mapping
            of joint names to values), before anything is read.
    """
    tool_frame, lock = _check_load_arguments(tool_frame, lock)
    return Robot(describe(name_or_path, package_paths, trusted), overrides, tool_frame, lock)


def _check_load_arguments(tool_frame: object, lock: object) -> tuple[str | None, dict[str, float | str]]:
    """``load``'s own arguments, type-checked (``describe`` checks the description's)."""
    return _arguments.tool_frame(tool_frame), _arguments.lock(lock)
