"""The error model of any serial robot on Pinocchio: as-built variants by edited placements.

A parameter moves placements of the model (joint placements, frame placements). Its rate
(``ParameterJacobian``'s placement derivatives) is turned into a twist ``xi`` in the parent
frame, and an as-built model's placement is ``exp6(d_1 xi_1) exp6(d_2 xi_2) ... M0``: exact
for parameters that move placements along one-parameter subgroups (a length along an axis,
an angle about an axis) composed in the description's order (for joint origins: the
translation, then yaw, pitch and roll, as URDF's ``Rz Ry Rx`` nests them). Whether that holds is checked once,
against the description expanded at the box's extremes (``exactness``); where it does not,
the results are labelled first-order geometry. No xacro expansion happens per variant.
Pure math, no I/O.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from ..errors import ModelError
from ..parameter_jacobian import ParameterJacobian
from ..robot import Robot
from ..structure import build_model
from .error_model import REMAINDER_FLOOR, REMAINDER_SAFETY

#: an edited placement this close to the expanded model's counts as exact [m, rad]
EXACT_TOLERANCE = 1e-12


@dataclass(frozen=True)
class _Edit:
    """The twists (k, 6) of the parameters on one placement, and its nominal value."""

    index: int
    twists: np.ndarray
    nominal: pin.SE3


class PinocchioErrorModel:
    """Tool-point error of as-built variants of a serial ``robot`` (no closed loops).

    Args:
        robot: the nominal model.
        names: the toleranced parameters.
    """

    def __init__(self, robot: Robot, names: list[str]) -> None:
        if robot.is_closed_loop:
            raise ModelError("the Pinocchio error model edits a serial chain; a closed loop needs the loop solver")
        self.robot = robot
        self.names = list(names)
        self.jacobian = ParameterJacobian(robot, self.names)
        model = robot.model
        self._model = model.copy()
        self._data = self._model.createData()
        self._tool = robot.solver.tool_frame
        self._order = _composition_order(robot, self.names)
        self._joint_edits = self._edits(model.jointPlacements, "joints")
        self._frame_edits = self._edits([f.placement for f in model.frames], "frames")
        self._actuated = robot.solver.actuated_idx
        self._home = robot.home.copy()

    def _edits(self, placements: object, kind: str) -> list[_Edit]:
        by_index: dict[int, np.ndarray] = {}
        for k, rates in enumerate(self.jacobian.rates):
            for index, (dt, dw) in getattr(rates, kind).items():
                nominal = placements[index]  # type: ignore[index]
                twist = by_index.setdefault(index, np.zeros((len(self.names), 6)))
                twist[k, :3] = dt - np.cross(dw, nominal.translation)  # linear part of the left twist
                twist[k, 3:] = dw
        return [_Edit(i, t, placements[i].copy()) for i, t in sorted(by_index.items())]  # type: ignore[index]

    # ------------------------------------------------------------------ first order
    def linear(self, q: np.ndarray) -> np.ndarray:
        """(N, 3, k) d tool point / d parameters at poses ``q`` (N, n) [m per unit]."""
        full = np.repeat(self._home[None], len(q), axis=0)
        full[:, self._actuated] = q
        return np.stack([self.jacobian.at(c)[:3] for c in full])

    # ------------------------------------------------------------------ exact
    def _edited(self, edit: _Edit, deviation: np.ndarray) -> pin.SE3:
        placement = edit.nominal
        for k in reversed(self._order):  # the first in the order ends up leftmost
            if deviation[k] != 0.0 and edit.twists[k].any():
                placement = pin.exp6(pin.Motion(edit.twists[k] * deviation[k])) * placement
        return placement

    def _apply(self, deviation: np.ndarray) -> None:
        for edit in self._joint_edits:
            self._model.jointPlacements[edit.index] = self._edited(edit, deviation)
        for edit in self._frame_edits:
            frame = self._model.frames[edit.index]
            frame.placement = self._edited(edit, deviation)
            self._model.frames[edit.index] = frame

    def exact(self, q: np.ndarray, deviations: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(N, M, 3) tool-point errors [m] of the as-built variants ``deviations`` (N, M, k)."""
        n, m, _ = deviations.shape
        nominal = self.tool_points(q)
        out = np.empty((n, m, 3))
        full = self._home.copy()
        for j in range(m):
            for i in range(n):
                self._apply(deviations[i, j])
                full[self._actuated] = q[i]
                pin.forwardKinematics(self._model, self._data, full)
                out[i, j] = pin.updateFramePlacement(self._model, self._data, self._tool).translation - nominal[i]
        self._apply(np.zeros(len(self.names)))
        return out, np.ones((n, m), dtype=bool)

    def tool_points(self, q: np.ndarray) -> np.ndarray:
        """(N, 3) nominal tool points [m]."""
        model, data = self.robot.model, self.robot.data
        full = self._home.copy()
        out = np.empty((len(q), 3))
        for i, qa in enumerate(q):
            full[self._actuated] = qa
            pin.forwardKinematics(model, data, full)
            out[i] = pin.updateFramePlacement(model, data, self._tool).translation
        return out

    def remainder(self, q: np.ndarray, centre: np.ndarray, half_width: np.ndarray) -> np.ndarray:
        """(N,) bound of ``|exact - linear|`` over the box [m].

        Each edited joint placement turns by at most ``t_j`` about its parent's origin, at a
        lever of at most ``r_j`` from the tool, and shifts by at most ``v_j``; the tool point's
        second-order part is at most ``sum_j (t_j^2 r_j / 2 + t_j v_j) + T D`` with ``T`` the sum
        of the turns and ``D`` the first-order displacement bound (the turns of one placement
        carry the displacements of the others). Lengths alone (no turns) give 0: affine.
        """
        a = np.abs(centre) + half_width
        second = np.zeros(len(q))
        turns = np.zeros(len(q))
        displacement = np.zeros(len(q))
        for edit in self._joint_edits:
            t = np.linalg.norm(edit.twists[:, 3:], axis=1) @ a
            v = np.linalg.norm(edit.twists[:, :3], axis=1) @ a
            if t == 0.0:
                displacement += v
                continue
            reach = self._reach(q, edit.index)
            second += 0.5 * t**2 * reach + t * v
            turns += t
            displacement += v + t * reach
        for edit in self._frame_edits:
            t = np.linalg.norm(edit.twists[:, 3:], axis=1) @ a
            v = np.linalg.norm(edit.twists[:, :3], axis=1) @ a
            lever = float(np.linalg.norm(edit.nominal.translation))
            second += 0.5 * t**2 * lever + t * v
            displacement += v + t * lever
        return REMAINDER_SAFETY * (second + turns * displacement) + REMAINDER_FLOOR

    def _reach(self, q: np.ndarray, joint: int) -> np.ndarray:
        """(N,) distance [m] from a joint's parent frame origin to the tool point."""
        model, data = self.robot.model, self.robot.data
        full = self._home.copy()
        out = np.empty(len(q))
        parent = model.parents[joint]
        for i, qa in enumerate(q):
            full[self._actuated] = qa
            pin.forwardKinematics(model, data, full)
            tool = pin.updateFramePlacement(model, data, self._tool).translation
            out[i] = np.linalg.norm(tool - data.oMi[parent].translation) + np.linalg.norm(
                model.jointPlacements[joint].translation
            )
        return out

    # ------------------------------------------------------------------ checks
    def exactness(self, lower: np.ndarray, upper: np.ndarray) -> list[str]:
        """Parameters whose edited placements differ from the expanded description.

        Each parameter alone at its lower and upper bound, and all at once at each, are
        expanded from the description and compared with the edits (``EXACT_TOLERANCE``).
        """
        robot = self.robot
        cases: list[tuple[str, np.ndarray]] = []
        for k, name in enumerate(self.names):
            for bound in (lower, upper):
                d = np.zeros(len(self.names))
                d[k] = bound[k]
                cases.append((name, d))
        cases += [("all parameters at once", lower.copy()), ("all parameters at once", upper.copy())]
        inexact: list[str] = []
        nominal = robot.parameters
        for label, d in cases:
            if label in inexact or not np.any(d):
                continue
            values = {**robot.overrides, **{n: nominal[n] + float(v) for n, v in zip(self.names, d, strict=True)}}
            expanded = build_model(robot.description.urdf(values), robot.lock).model
            self._apply(d)
            pairs = [
                (expanded.jointPlacements[e.index], self._model.jointPlacements[e.index]) for e in self._joint_edits
            ]
            pairs += [
                (expanded.frames[e.index].placement, self._model.frames[e.index].placement) for e in self._frame_edits
            ]
            worst = max((_distance(a, b) for a, b in pairs), default=0.0)
            if worst > EXACT_TOLERANCE:
                inexact.append(label)
        self._apply(np.zeros(len(self.names)))
        return inexact


_ORIGIN_RANK = {"x": 0, "y": 0, "z": 0, "yaw": 1, "pitch": 2, "roll": 3}


def _composition_order(robot: Robot, names: list[str]) -> list[int]:
    """Parameter indices in the order their placement edits compose (leftmost first)."""
    declared = list(robot.description.defaults)
    if not robot.description.origins:
        return sorted(range(len(names)), key=lambda k: declared.index(names[k]))

    def key(k: int) -> tuple[int, int]:
        joint, _, axis = names[k].rpartition(".")
        return declared.index(f"{joint}.x"), _ORIGIN_RANK[axis]

    return sorted(range(len(names)), key=key)


def _distance(a: pin.SE3, b: pin.SE3) -> float:
    return float(np.abs(pin.log6(a.actInv(b)).vector).max())
