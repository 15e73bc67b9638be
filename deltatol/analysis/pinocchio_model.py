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
        self._tool = robot.solver.tool_frame
        self._order = _composition_order(robot, self.names)
        self._joint_edits = self._edits(model.jointPlacements, "joints")
        self._frame_edits = self._edits([f.placement for f in model.frames], "frames")
        self._last: tuple[bytes, tuple[np.ndarray, np.ndarray, np.ndarray]] | None = None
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

    # ------------------------------------------------------------------ per pose
    def _world_twists(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``_world_twists_at(q)``, reused while the same poses come back (linear, remainder,
        exact and the rotation search all ask for them; the result depends on ``q`` alone)."""
        key = np.ascontiguousarray(q, dtype=float).tobytes()
        if self._last is None or self._last[0] != key:
            self._last = (key, self._world_twists_at(q))
        return self._last[1]

    def _world_twists_at(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """World twists (N, E, k, 6) of the edits on the tool's chain, in composition order,
        and the nominal tool points (N, 3) and rotations (N, 3, 3).

        An edit ``E`` of a placement whose parent frame sits at ``P`` (nominal, at the pose)
        acts on the tool as ``P E P^-1``: the as-built tool is the product of these world
        edits, in chain order, applied to the nominal tool frame (exact: the prefixes of a
        serial chain are the nominal ones).
        """
        model, data = self.robot.model, self.robot.data
        edits = self._chain_edits
        n = len(q)
        rot = np.empty((n, len(edits), 3, 3))
        pos = np.empty((n, len(edits), 3))
        tool_r = np.empty((n, 3, 3))
        tool_p = np.empty((n, 3))
        full = self._home.copy()
        parents = [p for _, p in edits]
        for i, qa in enumerate(q):
            full[self._actuated] = qa
            pin.forwardKinematics(model, data, full)
            for e, parent in enumerate(parents):
                placement = data.oMi[parent]
                rot[i, e] = placement.rotation
                pos[i, e] = placement.translation
            tool = pin.updateFramePlacement(model, data, self._tool)
            tool_r[i] = tool.rotation
            tool_p[i] = tool.translation
        twists = np.stack([edit.twists for edit, _ in edits]) if edits else np.zeros((0, len(self.names), 6))
        w = np.einsum("neab,ekb->neka", rot, twists[:, :, 3:])
        v = np.einsum("neab,ekb->neka", rot, twists[:, :, :3]) + np.cross(pos[:, :, None, :], w)
        return np.concatenate([v, w], axis=3), tool_p, tool_r

    @property
    def _chain_edits(self) -> list[tuple[_Edit, int]]:
        """The edits that move the tool, with the joint their parent frame moves with, in chain order."""
        model = self.robot.model
        support = set(model.supports[model.frames[self._tool].parentJoint])
        chain = [(e, model.parents[e.index]) for e in self._joint_edits if e.index in support]
        chain += [(e, model.frames[e.index].parentJoint) for e in self._frame_edits if e.index == self._tool]
        return chain

    def linear(self, q: np.ndarray) -> np.ndarray:
        """(N, 6, k) d(tool point [m], tool rotation [rad]) / d parameters at poses ``q`` (N, n)."""
        twists, point, _ = self._world_twists(q)
        v, w = twists[..., :3], twists[..., 3:]
        dp = (v + np.cross(w, point[:, None, None, :])).sum(axis=1)  # (N, k, 3)
        return np.concatenate([dp, w.sum(axis=1)], axis=2).transpose(0, 2, 1)

    def exact(self, q: np.ndarray, deviations: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(N, M, 6) tool errors (point [m], rotation vector [rad]) of the variants ``deviations`` (N, M, k)."""
        twists, point, _ = self._world_twists(q)
        n, m, _ = deviations.shape
        p = np.broadcast_to(point[:, None, :], (n, m, 3)).copy()
        rot = np.broadcast_to(np.eye(3), (n, m, 3, 3)).copy()
        for e in reversed(range(twists.shape[1])):  # rightmost edit first
            for k in reversed(self._order):
                xi = twists[:, e, k]  # (N, 6)
                if not xi.any():
                    continue
                r, t = _exp6(deviations[:, :, k, None] * xi[:, None, :])
                p = np.einsum("nmab,nmb->nma", r, p) + t
                rot = np.einsum("nmab,nmbc->nmac", r, rot)
        error = np.concatenate([p - point[:, None, :], _log3(rot)], axis=2)
        return error, np.ones((n, m), dtype=bool)

    def tool_points(self, q: np.ndarray) -> np.ndarray:
        """(N, 3) nominal tool points [m]."""
        return self._world_twists(q)[1]

    def remainder(
        self, q: np.ndarray, centre: np.ndarray, half_width: np.ndarray, rotation: bool = False
    ) -> np.ndarray:
        """(N,) bound of ``|exact - linear|`` of the tool point over the box [m] (with
        ``rotation``: of the tool's rotation vector [rad], ``T^2 / 2`` for turns adding up to ``T``).

        The tool point is ``prod_i exp(d_i zeta_i) p``; its second-order part is at most
        ``(sum_i |w_i| a_i) (sum_j |u_j| a_j)`` with ``w_i`` the turn of twist ``i``, ``u_j`` the
        first-order displacement of twist ``j`` at the tool point and ``a`` the box's reach
        from nominal. Lengths alone (no turns) give 0: the tool point is affine in them.
        """
        twists, point, _ = self._world_twists(q)
        a = np.abs(centre) + half_width
        w = twists[..., 3:]
        u = twists[..., :3] + np.cross(w, point[:, None, None, :])
        turn = (np.linalg.norm(w, axis=3) * a).sum(axis=(1, 2))
        if rotation:
            return REMAINDER_SAFETY * 0.5 * turn**2 + REMAINDER_FLOOR
        shift = (np.linalg.norm(u, axis=3) * a).sum(axis=(1, 2))
        return REMAINDER_SAFETY * turn * shift + REMAINDER_FLOOR

    # ------------------------------------------------------------------ checks
    def _edited(self, edit: _Edit, deviation: np.ndarray) -> pin.SE3:
        placement = edit.nominal
        for k in reversed(self._order):  # the first in the order ends up leftmost
            if deviation[k] != 0.0 and edit.twists[k].any():
                placement = pin.exp6(pin.Motion(edit.twists[k] * deviation[k])) * placement
        return placement

    def _apply(self, deviation: np.ndarray) -> None:
        """Edit the private model copy's placements to the as-built variant ``deviation``."""
        for edit in self._joint_edits:
            self._model.jointPlacements[edit.index] = self._edited(edit, deviation)
        for edit in self._frame_edits:
            frame = self._model.frames[edit.index]
            frame.placement = self._edited(edit, deviation)
            self._model.frames[edit.index] = frame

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


def _exp6(xi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Rotations (..., 3, 3) and translations (..., 3) of twists ``xi`` (..., 6) = (v, w)."""
    v, w = xi[..., :3], xi[..., 3:]
    theta2 = (w * w).sum(axis=-1)[..., None, None]
    theta = np.sqrt(theta2)
    small = theta2 < 1e-12
    safe = np.where(small, 1.0, theta)
    a = np.where(small, 1.0 - theta2 / 6.0, np.sin(safe) / safe)
    b = np.where(small, 0.5 - theta2 / 24.0, (1.0 - np.cos(safe)) / safe**2)
    c = np.where(small, 1.0 / 6.0 - theta2 / 120.0, (safe - np.sin(safe)) / safe**3)
    hat = np.zeros((*w.shape[:-1], 3, 3))
    hat[..., 0, 1], hat[..., 0, 2], hat[..., 1, 2] = -w[..., 2], w[..., 1], -w[..., 0]
    hat[..., 1, 0], hat[..., 2, 0], hat[..., 2, 1] = w[..., 2], -w[..., 1], w[..., 0]
    hat2 = hat @ hat
    eye = np.eye(3)
    rotation = eye + a * hat + b * hat2
    left = eye + b * hat + c * hat2
    return rotation, np.einsum("...ab,...b->...a", left, v)


def _log3(rotation: np.ndarray) -> np.ndarray:
    """Rotation vectors (..., 3) [rad] of rotations (..., 3, 3) (angles below pi)."""
    cos = np.clip((np.trace(rotation, axis1=-2, axis2=-1) - 1.0) / 2.0, -1.0, 1.0)
    theta = np.arccos(cos)
    axis = np.stack(
        [
            rotation[..., 2, 1] - rotation[..., 1, 2],
            rotation[..., 0, 2] - rotation[..., 2, 0],
            rotation[..., 1, 0] - rotation[..., 0, 1],
        ],
        axis=-1,
    )
    sin = np.sin(theta)
    scale = np.where(theta < 1e-6, 0.5 + theta**2 / 12.0, theta / (2.0 * np.where(theta < 1e-6, 1.0, sin)))
    return axis * scale[..., None]


def _distance(a: pin.SE3, b: pin.SE3) -> float:
    return float(np.abs(pin.log6(a.actInv(b)).vector).max())
