"""Identification of as-built parameters from measured tool positions, with observability.

Measurements: joint commands ``q`` (M, n) and tool points measured by, say, a laser tracker
(M, 3) [m]. Gauss-Newton on the parameters with Pinocchio's parameter Jacobians; the stacked
Jacobian's singular values tell which parameter combinations the measurements can see. A
combination in its null space (for a Delta: a hip radius and the platform radius of the same
leg, which enter only through their difference) is left at nominal, the minimum-norm choice.
Pure math.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from deltatol.arrays import as_rows
from deltatol.errors import (
    AssemblyError,
    IdentificationError,
    InvalidParameterError,
    ParameterConflictError,
    UnknownParameterError,
)
from deltatol.kinematics.parameter_jacobian import ParameterJacobian
from deltatol.kinematics.robot import Robot

RANK_TOLERANCE = 1e-8  # singular values below this fraction of the largest count as zero


@dataclass(frozen=True)
class Identification:
    """Result of :func:`identify`.

    Attributes:
        names: identified parameters.
        nominal, identified: (k,) values [m or rad].
        std: (k,) one-sigma uncertainty [m or rad] from the residuals; NaN if not identifiable.
        identifiable: (k,) parameters the measurements determine on their own.
        singular_values: of the stacked, parameter Jacobian at the solution [m per unit].
        null_space: (k, r) parameter combinations the measurements cannot see.
        rms_before, rms_after: RMS position residual of the nominal and identified models [m].
        iterations: Gauss-Newton iterations.
    """

    names: list[str]
    nominal: np.ndarray
    identified: np.ndarray
    std: np.ndarray
    identifiable: np.ndarray
    singular_values: np.ndarray
    null_space: np.ndarray
    rms_before: float
    rms_after: float
    iterations: int

    @property
    def rank(self) -> int:
        """How many parameter combinations the measurements identify."""
        return int(len(self.names) - self.null_space.shape[1])

    def overrides(self) -> dict[str, float]:
        """The identified values by parameter name [m or rad]."""
        return dict(zip(self.names, self.identified.tolist(), strict=True))


def identify(
    robot: Robot, q: object, measured: object, names: Sequence[str] | None = None, iterations: int = 8
) -> Identification:
    """Least-squares as-built parameters of ``robot`` from measurements ``(q, measured)``."""
    names = check_names(robot, names if names is not None else list(robot.parameters))
    q, _ = as_rows(q, robot.n_actuated, "q (measured poses' joints)")
    measured, _ = as_rows(measured, 3, "measured tool points")
    if q.shape[0] != measured.shape[0]:
        raise InvalidParameterError("measurements", (q.shape, measured.shape), "as many positions as joint rows")
    if 3 * q.shape[0] < len(names):
        raise InvalidParameterError(
            "measurements",
            q.shape[0],
            f"{q.shape[0]} poses give {3 * q.shape[0]} equations for {len(names)} parameters; "
            f"measure at least {int(np.ceil(len(names) / 3))} poses",
        )
    nominal = np.array([robot.parameters[n] for n in names])
    theta = nominal.copy()
    pj = ParameterJacobian(robot, names)
    model = robot
    residual0 = (measured - robot.fk(q, check_limits=False)).ravel()
    residual = residual0
    done = 0
    for done in range(1, iterations + 1):
        sol = model.solve_fk(q, check_limits=False)
        if not sol.ok.all():
            raise InvalidParameterError("measurements", sol.failed_rows, "the model does not assemble at these rows")
        residual = (measured - sol.value).ravel()
        jac = np.vstack([pj.rebind(model).at(c)[:3] for c in sol.configuration])
        u, s, vt = np.linalg.svd(jac, full_matrices=False)
        keep = s > RANK_TOLERANCE * s[0]
        step = vt[keep].T @ ((u[:, keep].T @ residual) / s[keep])
        theta = theta + step
        try:
            model = robot.variant(**dict(zip(names, theta.tolist(), strict=True)))
        except (InvalidParameterError, AssemblyError) as exc:
            start = float(np.sqrt(np.mean(residual0**2) * 3))
            raise IdentificationError(
                f"the fit diverged at iteration {done}: {exc}. The measurements do not fit this model "
                f"(RMS position residual {start * 1e6:.4g} um at nominal): check the columns' units, the joint "
                "zeros and that the points are the tool's"
            ) from None
        if np.abs(step).max() < 1e-13:
            break
    sol = model.solve_fk(q, check_limits=False)
    residual = (measured - sol.value).ravel()
    jac = np.vstack([pj.rebind(model).at(c)[:3] for c in sol.configuration])
    _, s, vt = np.linalg.svd(jac, full_matrices=False)
    keep = s > RANK_TOLERANCE * s[0]
    null = vt[~keep].T
    dof = max(1, residual.size - int(keep.sum()))
    sigma2 = float(residual @ residual) / dof
    cov = (vt[keep].T / s[keep] ** 2) @ vt[keep] * sigma2
    identifiable = np.all(np.abs(null) < 1e-6, axis=1) if null.size else np.ones(len(names), dtype=bool)
    std = np.where(identifiable, np.sqrt(np.clip(np.diag(cov), 0, None)), np.nan)

    def rms(r: np.ndarray) -> float:
        return float(np.sqrt(np.mean(r.reshape(-1, 3) ** 2) * 3))

    return Identification(names, nominal, theta, std, identifiable, s, null, rms(residual0), rms(residual), done)


def check_names(robot: Robot, names: object) -> list[str]:
    """The parameters to identify, checked: a non-empty list of the model's parameters, each once,
    no joint-range (limit) parameter, no parameter together with one whose default it follows."""
    if isinstance(names, str) or not isinstance(names, Sequence) or not names:
        raise IdentificationError(
            f"parameters to identify: {names!r}; give a non-empty list of parameter names, e.g. "
            f"{', '.join(default_parameters(robot)[:3])}"
        )
    desc = robot.description
    valid = list(robot.parameters)
    seen: list[str] = []
    for name in names:
        if not isinstance(name, str) or name not in robot.parameters:
            raise UnknownParameterError(str(name), valid, robot.name)
        if name in seen:
            raise ParameterConflictError([name, name], [name, name], f"parameter {name!r} is listed twice")
        if desc.role(name) == "limit":
            raise InvalidParameterError(
                name, name, "a joint-range (limit) parameter sets a joint limit; measurements cannot identify it"
            )
        seen.append(name)
    for name in seen:
        for leader in desc.leaders(name):
            if leader in seen:
                raise ParameterConflictError(
                    [leader, name],
                    [leader, name],
                    f"{leader!r} and {name!r} cannot be identified together: {leader!r} only sets the default of "
                    f"{', '.join(desc.followers(leader))}, and {name!r} follows it; identify one or the other",
                )
    return seen


def default_parameters(robot: Robot) -> list[str]:
    """What ``calibrate`` identifies unless told: a Delta's (by structure) per-leg lengths, else every
    length and offset parameter that does not just follow another (angles and joint-range limits
    are left out)."""
    if robot.rod_platform is not None:  # a Delta-type model, by its structure
        return [n for n in robot.parameters if n[-2:] in ("_1", "_2", "_3")]
    desc = robot.description
    return [
        n for n in robot.parameters if n not in desc.derived and desc.kind(n) != "angle" and desc.role(n) != "limit"
    ]
