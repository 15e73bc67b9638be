"""A robot model: Pinocchio model, loop closures and tool point behind a small API.

``deltatol.load`` builds one from a bundled name or a user's URDF / xacro file, with
parameter overrides giving perturbed (as-built) variants. SI units throughout:
metres for lengths and prismatic joints, radians for revolute joints.
"""

from __future__ import annotations

import warnings
import xml.etree.ElementTree as ET
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pinocchio as pin

from deltatol import _arguments
from deltatol.arrays import as_rows
from deltatol.description.models import Description, describe
from deltatol.description.srdf import GroupChain, group_chain, read_srdf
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
    DeltatolWarning,
    InvalidParameterError,
    JointLimitError,
    ModelError,
    ShapeError,
    UnreachableError,
)
from deltatol.kinematics import closed_form, rod_platform
from deltatol.kinematics.branch import Branch, assemble_home
from deltatol.kinematics.loop_solver import LoopSolver
from deltatol.kinematics.poses import rigid_transforms

_LIMIT_SLACK = 1e-9  # [rad or m] rounding allowed at a joint limit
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
        if description.base is not None and tool_frame is not None:
            _check_tool_below_base(self.urdf, description.base, tool_frame)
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
        #: what the rod-platform fast path (:mod:`deltatol.kinematics.rod_platform`) read of this robot
        self.rod_platform_cache: dict[str, object] = {}
        branch = Branch(self.solver, self.closures, self.actuated, self.tool_name)
        #: home assembly (actuated joints at 0, clipped to the limits) and the branch it is on
        self.home, self.branch = assemble_home(branch, description, self.urdf, self.lock, self.overrides)
        self._home_mode = self._working_mode(self.home)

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
        out: np.ndarray = self.solver.lower.copy()
        return out

    @property
    def upper(self) -> np.ndarray:
        """Upper limits of the actuated joints [rad or m]."""
        out: np.ndarray = self.solver.upper.copy()
        return out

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
    def reference_rotation(self) -> np.ndarray | None:
        """Tool-frame rotation every assembly must keep within ``branch.MAX_TILT`` (translational
        closed-loop mechanisms: the nominal model's at home), else None."""
        return self.branch.reference_rotation

    def branch_error(self, rotation: np.ndarray) -> str:
        """Why a tool-frame ``rotation`` is on another assembly branch ("" when it is not)."""
        return self.branch.error(rotation)

    @property
    def rod_platform(self) -> rod_platform.RodPlatform | None:
        """Rod-platform (Delta-type) geometry read from the model's structure, or None (computed once,
        kept in ``rod_platform_cache``)."""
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
    def solve_fk(
        self, q: object, check_limits: bool = True, near: np.ndarray | None = None, start: np.ndarray | None = None
    ) -> Solution:
        """Tool points of poses ``q`` (N, n), reported per row (failed rows are NaN).

        The rows are a path: a closed loop is followed to each row from the previous row's
        assembly (or home, whichever is nearer); the first row from ``start`` (nq,), a
        configuration such as the last one of an earlier path, when given, else from home.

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
        warm = self.home if start is None else self._configuration(start, "start")
        for i, qa in enumerate(arr):
            if near is not None and self.solver.constraints and np.isfinite(near[i]).all():
                guess = near[i].copy()
                guess[self.solver.actuated_idx] = qa
                full, report = self.solver.assemble_near(guess)
                if report.ok:
                    report, tool, tilt = self.branch.checked(full)
                    if report.ok and tilt <= self.branch.suspect_tilt:
                        points[i], configs[i], ok[i] = tool, full, True
                        continue
            full, report, tool = self.branch.assemble_at(qa, self.home, warm)
            if report.ok:
                points[i] = tool
                configs[i] = full
                ok[i] = True
                warm = full
            else:
                reasons[i] = report.reason
        return Solution(points, configs, ok, reasons)

    def _configuration(self, value: np.ndarray, what: str) -> np.ndarray:
        """``value`` as one full configuration (nq,) of this model (a start to follow from)."""
        config = np.asarray(value, dtype=float)
        if config.shape != (self.model.nq,):
            raise InvalidParameterError(what, config.shape, f"a configuration of shape ({self.model.nq},)")
        return config

    def fk(self, q: object, check_limits: bool = True, start: np.ndarray | None = None) -> np.ndarray:
        """Tool point [m]: ``q`` (n,) -> (3,); ``q`` (N, n) -> (N, 3); ``start`` as :meth:`solve_fk`'s.

        Raises:
            AssemblyError: the loops cannot close at some rows (all such rows are named).
            JointLimitError: ``q`` outside the joint limits (unless ``check_limits=False``).
        """
        _, single = self._rows(q, self.n_actuated, "q (actuated joints)", "fk")
        sol = self.solve_fk(q, check_limits, start=start)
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

    # ----------------------------------------------------------------- inverse kinematics
    def solve_ik(self, p: object, q0: object | None = None, check_limits: bool = True) -> Solution:
        """Actuated joints reaching tool points ``p`` (N, 3), reported per row.

        The rows are a path: each is started from the previous row's solution when that is
        nearer its target than home is, else from home; ``q0`` (1 or N rows of actuated joints)
        gives the starts instead.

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
        warm = self.home  # the previous row's solution: the rows are a path (grids, paths)
        for i, target in enumerate(targets):
            # the previous solution when it is nearer the target than home is, else home: a
            # long way from the previous pose may cross a singular pose
            start = warm
            if np.linalg.norm(target - home_point) < np.linalg.norm(target - self.solver.tool(start)):
                start = self.home
            if starts is not None:
                assembled, report, _ = self.branch.assemble_at(starts[min(i, starts.shape[0] - 1)], self.home, warm)
                if not report.ok:
                    reasons[i] = f"q0 does not assemble: {report.reason}"
                    continue
                warm = start = assembled
            found, reason = self._reach_within_limits(start, target, check_limits)
            if found is None and start is not self.home:
                found, reason = self._reach_within_limits(self.home, target, check_limits)
            if found is None:
                reasons[i] = reason
                continue
            warm = found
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
        branch = self.branch.error(self.solver.tool_pose(full).rotation)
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
        from ``q0`` when given, else as :meth:`solve_ik` does (home, then the previous row's).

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
        poses = rigid_transforms(target, "target (tool poses)")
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


def load(
    name_or_path: str | Path,
    tool_frame: str | None = None,
    lock: Mapping[str, float | str] | None = None,
    package_paths: Sequence[str | Path] = (),
    trusted: bool = False,
    xacro_args: Mapping[str, str] | None = None,
    base: str | None = None,
    srdf: str | Path | None = None,
    group: str | None = None,
    **overrides: float | str,
) -> Robot:
    """Load a bundled robot by name, or a description file, with overrides [m or rad].

    Args:
        name_or_path: a bundled model's name, a description file (``.urdf``, ``.xml``,
            ``.urdf.xml``, ``.xacro``) or ``package://PKG/PATH`` (``PKG/PATH``) in a ROS package.
        tool_frame: the frame whose origin is the tool point (default: the SRDF group's tip,
            else ``tool0``, else the one end link of a serial chain).
        lock: joint name -> value [rad or m] for joints to hold (a gripper, a second arm).
        package_paths: folders holding ROS packages, for ``$(find pkg)`` in xacros and robots
            by package (besides ROS_PACKAGE_PATH and AMENT_PREFIX_PATH).
        trusted: expand a xacro with xacro's own evaluator and unrestricted reads (only for
            descriptions you trust); by default expressions are restricted and reads stay in
            the description's folder and the package folders (``deltatol.description.xacro_sandbox``).
        xacro_args: xacro argument name -> text (``{"ur_type": "ur5e", "name": "ur"}``), as
            ``NAME:=VALUE`` on xacro's command line; never a deltatol parameter.
        base: cut the model at this link: only the subtree below it is kept (a mobile base,
            a torso or another arm cut away).
        srdf: a MoveIt SRDF file whose ``group`` chooses the arm: the group's base link is
            the base, its tip link the tool frame; movable joints on the tool's chain outside
            the group are locked at 0 (clipped into their limits) unless ``lock`` gives them.
        group: the SRDF group's name (given with ``srdf`` only).
        overrides: parameter name -> value [m or rad].

    Raises:
        InvalidParameterError: an argument of the wrong type (``package_paths="/tmp"``,
            ``trusted="false"``, a tool frame that is not a str, a lock that is not a mapping
            of joint names to values, xacro arguments that are not a mapping of str to str),
            before anything is read; ``srdf`` without ``group`` or the reverse.
    """
    tool_frame, lock = _check_load_arguments(tool_frame, lock)
    base = _arguments.link_name(base, "base")
    group = _arguments.link_name(group, "group")
    if (srdf is None) != (group is None):
        given, missing = ("srdf", "group") if group is None else ("group", "srdf")
        raise InvalidParameterError(
            given, srdf if group is None else group, f"give {missing} too (--srdf FILE --group NAME)"
        )
    if srdf is None or group is None:
        return Robot(describe(name_or_path, package_paths, trusted, xacro_args, base), overrides, tool_frame, lock)
    whole = describe(name_or_path, package_paths, trusted, xacro_args)
    chain = group_chain(read_srdf(srdf), group, parse_joints(whole.source_urdf()), srdf)
    if base is not None and base != chain.base:
        raise InvalidParameterError(
            "base", base, f"group {group!r} of {srdf} has its base at link {chain.base!r}; give one of --base, --group"
        )
    if tool_frame is not None and tool_frame not in chain.links:
        raise InvalidParameterError(
            "tool_frame",
            tool_frame,
            f"not a link on the chain of group {group!r} from {chain.base!r} to {chain.tip!r} "
            f"({', '.join(chain.links)})",
        )
    tool = tool_frame or chain.tip
    description = describe(name_or_path, package_paths, trusted, xacro_args, chain.base)
    held = _group_locks(description.source_urdf(), chain, tool, lock)
    if held:
        warnings.warn(
            f"group {group!r} of {srdf}: locked at 0 (clipped into their limits) the movable joints on the "
            f"tool's chain outside the group: {', '.join(held)}; give --lock JOINT=VALUE to hold them elsewhere",
            DeltatolWarning,
            stacklevel=2,
        )
    return Robot(description, overrides, tool, {**held, **lock})


def _group_locks(urdf: str, chain: GroupChain, tool: str, lock: Mapping[str, object]) -> dict[str, float]:
    """Movable joints from the chain's base to link ``tool`` that are not the group's and not in
    ``lock`` (mimic joints follow their leaders) -> 0 clipped into their limits [rad or m]."""
    decls = {j.child: j for j in parse_joints(urdf)}
    root = ET.fromstring(urdf)
    limits = {el.attrib.get("name", ""): el.find("limit") for el in root.findall("joint")}
    held: dict[str, float] = {}
    link = tool
    while link != chain.base and link in decls:
        joint = decls[link]
        link = joint.parent
        if joint.type not in ("revolute", "continuous", "prismatic") or joint.mimic is not None:
            continue
        if joint.name in chain.joints or joint.name in lock:
            continue
        value = 0.0
        limit = limits.get(joint.name)
        if joint.type != "continuous" and limit is not None:
            try:  # a malformed limit is refused, with its joint named, when the model is checked
                lower, upper = (float(limit.attrib.get(k, "0")) for k in ("lower", "upper"))
                value = min(max(value, lower), upper)
            except ValueError:
                pass
        held[joint.name] = value
    return dict(reversed(list(held.items())))


def _check_tool_below_base(urdf: str, base: str, tool_frame: str) -> None:
    """A tool frame the cut at ``base`` removed is named as that, before the cut model's own
    complaints (no movable joint, no such frame) would hide why."""
    root = ET.fromstring(urdf)
    names = {el.attrib.get("name") for el in (*root.findall("link"), *root.findall("joint"))}
    if tool_frame not in names:
        raise InvalidParameterError(
            "tool_frame",
            tool_frame,
            f"not below the base link {base!r}: the model is cut there (--base, an SRDF group's base), "
            "so the tool frame must be a link in the subtree below it",
        )


def _check_load_arguments(tool_frame: object, lock: object) -> tuple[str | None, dict[str, float | str]]:
    """``load``'s own arguments, type-checked (``describe`` checks the description's)."""
    return _arguments.tool_frame(tool_frame), _arguments.lock(lock)
