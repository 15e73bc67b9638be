"""The assembly branch a closed-loop robot keeps: its nominal model's.

A closed-loop mechanism assembles in several ways at the same actuated joints (a Delta's
platform hangs below the elbows or folds over). :class:`Branch` assembles a robot at actuated
joints on the branch of its nominal model (:mod:`deltatol.kinematics.nominal`): the tool frame of
a translational mechanism is checked against the nominal orientation, and a suspicious assembly
is re-solved on the way that defines the branch. :func:`assemble_home` builds one with the
robot's home assembly. SI units (m, rad).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, replace

import numpy as np
import pinocchio as pin

from deltatol.description.models import Description
from deltatol.description.structure import LoopClosure, constraint_models
from deltatol.errors import AssemblyError
from deltatol.kinematics.assembly import GeometryPath, continue_geometry
from deltatol.kinematics.loop_solver import LoopSolver, SolveReport
from deltatol.kinematics.nominal import TRANSLATIONAL_TOL, Nominal, nominal_assembly
from deltatol.rotations import angle_between

#: [rad] largest turn of a translational mechanism's tool frame from the nominal model's
#: orientation; more means another assembly branch. A Delta's other assemblies at home turn
#: the platform 117-180 deg (found by Levenberg-Marquardt from 600 random starts), while
#: unequal rods tilt it legitimately: 0.6 deg at home per mm of difference on the revolute
#: Delta, up to 16 deg over its workspace with 10 mm.
MAX_TILT = np.radians(30.0)
WARM_STEPS = 2.0  # a pose within this many continuation steps of the previous solved one may start there
_NOMINAL_TILT_TOL = 1e-7  # [rad] turn of an exactly translational model's tool frame taken as rounding
#: directions of the waypoints tried when the straight way fails (times _DETOUR_SIZE of the range)
_DETOURS = np.array(
    [[1.0, -1.0, 0.0, 1.0, -1.0, 0.0], [-1.0, 0.0, 1.0, -1.0, 0.0, 1.0], [0.0, 1.0, -1.0, 0.0, 1.0, -1.0]]
)
_DETOUR_SIZE = 0.15
_SAME_ASSEMBLY_TOL = 1e-6  # [rad or m] two assemblies this close in the passive joints are one
_SUSPECT_FACTOR = 2.0  # a tool frame turned more than this times the home turn is verified


@dataclass(frozen=True)
class Branch:
    """How one robot's model is assembled on its nominal model's branch.

    Attributes:
        solver: the robot's loop solver (on its model).
        closures, actuated, tool_name: the robot's loop closures, actuated joints and tool frame.
        nominal: the nominal model followed, when the mechanism is translational (else None).
        path: the geometry path from the nominal model to this one (None when they are one).
        reference_rotation: tool-frame rotation every assembly must keep within MAX_TILT
            (translational closed-loop mechanisms: the nominal model's at home), else None.
        translational_variant: the tool frame of this very model keeps its orientation.
        suspect_tilt: [rad] a turn above this is re-solved through the nominal model.
    """

    solver: LoopSolver
    closures: list[LoopClosure]
    actuated: list[str]
    tool_name: str
    nominal: Nominal | None = None
    path: GeometryPath | None = None
    reference_rotation: np.ndarray | None = None
    translational_variant: bool = False
    suspect_tilt: float = np.inf

    def assemble_at(
        self, qa: np.ndarray, home: np.ndarray, warm: np.ndarray
    ) -> tuple[np.ndarray, SolveReport, np.ndarray]:
        """Assembled configuration at actuated joints ``qa``, its report and the tool point [m].

        Followed from the nearer of ``warm`` (the previous solved configuration of a path, or
        home) and ``home``, then the other. The tool frame of a translational mechanism is
        checked: turned past :data:`MAX_TILT` is another branch; turned more than the home
        assembly is (a variant's tilt grows with the pose, a jump to another branch turns it too)
        and the pose is re-solved on the way that defines the branch: the nominal model at ``qa``
        (exactly translational, so any turn is a wrong branch), then continuation in geometry
        from it to this model.
        """
        solver = self.solver
        if not solver.constraints:  # a serial arm: nothing to assemble
            full = home.copy()
            full[solver.actuated_idx] = qa
            return full, SolveReport(True), solver.tool_placement(full).translation.copy()
        home_qa = home[solver.actuated_idx]
        from_warm = float((np.abs(qa - warm[solver.actuated_idx]) / solver.max_step).max())
        from_home = float((np.abs(qa - home_qa) / solver.max_step).max())
        # the nearer of the previous solved pose (grids, paths) and home: a long way from a random
        # earlier pose passes near more singular poses, where branches meet
        starts = [warm, home] if from_warm <= max(from_home, WARM_STEPS) else [home, warm]
        tool = np.full(3, np.nan)
        for start in starts:
            full, report = solver.move_actuators(start, qa)
            if report.ok:
                report, tool, tilt = self.checked(full)
                if report.ok and tilt > self.suspect_tilt:
                    full, report, tool = self._verified(full, qa)
            if report.ok:
                break
        if not report.ok and self.nominal is not None:
            # the straight way from home can turn back at a fold near a singular pose (unequal
            # rods): the nominal model (translational, its branch passes) at qa, then geometry
            full, report, tool = self._from_nominal(qa, report)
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
        report, tool, tilt = self.checked(full)
        if report.ok and tilt > self.suspect_tilt and not self.translational_variant:
            reason = (
                f"{failed.reason}; the assembly followed from the nominal model is turned "
                f"{np.degrees(tilt):.3g} deg, more than {_SUSPECT_FACTOR:g} times the home turn, with no "
                "second way to confirm it (near a singular pose)"
            )
            return full, SolveReport(False, reason), tool
        return full, report, tool

    def checked(self, full: np.ndarray) -> tuple[SolveReport, np.ndarray, float]:
        """Report, tool point and tool-frame turn [rad] of an assembled ``full`` (failed on another branch)."""
        placement = self.solver.tool_placement(full)
        ref = self.reference_rotation
        if ref is None:
            return SolveReport(True), placement.translation.copy(), 0.0
        # angle between the rotations from the trace of ref^T R (no log3 on the fast path)
        cos_angle = min(1.0, 0.5 * (float(np.sum(ref * placement.rotation)) - 1.0))
        tilt = float(np.arccos(max(-1.0, cos_angle)))
        reason = self.error(placement.rotation) if tilt > MAX_TILT else ""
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
        if self.translational_variant:
            report, tool, _ = self.checked(alt)
            return alt, report, tool
        gap = float(np.abs(alt - full).max())
        if gap > _SAME_ASSEMBLY_TOL:
            reason = (
                f"two assemblies {gap:.3g} apart in the passive joints (near a singular pose): the one "
                "followed here and the one followed from the nominal model in geometry"
            )
            return full, SolveReport(False, reason), tool
        report, tool, _ = self.checked(full)
        return full, report, tool

    def _via_nominal(self, qa: np.ndarray) -> tuple[np.ndarray, SolveReport]:
        """Assembly at ``qa`` on the branch of the nominal model: nominal at ``qa``, then geometry continuation."""
        nominal = self.nominal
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
            turned = angle_between(nominal.rotation, solver.tool_pose(q_nominal).rotation)
            if turned <= _NOMINAL_TILT_TOL:
                break
            report = SolveReport(
                False,
                f"the nominal model left its assembly branch on the way here (turned {np.degrees(turned):.3g} deg)",
            )
        if not report.ok:
            return q_nominal, report
        if self.path is None:  # this is the nominal model
            return q_nominal, report
        closures = self.closures
        full, report = continue_geometry(
            self.path, q_nominal, lambda m: constraint_models(m, closures), self.actuated, self.tool_name
        )
        if not report.ok:
            return full, report
        return self.solver.assemble(full)

    def error(self, rotation: np.ndarray) -> str:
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
        angle = np.degrees(angle_between(ref, rotation))
        return (
            f"the tool frame is turned {angle:.3g} deg from the nominal model's orientation "
            f"(more than {np.degrees(MAX_TILT):.3g} deg): another assembly branch, not this robot's"
        )


def assemble_home(
    branch: Branch,
    description: Description,
    urdf: str,
    lock: Mapping[str, float | str],
    overrides: Mapping[str, float],
) -> tuple[np.ndarray, Branch]:
    """Assembly at home (actuated joints at 0, clipped to the limits) on the nominal model's branch,
    and ``branch`` completed with what following that branch takes.

    A closed-loop variant is reached from the nominal model's home assembly by continuation
    in geometry (:mod:`deltatol.kinematics.assembly`); the nominal model (cached per description) is
    assembled from the neutral configuration. ``urdf`` is the robot's own (``description``
    expanded with ``overrides`` [m or rad]), ``lock`` its held joints.
    """
    solver = branch.solver
    model = solver.model
    q = pin.neutral(model)
    qa = np.clip(0.0, solver.lower, solver.upper)
    q[solver.actuated_idx] = qa
    if not solver.constraints:
        return q, branch
    nominal = nominal_assembly(description, branch.tool_name, lock)
    if nominal is not None and nominal.urdf == urdf:
        full, report = solver.assemble(nominal.home)
    elif nominal is not None and nominal.matches(model, branch.closures, branch.actuated):
        path = GeometryPath(nominal.model, model)
        closures = branch.closures
        full, report = continue_geometry(
            path,
            nominal.home,
            lambda m: constraint_models(m, closures),
            branch.actuated,
            branch.tool_name,
        )
        if report.ok:  # the end of the path is this model, up to the interpolation's rounding
            full, report = solver.assemble(full)
    else:  # no nominal model of the same structure: assemble from scratch
        full, report = solver.assemble_from_scratch(q)
    if report.ok and nominal is not None and nominal.translational:
        home_tilt = angle_between(nominal.rotation, solver.tool_pose(full).rotation)
        branch = replace(
            branch,
            nominal=nominal,
            path=None if nominal.urdf == urdf else GeometryPath(nominal.model, model),
            reference_rotation=nominal.rotation,
            translational_variant=bool(
                home_tilt < _NOMINAL_TILT_TOL and np.abs(solver.loop_jacobian(full)[3:]).max() < TRANSLATIONAL_TOL
            ),
            suspect_tilt=_SUSPECT_FACTOR * home_tilt + _NOMINAL_TILT_TOL,
        )
        reason = branch.error(solver.tool_pose(full).rotation)
        if reason:
            report = SolveReport(False, reason)
    if not report.ok:
        raise AssemblyError(
            [0],
            f"{description.name} cannot assemble at its home pose ({report.reason}); "
            f"check the parameters {dict(overrides) or '(nominal)'}",
        )
    return full, branch
