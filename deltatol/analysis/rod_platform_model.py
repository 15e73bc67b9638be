"""The error model of Delta-type robots on the rod-platform fast path (exact, vectorised).

The as-built geometry of a deviation is the nominal one plus the parameter rates times it
(exact for parameters that enter the geometry affinely: every length of the bundled Deltas;
``parameter_rates`` says which). Each (pose, variant) pair is solved as its own geometry at
the zero pose: the pose's actuator motion is folded into the elbow points, so a batch of
pairs is one vectorised solve. Pure math, no I/O.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from .. import rod_platform as rp
from ..robot import Robot
from .error_model import hessian_remainder


class RodPlatformErrorModel:
    """Tool-point error of as-built variants of a rod-platform robot.

    Args:
        robot: the nominal robot (with ``robot.rod_platform``).
        names: the toleranced parameters.
        geometry: the extracted geometry; rates: its parameter rates.
    """

    def __init__(self, robot: Robot, names: list[str], geometry: rp.RodPlatform, rates: rp.ParameterRates) -> None:
        self.robot = robot
        self.names = list(names)
        self.geometry = geometry
        self.rates = rates

    @classmethod
    def for_robot(cls, robot: Robot, names: list[str]) -> RodPlatformErrorModel | None:
        """The model of ``robot``, or None when it has no rod-platform structure."""
        geometry = robot.rod_platform
        if geometry is None:
            return None
        return cls(robot, names, geometry, rp.parameter_rates(robot, names))

    def exactness(self, lower: np.ndarray, upper: np.ndarray) -> list[str]:
        """Parameters whose geometry rates are first order only (they do not enter affinely)."""
        del lower, upper
        return [n for n, a in zip(self.names, self.rates.affine, strict=True) if not a]

    def tool_points(self, q: np.ndarray) -> np.ndarray:
        """(N, 3) nominal tool points [m]."""
        points, _, _ = rp.forward(self.geometry, q)
        return points

    def linear(self, q: np.ndarray) -> np.ndarray:
        """(N, 6, k) d(tool point [m], platform rotation [rad]) / d parameters."""
        return rp.geometry_jacobian(self.geometry, q) @ self.rates.matrix

    def _linear_at(self, q: np.ndarray, deviation: np.ndarray) -> np.ndarray:
        return rp.geometry_jacobian(rp.perturbed(self.geometry, self.rates, deviation[None])[0], q) @ self.rates.matrix

    def remainder(
        self, q: np.ndarray, centre: np.ndarray, half_width: np.ndarray, rotation: bool = False
    ) -> np.ndarray:
        """(N,) bound of ``|exact - linear|`` [m]: the second-order term from forward differences
        of the first derivatives over the box's half-widths, with the safety factor."""
        part = slice(3, 6) if rotation else slice(0, 3)
        base = self.linear(q)[:, part]
        k = len(self.names)
        steps = np.where(half_width > 0, half_width, 1e-6)
        columns = []
        for i in range(k):
            d = np.zeros(k)
            d[i] = steps[i]
            columns.append((self._linear_at(q, d)[:, part] - base) / steps[i])
        hessian = np.stack(columns, axis=-1)
        return hessian_remainder(0.5 * (hessian + np.swapaxes(hessian, 2, 3)), centre, half_width)

    def exact(self, q: np.ndarray, deviations: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(N, M, 3) exact tool-point errors [m] of the variants ``deviations`` (N, M, k) at poses ``q``."""
        n, m, k = deviations.shape
        nominal = self.tool_points(q)
        if n > 1 and (deviations == deviations[:1]).all():  # the same variants at every pose: each at every pose
            points, _, ok = rp.forward(rp.perturbed(self.geometry, self.rates, deviations[0]), q)
            error = points.transpose(1, 0, 2) - nominal[:, None, :]
            return error, ok.T & np.isfinite(nominal).all(axis=1)[:, None]
        geoms = rp.perturbed(self.geometry, self.rates, deviations.reshape(n * m, k))
        geoms = _fold_pose(geoms, np.repeat(q, m, axis=0))
        points, _, ok = rp.forward(geoms, np.zeros((1, self.geometry.n_actuated)))
        error = points[:, 0].reshape(n, m, 3) - nominal[:, None, :]
        return error, ok[:, 0].reshape(n, m) & np.isfinite(nominal).all(axis=1)[:, None]


def _fold_pose(geoms: rp.RodPlatform, q: np.ndarray) -> rp.RodPlatform:
    """Geometries (B,) whose zero pose is pose ``q`` (B, A): each elbow moved by its actuator."""
    actuator = geoms.rod_actuator
    axes = geoms.axis[actuator]  # (6, 3)
    values = q[:, actuator]  # (B, 6)
    elbow = geoms.elbow
    prismatic = geoms.prismatic[actuator]  # (6,)
    moved = elbow + values[..., None] * axes[None] * prismatic[None, :, None]
    turned = _rotate(elbow, axes, np.where(prismatic[None], 0.0, values))
    return replace(geoms, elbow=np.where(prismatic[None, :, None], moved, turned))


def _rotate(points: np.ndarray, axes: np.ndarray, angles: np.ndarray) -> np.ndarray:
    """Rodrigues: ``points`` (B, 6, 3) turned about ``axes`` (6, 3) (unit) by ``angles`` (B, 6)."""
    c, s = np.cos(angles)[..., None], np.sin(angles)[..., None]
    k = np.broadcast_to(axes, points.shape)
    return points * c + np.cross(k, points) * s + k * (k * points).sum(axis=-1, keepdims=True) * (1 - c)
