"""Study 3, the sensitivity paper: index maps over a plane, Sobol weights, link-length design.

The plane is parallel to xy; each point's actuated joints come from the closed-form IK
(standard working mode) and its Jacobian from the closed form (the fast path), cross-checked
against Pinocchio's closed-loop Jacobian and against the paper's own analytic forms.
Pure computation.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
from scipy import optimize

from .. import closed_form, sensitivity
from ..closed_form import DeltaGeometry
from ..robot import Robot

#: the plane of each bundled Delta: height z [m] and half-extent in x and y [m]
PLANES = {"delta_revolute": (-1.0, 0.35), "delta_prismatic": (0.0, 0.07)}
#: the two link lengths of the paper's design study (Figs. 5 and 6)
DESIGN_LINKS = {"delta_revolute": ("upper_arm", "lower_arm"), "delta_prismatic": ("lower_arm", "platform_radius")}
INDICES = ("manipulability", "manipulability_det", "dexterity", "kinematic_sensitivity", "weighted_sensitivity")


def plane(z: float, half: float, n: int = 40) -> np.ndarray:
    """(n^2, 3) points of an n x n grid on the plane z, x and y in [-half, half] [m]."""
    xs = np.linspace(-half, half, n)
    x, y = np.meshgrid(xs, xs, indexing="ij")
    return np.column_stack([x.ravel(), y.ravel(), np.full(x.size, z)])


def paper_jacobian(geom: DeltaGeometry, q: np.ndarray, p: np.ndarray) -> np.ndarray:
    """The paper's analytic Jacobians: eqs. (15)-(17) (revolute) and (8)-(10) (prismatic).

    Revolute: ``J_q theta_dot = K p_dot`` with ``J_q = diag((e_i x a_i) . b_i)``, ``K`` rows
    ``b_i^T`` (``a_i`` upper arm, ``b_i`` lower arm, ``e_i`` hip axis): ``J = K^-1 J_q``.
    Prismatic: ``J_x p_dot = K rho_dot`` from ``|L_i|^2 = l_i^2`` with rows ``L_i^T`` of
    components (x + ..., y + ..., z + rho_i) and ``K = diag(-(z + rho_i))``; with rho the slider
    height (upward, the paper's points downward) ``L_i`` has z component ``z - rho_i`` and
    ``K = diag(z - rho_i)``. The extracted text garbles alpha, beta, gamma of eq. (10); the
    offsets used are those that make (9a) the gradient of (7) for this geometry.
    """
    u = geom.directions[None]
    tangent = np.stack([-np.sin(geom.leg_angle), np.cos(geom.leg_angle), np.zeros(3)], axis=1)[None]
    elbow, _ = closed_form.elbows(geom, q)
    attach = p[:, None, :] + geom.platform_radius[..., None] * u
    if geom.kind == "revolute":
        hip = geom.base_radius[..., None] * u
        a = elbow - hip
        b = attach - elbow
        # the hip axis e_i is the leg's tangent: a positive motor angle turns the arm downward
        jq = np.einsum("nij,nij->ni", np.cross(np.broadcast_to(tangent, a.shape), a), b)
        k = b
        return np.linalg.solve(k, jq[..., None] * np.eye(3)[None])
    legs = attach - elbow  # L_i = p + c_i - a_i - rho_i e_z
    jx = legs
    kq = p[:, None, 2] - q  # the z component of L_i: z - rho_i
    return np.linalg.solve(jx, kq[..., None] * np.eye(3)[None])


@dataclass(frozen=True)
class SensitivityMap:
    """Index maps on the plane. ``values[name]`` (N,) raw; NaN where the point is not usable."""

    points: np.ndarray
    q: np.ndarray
    ok: np.ndarray
    reasons: list[str]
    values: dict[str, np.ndarray]
    weights: np.ndarray  # (N, 3) Sobol total-effect weights of the actuators
    parameter_rates: dict[str, np.ndarray]  # name -> (N,) |d tool / d parameter| [m/m]
    seconds: float

    def normalised(self, name: str) -> np.ndarray:
        v = self.values[name]
        return v / np.nanmax(np.abs(v))


def sobol_weights(jac: np.ndarray, uncertainty: np.ndarray, base_samples: int = 512, seed: int = 0) -> np.ndarray:
    """Total-effect Sobol indices (N, n) of the actuators' errors on the tool-point error norm.

    Uncertainty model: actuator ``i`` errs uniformly and independently within
    ``+-uncertainty[i]`` [rad or m]; the output is the first-order position error ``|J dq|``.
    The Saltelli design comes from SALib; Jansen's estimator runs vectorised over every pose
    (SALib's ``analyze`` handles one output at a time; it cross-checks this in the tests).
    """
    from SALib.sample import sobol as sobol_sample

    n = jac.shape[2]
    problem = {"num_vars": n, "names": [f"q{i + 1}" for i in range(n)], "bounds": [[-u, u] for u in uncertainty]}
    x = np.asarray(sobol_sample.sample(problem, base_samples, calc_second_order=False, seed=seed))
    step = n + 2
    out = np.zeros((jac.shape[0], n))
    for lo in range(0, jac.shape[0], 128):  # chunks keep the (poses, samples, 3) array small
        y = np.linalg.norm(np.einsum("pdk,sk->psd", jac[lo : lo + 128], x), axis=2)
        ya = y[:, 0::step]
        yb = y[:, step - 1 :: step]
        var = np.var(np.concatenate([ya, yb], axis=1), axis=1)
        for i in range(n):
            yab = y[:, i + 1 :: step]
            out[lo : lo + 128, i] = 0.5 * np.mean((ya - yab) ** 2, axis=1) / var
    return out


def sensitivity_map(
    robot: Robot,
    n: int = 40,
    z: float | None = None,
    half: float | None = None,
    uncertainty: np.ndarray | None = None,
    base_samples: int = 1024,
    geom: DeltaGeometry | None = None,
) -> SensitivityMap:
    """Every index on an n x n plane; unusable points (unreachable, outside limits, singular) marked.

    ``geom`` replaces the robot's closed-form geometry (design studies vary it without
    rebuilding the Pinocchio model); joint limits and plane stay the robot's.
    """
    start = time.perf_counter()
    if n < 1:
        from ..errors import InvalidParameterError

        raise InvalidParameterError("grid", n, "the grid needs at least 1 x 1 points")
    z0, h0 = PLANES[robot.name]
    points = plane(z0 if z is None else z, h0 if half is None else half, n)
    geom = geom if geom is not None else robot.closed_form()
    q, ok = closed_form.inverse(geom, points)
    reasons = np.full(len(points), "", dtype=object)
    reasons[~ok] = "not reachable"
    inside = np.all((q >= robot.lower - 1e-12) & (q <= robot.upper + 1e-12), axis=1)
    reasons[ok & ~inside] = "outside the joint limits"
    q_safe = np.where(ok[:, None], q, robot.home[robot.solver.actuated_idx])
    p_safe = np.where(ok[:, None], points, closed_form.forward(geom, q_safe)[0])
    jac = closed_form.jacobian(geom, q_safe, p_safe)
    sing = sensitivity.singular(jac) & ok
    reasons[sing] = "singular Jacobian"
    good = reasons == ""
    jac_good = np.where(good[:, None, None], jac, np.eye(3)[None])
    if uncertainty is None:
        uncertainty = np.where(robot.solver.prismatic, 1e-5, np.radians(0.01))  # 10 um or 0.01 deg
    weights = sobol_weights(jac_good, uncertainty, base_samples)
    weights = weights / weights.max(axis=1, keepdims=True)
    values = {
        "manipulability": sensitivity.manipulability(jac_good),
        "manipulability_det": sensitivity.manipulability_determinant(jac_good),
        "dexterity": sensitivity.dexterity(jac_good),
        "kinematic_sensitivity": sensitivity.box_sensitivity(jac_good),
        "weighted_sensitivity": sensitivity.box_sensitivity(jac_good, weights),
    }
    for key in values:
        values[key] = np.where(good, values[key], np.nan)
    radius = "base_radius" if robot.name == "delta_revolute" else "rail_radius"
    stems = [radius, "platform_radius", "upper_arm", "lower_arm"]
    if geom.kind == "prismatic":
        stems.remove("upper_arm")
    names = [f"{s_}_{i}" for s_ in stems for i in (1, 2, 3)]
    g = closed_form.parameter_columns(geom, names, closed_form.parameter_jacobian(geom, q_safe, p_safe))
    rates = {name: np.where(good, np.linalg.norm(g[:, :, i], axis=1), np.nan) for i, name in enumerate(names)}
    return SensitivityMap(points, q, good, reasons.tolist(), values, weights, rates, time.perf_counter() - start)


def _scaled(robot: Robot, links: tuple[str, ...], lengths: np.ndarray) -> DeltaGeometry:
    """The robot's closed-form geometry with the named (shared) lengths set [m]."""
    geom = robot.closed_form()
    dev = np.array([[length - robot.parameters[k] for k, length in zip(links, lengths, strict=True)]])
    built = closed_form.perturbed(geom, list(links), dev)
    return DeltaGeometry(
        geom.kind, leg_angle=geom.leg_angle, **{f: getattr(built, f)[0] for f in closed_form.LEG_PARAMETERS}
    )


def radial_trend(points: np.ndarray, values: np.ndarray) -> float:
    """Spearman correlation of an index with the distance from the plane's centre (+1: grows outward)."""
    from scipy.stats import spearmanr

    r = np.hypot(points[:, 0], points[:, 1])
    ok = np.isfinite(values)
    return float(spearmanr(r[ok], values[ok]).statistic)


def design_sweep(
    robot: Robot, links: tuple[str, str] | None = None, span: float = 0.1, steps: int = 11, n: int = 20
) -> dict[str, np.ndarray]:
    """Standard deviation (``link:index``) and mean (``link:index:mean``) over the plane of each
    index as one link length varies by +-span (the paper's Figs. 5 and 6)."""
    links = links or DESIGN_LINKS[robot.name]
    factors = np.linspace(1 - span, 1 + span, steps)
    out: dict[str, np.ndarray] = {"factor": factors}
    for link in links:
        for idx in INDICES:
            out[f"{link}:{idx}"] = np.zeros(steps)
            out[f"{link}:{idx}:mean"] = np.zeros(steps)
        for s, f in enumerate(factors):
            geom = _scaled(robot, (link,), np.array([robot.parameters[link] * f]))
            m = sensitivity_map(robot, n=n, base_samples=256, geom=geom)
            for idx in INDICES:
                out[f"{link}:{idx}"][s] = float(np.nanstd(m.values[idx]))
                out[f"{link}:{idx}:mean"][s] = float(np.nanmean(m.values[idx]))
    return out


@dataclass(frozen=True)
class Redesign:
    links: tuple[str, ...]
    before: dict[str, float]  # link -> length [m]
    after: dict[str, float]
    objective_before: float
    objective_after: float
    indices_before: dict[str, float]  # mean of each index over the plane
    indices_after: dict[str, float]
    reachable_after: float  # fraction of plane points usable with the new design


def redesign(
    robot: Robot,
    objective: str = "kinematic_sensitivity",
    span: float = 0.2,
    n: int = 16,
    max_evaluations: int = 200,
) -> Redesign:
    """Link lengths within +-span minimising the plane's mean ``objective``, keeping it all reachable
    (``n`` x ``n`` plane points, at most ``max_evaluations`` maps in the optimiser)."""
    links = DESIGN_LINKS[robot.name]
    x0 = np.array([robot.parameters[k] for k in links])

    def evaluate(x: np.ndarray) -> tuple[float, float, dict[str, float]]:
        m = sensitivity_map(robot, n=n, base_samples=128, geom=_scaled(robot, links, x))
        frac = float(m.ok.mean())
        means = {k: float(np.nanmean(v)) for k, v in m.values.items()}
        return means[objective], frac, means

    def cost(x: np.ndarray) -> float:
        value, frac, _ = evaluate(x)
        return value * (1.0 + 1e3 * (1.0 - frac))  # every plane point must stay usable

    base, _, before = evaluate(x0)
    res = optimize.minimize(
        cost,
        x0,
        method="Powell",
        bounds=[(v * (1 - span), v * (1 + span)) for v in x0],
        options={"xtol": 1e-4, "ftol": 1e-6, "maxfev": max_evaluations},
    )
    best, frac, after = evaluate(res.x)
    x_best = res.x
    if not np.isfinite(best) or best > base or frac < 1.0:
        x_best, best, frac, after = x0, base, 1.0, before
    # check on the real model: the redesigned robot's xacro variant, its own maps
    built = robot.variant(**dict(zip(links, x_best.tolist(), strict=True)))
    check = sensitivity_map(built, n=n, base_samples=128)
    after = {k: float(np.nanmean(v)) for k, v in check.values.items()}
    return Redesign(
        links,
        dict(zip(links, x0.tolist(), strict=True)),
        dict(zip(links, x_best.tolist(), strict=True)),
        base,
        after[objective],
        before,
        after,
        float(check.ok.mean()),
    )
