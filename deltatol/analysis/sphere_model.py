"""The error model of Delta robots whose legs stay parallelograms of equal rods (closed form).

Such a robot is three spheres: the platform keeps its rotation and its origin is where the
spheres about the actuators' centres meet (:func:`deltatol.kinematics.rod_platform.spheres`). When the
nominal geometry has that form and every toleranced parameter keeps it (moves both rods of a
leg alike, turns no actuator's base), each (pose, variant) row is solved by trilateration
and the derivatives are the implicit ones of three sphere constraints
(:mod:`deltatol.analysis.sphere_kernels`): the same answers as the six-rod model
(:mod:`deltatol.analysis.rod_platform_model`) at a fraction of its cost. The choice follows
from the geometry, never from a model's name. Pure math, no I/O.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from deltatol.analysis import sphere_kernels as kernels
from deltatol.analysis.error_model import REMAINDER_FLOOR, REMAINDER_SAFETY
from deltatol.kinematics import rod_platform as rp
from deltatol.kinematics.robot import Robot

#: poses whose second derivatives are held at once (k = 15: 22 MB)
HESSIAN_CHUNK = 4096
#: base-rotation rates under this [rad per unit] are the rates' rounding (a 1 mm deviation turns
#: a base by under 1e-12 rad): such a parameter keeps the bases
TURN_RATE_TOL = 1e-9
#: the parameter step of the sphere rates (the form is affine in the geometry: any step is exact
#: to rounding) [geometry units]
_RATE_STEP = 1e-3


@dataclass(frozen=True)
class SphereRates:
    """Rates of the three-sphere form per unit parameter deviation: ``dw, du, dv`` (3, 3, k)
    [m per unit], ``dl`` (3, k) and the world tool offset's ``dt`` (3, k)."""

    dw: np.ndarray
    du: np.ndarray
    dv: np.ndarray
    dl: np.ndarray
    dt: np.ndarray


class SphereErrorModel:
    """Tool-point error of as-built variants of an equal-rod Delta, in closed form.

    Args:
        robot: the nominal robot.
        names: the toleranced parameters.
        geometry: its rod-platform geometry; rates: the parameter rates of that geometry.
        form: the nominal three-sphere form; sphere_rates: its rates.
        box: the tolerance box ``(centre, half_width)`` whose remainder will be asked for.
    """

    #: poses the worst-case search takes at once
    chunk = 1 << 16

    def __init__(
        self,
        robot: Robot,
        names: list[str],
        geometry: rp.RodPlatform,
        rates: rp.ParameterRates,
        form: rp.Spheres,
        sphere_rates: SphereRates,
        box: tuple[np.ndarray, np.ndarray] | None = None,
    ) -> None:
        self.robot = robot
        self.names = list(names)
        self.geometry = geometry
        self.rates = rates
        self.form = form
        self.sphere_rates = sphere_rates
        self._prismatic = np.ascontiguousarray(geometry.prismatic, dtype=np.bool_)
        self._weights = None if box is None else _weights(*box)
        self._last: tuple[bytes, _Poses] | None = None

    @classmethod
    def from_geometry(
        cls,
        robot: Robot,
        names: list[str],
        geometry: rp.RodPlatform,
        rates: rp.ParameterRates,
        box: tuple[np.ndarray, np.ndarray] | None = None,
    ) -> SphereErrorModel | None:
        """The model, or None when the nominal geometry or a parameter leaves the equal-rod form
        (unequal rods, a leg that is no parallelogram, a rate that turns an actuator's base)."""
        form = rp.spheres(rp.displaced(geometry, np.zeros((1, geometry.size))))
        if form is None or geometry.n_actuated != 3:
            return None
        if np.abs(rates.matrix[rp.block_rows(geometry, "base_rotation")]).max(initial=0.0) > TURN_RATE_TOL:
            return None
        step = _RATE_STEP * rates.matrix.T  # (k, m)
        if not len(names):
            return None
        plus, minus = rp.spheres(rp.displaced(geometry, step)), rp.spheres(rp.displaced(geometry, -step))
        if plus is None or minus is None:
            return None

        def rate(field: str) -> np.ndarray:
            slope: np.ndarray = (getattr(plus, field) - getattr(minus, field)) / (2 * _RATE_STEP)
            return slope

        dw, du, dv, dl, dt = (rate(f) for f in ("w", "u", "v", "radius", "tool"))
        sphere_rates = SphereRates(
            *(np.ascontiguousarray(np.moveaxis(x, 0, -1)) for x in (dw, du, dv, dl, dt))  # parameter axis last
        )
        nominal = rp.Spheres(*(np.ascontiguousarray(getattr(form, f)[0]) for f in ("w", "u", "v", "radius", "tool")))
        return cls(robot, names, geometry, rates, nominal, sphere_rates, box)

    def inert(self) -> list[str]:
        """The parameters that move none of the loops' geometry: they cannot move the tool."""
        return self.rates.inert

    def exactness(self, lower: np.ndarray, upper: np.ndarray) -> list[str]:
        """Parameters whose geometry rates are first order only (they do not enter affinely)."""
        del lower, upper
        return [n for n, a in zip(self.names, self.rates.affine, strict=True) if not a]

    # ------------------------------------------------------------------ per pose
    def _at(self, q: np.ndarray) -> _Poses:
        q = np.ascontiguousarray(q, dtype=float)
        key = q.tobytes()
        if self._last is None or self._last[0] != key:
            f = self.form
            p, ok = kernels.origins(q, f.w, f.u, f.v, f.radius, self._prismatic, self.geometry.branch)
            jac, _, sums = self._derivatives(q, p, ok, second=False, weights=self._weights)
            full = np.zeros((len(q), 6, jac.shape[2]))
            full[:, :3] = jac
            full[~ok | np.isnan(jac).any(axis=(1, 2)), 3:] = np.nan
            self._last = (key, _Poses(q, p, ok, p + f.tool, full, None if self._weights is None else sums))
        return self._last[1]

    def _derivatives(
        self, q: np.ndarray, p: np.ndarray, ok: np.ndarray, second: bool, weights: np.ndarray | None
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        f, r = self.form, self.sphere_rates
        return kernels.derivatives(
            q, p, ok, f.w, f.u, f.v, f.radius, self._prismatic, r.dw, r.du, r.dv, r.dl, r.dt, second,
            np.zeros(0) if weights is None else weights,
        )  # fmt: skip

    def tool_points(self, q: np.ndarray) -> np.ndarray:
        """(N, 3) nominal tool points [m] (NaN where the pose cannot be reached)."""
        at = self._at(q)
        return np.where(at.ok[:, None], at.points, np.nan)

    def linear(self, q: np.ndarray) -> np.ndarray:
        """(N, 6, k) d(tool point [m], platform rotation [rad]) / d parameters (the rotation
        rows are zero: these parameters keep the platform's rotation)."""
        return self._at(q).jacobian

    def hessian(self, q: np.ndarray) -> np.ndarray:
        """(N, 6, k, k) second derivatives of (tool point [m], rotation vector [rad]) (poses in chunks)."""
        q = np.ascontiguousarray(q, dtype=float)
        k = len(self.names)
        out = np.zeros((len(q), 6, k, k))
        at = self._at(q)
        for lo in range(0, len(q), HESSIAN_CHUNK):
            sub = slice(lo, lo + HESSIAN_CHUNK)
            hess = self._derivatives(q[sub], at.p[sub], at.ok[sub], second=True, weights=None)[1]
            out[sub, :3] = hess
            out[sub, 3:] = np.where(np.isnan(hess), np.nan, 0.0)
        return out

    def remainder(
        self, q: np.ndarray, centre: np.ndarray, half_width: np.ndarray, rotation: bool = False
    ) -> np.ndarray:
        """(N,) bound of ``|exact - linear|`` over the box [m]: the closed-form second-order term
        times the safety factor (0 beyond the floor for the rotation, which does not change)."""
        q = np.ascontiguousarray(q, dtype=float)
        if rotation:
            return np.full(len(q), REMAINDER_FLOOR)
        a = _weights(centre, half_width)
        at = self._at(q)
        if at.sums is not None and self._weights is not None and np.array_equal(a, self._weights):
            sums = at.sums
        else:
            sums = self._derivatives(q, at.p, at.ok, second=False, weights=a)[2]
        bound: np.ndarray = REMAINDER_SAFETY * np.linalg.norm(0.5 * sums, axis=1) + REMAINDER_FLOOR
        return bound

    def exact(self, q: np.ndarray, deviations: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(N, M, 3) exact tool-point errors [m] of the variants ``deviations`` (N, M, k) at poses
        ``q``, and (N, M) solved (trilateration)."""
        n, m, k = deviations.shape
        error, ok = self.exact_rows(q, np.repeat(np.arange(n), m), deviations.reshape(n * m, k))
        return error.reshape(n, m, 3), ok.reshape(n, m)

    def exact_rows(self, q: np.ndarray, pose: np.ndarray, deviations: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(R, 3) exact tool-point errors [m] of rows: variant ``deviations[r]`` (R, k) at pose
        ``q[pose[r]]``, and (R,) solved."""
        at = self._at(q)
        f, r = self.form, self.sphere_rates
        pose = np.ascontiguousarray(pose, dtype=np.int64)
        points, ok = kernels.solve_rows(
            pose, np.ascontiguousarray(deviations, dtype=float), at.q, f.w, f.u, f.v, f.radius, self._prismatic,
            r.dw, r.du, r.dv, r.dl, f.tool, r.dt, self.geometry.branch,
        )  # fmt: skip
        return points - at.points[pose], ok & at.ok[pose]


@dataclass(frozen=True)
class _Poses:
    q: np.ndarray  # (N, 3) the poses
    p: np.ndarray  # (N, 3) nominal platform origins [m]
    ok: np.ndarray  # (N,) solved
    points: np.ndarray  # (N, 3) nominal tool points [m]
    jacobian: np.ndarray  # (N, 6, k) first-order tool error and (zero) rotation per parameter
    sums: np.ndarray | None  # (N, 3) second-order sums of the model's box


def _weights(centre: np.ndarray, half_width: np.ndarray) -> np.ndarray:
    """(k,) the largest deviation of each parameter over the box ``centre +- half_width`` [m]."""
    return np.ascontiguousarray(np.abs(np.asarray(centre, dtype=float)) + np.asarray(half_width, dtype=float))
