"""The error model of Delta-type robots on the rod-platform fast path (exact, compiled).

The as-built geometry of a deviation is the nominal one plus the parameter rates times it
(exact for parameters that enter the geometry affinely: every length of the bundled Deltas;
``parameter_rates`` says which). The nominal robot is solved once per pose; each (pose,
variant) row is then solved by Newton from its first-order prediction, and the first and
second derivatives come in closed form from the rod constraints (compiled:
:mod:`deltatol.analysis.rod_platform_kernels`, :mod:`deltatol.analysis.rod_platform_derivatives`).
Pure math, no I/O.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from deltatol.analysis import rod_platform_derivatives
from deltatol.analysis import rod_platform_kernels as kernels
from deltatol.analysis.error_model import REMAINDER_FLOOR, REMAINDER_SAFETY
from deltatol.kinematics import rod_platform as rp
from deltatol.kinematics.robot import Robot

#: poses whose second derivatives are held at once (k = 15: 44 MB)
HESSIAN_CHUNK = 4096


class RodPlatformErrorModel:
    """Tool-point error of as-built variants of a rod-platform robot.

    Args:
        robot: the nominal robot (with ``robot.rod_platform``).
        names: the toleranced parameters.
        geometry: the extracted geometry; rates: its parameter rates.
        box: the tolerance box ``(centre, half_width)`` [m] whose remainder will be asked for:
            its second-order sums are then computed with the first derivatives, in one pass
            (any other box is still answered, by a second pass).
    """

    #: poses the worst-case search takes at once (a chunk of the poses last solved reuses their
    #: solutions; a larger chunk raises the peak memory)
    chunk = 8192

    def __init__(
        self,
        robot: Robot,
        names: list[str],
        geometry: rp.RodPlatform,
        rates: rp.ParameterRates,
        box: tuple[np.ndarray, np.ndarray] | None = None,
    ) -> None:
        self.robot = robot
        self.names = list(names)
        self.geometry = geometry
        self.rates = rates
        self._weights = None if box is None else _weights(*box)
        self._last: tuple[np.ndarray, _Poses] | None = None
        self._polished = kernels.POLISHED * max(1.0, float(geometry.length.max()))
        self._tilt_cos = float(np.cos(rp.MAX_TILT))

    @classmethod
    def for_robot(
        cls, robot: Robot, names: list[str], box: tuple[np.ndarray, np.ndarray] | None = None
    ) -> RodPlatformErrorModel | None:
        """The model of ``robot``, or None when it has no rod-platform structure."""
        geometry = robot.rod_platform
        if geometry is None:
            return None
        return cls(robot, names, geometry, rp.parameter_rates(robot, names), box)

    def inert(self) -> list[str]:
        """The parameters that move none of the loops' geometry: they cannot move the tool."""
        return self.rates.inert

    def exactness(self, lower: np.ndarray, upper: np.ndarray) -> list[str]:
        """Parameters whose geometry rates are first order only (they do not enter affinely)."""
        del lower, upper
        return [n for n, a in zip(self.names, self.rates.affine, strict=True) if not a]

    # ------------------------------------------------------------------ per pose
    def _at(self, q: np.ndarray) -> _Poses:
        """The nominal solution and first derivatives at poses ``q``, reused while the same poses
        come back (linear, remainder and exact all ask for them)."""
        q = np.ascontiguousarray(q, dtype=float)
        if self._last is not None:
            known, poses = self._last
            if known.shape == q.shape and np.array_equal(known, q):
                return poses
            block = _block_of(known, q)
            if block is not None:  # a chunk of the poses held: views of their solutions
                return _Poses(
                    replace(poses.frames, **{f: getattr(poses.frames, f)[block] for f in _PER_POSE}),
                    poses.motion[block],
                    poses.jacobian[block],
                    poses.inverse[block],
                    None if poses.sums is None else poses.sums[block],
                )
        frames = rp.pose_frames(self.geometry, q)
        motion, jac, _, sums, inverse = self._derivatives(frames, second=False, weights=self._weights)
        self._last = (q.copy(), _Poses(frames, motion, jac, inverse, None if self._weights is None else sums))
        return self._last[1]

    def _derivatives(
        self, frames: rp.PoseFrames, second: bool, weights: np.ndarray | None = None
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        g = self.geometry
        return rod_platform_derivatives.derivatives(
            frames.elbow, frames.hip, frames.frames, frames.platform, frames.rotation, frames.ok,
            g.rod_actuator.astype(np.int64), g.n_actuated, g.platform_point, g.length, g.tool,
            np.ascontiguousarray(self.rates.matrix), second,
            np.zeros(0) if weights is None else np.ascontiguousarray(weights, dtype=float),
        )  # fmt: skip

    def tool_points(self, q: np.ndarray) -> np.ndarray:
        """(N, 3) nominal tool points [m]."""
        return self._at(q).frames.points

    def linear(self, q: np.ndarray) -> np.ndarray:
        """(N, 6, k) d(tool point [m], platform rotation [rad]) / d parameters."""
        return self._at(q).jacobian

    def hessian(self, q: np.ndarray) -> np.ndarray:
        """(N, 6, k, k) second derivatives of (tool point [m], platform rotation vector [rad]), in
        closed form by implicit differentiation of the rod constraints (poses in chunks)."""
        q = np.ascontiguousarray(q, dtype=float)
        k = len(self.names)
        out = np.empty((len(q), 6, k, k))
        for lo in range(0, len(q), HESSIAN_CHUNK):
            frames = rp.pose_frames(self.geometry, q[lo : lo + HESSIAN_CHUNK])
            out[lo : lo + HESSIAN_CHUNK] = self._derivatives(frames, second=True)[2]
        return out

    def remainder(
        self, q: np.ndarray, centre: np.ndarray, half_width: np.ndarray, rotation: bool = False
    ) -> np.ndarray:
        """(N,) bound of ``|exact - linear|`` [m or rad] over the box: the second-order term of
        the closed-form Hessian, with the safety factor (as :func:`hessian_remainder`, summed in
        the kernel without holding the Hessian)."""
        part = slice(3, 6) if rotation else slice(0, 3)
        a = _weights(centre, half_width)
        at = self._at(q)
        if at.sums is not None and self._weights is not None and np.array_equal(a, self._weights):
            sums = at.sums
        else:
            sums = self._derivatives(at.frames, second=False, weights=a)[3]
        out: np.ndarray = REMAINDER_SAFETY * np.linalg.norm(0.5 * sums[:, part], axis=1) + REMAINDER_FLOOR
        return out

    def exact(self, q: np.ndarray, deviations: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(N, M, 3) exact tool-point errors [m] of the variants ``deviations`` (N, M, k) at poses
        ``q``, and (N, M) solved. Each (pose, variant) is solved by Newton from its first-order
        prediction (compiled, parallel over rows)."""
        n, m, k = deviations.shape
        at = self._at(q)
        f = at.frames
        g = self.geometry
        common = (
            f.elbow, f.hip, f.frames, f.platform, f.rotation, g.rod_actuator.astype(np.int64), g.n_actuated,
            g.platform_point, g.length, g.tool, self._polished, self._tilt_cos, at.inverse,
        )  # fmt: skip
        matrix = self.rates.matrix
        if n > 1 and (deviations == deviations[:1]).all():  # the same variants at every pose
            dev = np.ascontiguousarray(deviations[0], dtype=float)
            points, ok = kernels.solve_grid(np.arange(n), dev @ matrix.T, at.motion, dev, *common)
        else:
            error, ok = self.exact_rows(q, np.repeat(np.arange(n), m), deviations.reshape(n * m, k))
            return error.reshape(n, m, 3), ok.reshape(n, m)
        return points - f.points[:, None, :], ok & f.ok[:, None]

    def exact_rows(self, q: np.ndarray, pose: np.ndarray, deviations: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(R, 3) exact tool-point errors [m] of rows: variant ``deviations[r]`` (R, k) at pose
        ``q[pose[r]]``, and (R,) solved: as :meth:`exact` without padding every pose to one count."""
        at = self._at(q)
        f = at.frames
        g = self.geometry
        dev = np.ascontiguousarray(deviations, dtype=float)
        pose = np.ascontiguousarray(pose, dtype=np.int64)
        points, ok = kernels.solve_rows(
            pose, dev, np.ascontiguousarray(self.rates.matrix), at.motion, f.elbow, f.hip, f.frames, f.platform,
            f.rotation,
            g.rod_actuator.astype(np.int64), g.n_actuated, g.platform_point, g.length, g.tool,
            self._polished, self._tilt_cos, at.inverse,
        )  # fmt: skip
        return points - f.points[pose], ok & f.ok[pose]


@dataclass(frozen=True)
class _Poses:
    frames: rp.PoseFrames
    motion: np.ndarray  # (N, 6, k) first-order platform motion (dp, theta) per parameter
    jacobian: np.ndarray  # (N, 6, k) first-order error (tool point, rotation) per parameter
    inverse: np.ndarray  # (N, 6, 6) inverse constraint Jacobian of the nominal pose
    sums: np.ndarray | None  # (N, 6) second-order sums of the model's box (None without a box)


#: the PoseFrames fields with a row per pose
_PER_POSE = ("elbow", "frames", "platform", "rotation", "points", "ok")


def _block_of(known: np.ndarray, q: np.ndarray) -> slice | None:
    """The rows of ``known`` (N, n) that ``q`` (M, n) is, as a slice, if it is a contiguous
    block of them (as the worst case's chunks are), else None."""
    if q.ndim != 2 or known.ndim != 2 or q.shape[1] != known.shape[1] or not 0 < len(q) <= len(known):
        return None
    for start in np.flatnonzero(np.all(known == q[0], axis=1)):
        block = slice(int(start), int(start) + len(q))
        if block.stop <= len(known) and np.array_equal(known[block], q):
            return block
    return None


def _weights(centre: np.ndarray, half_width: np.ndarray) -> np.ndarray:
    """(k,) the largest deviation of each parameter over the box ``centre +- half_width`` [m]."""
    return np.ascontiguousarray(np.abs(np.asarray(centre, dtype=float)) + np.asarray(half_width, dtype=float))
