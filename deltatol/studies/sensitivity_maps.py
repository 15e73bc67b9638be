"""The sensitivity paper's (002) index maps over a plane of a Delta, in either Jacobian direction:
the presets, the plane, the paper's analytic Jacobians, the Sobol weights and one map.

See :mod:`deltatol.studies.sensitivity` (the study) for the two directions. Pure computation.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, replace

import numpy as np

from deltatol.errors import InvalidParameterError
from deltatol.kinematics import closed_form
from deltatol.kinematics import indices as sensitivity
from deltatol.kinematics.closed_form import DeltaGeometry
from deltatol.kinematics.robot import Robot
from deltatol.studies import papers

INDICES = ("manipulability", "manipulability_det", "dexterity", "kinematic_sensitivity", "weighted_sensitivity")
#: forward: joint rates -> platform velocity (dp/dq); inverse: platform velocity -> joint rates (dq/dp)
DIRECTIONS = ("forward", "inverse")
#: the maps shown for every direction and height
MAPPED = ("manipulability", "kinematic_sensitivity", "weighted_sensitivity")


@dataclass(frozen=True)
class SensitivityPreset:
    """The paper's sensitivity study of one Delta, as data.

    Attributes:
        robot: bundled name (or path) of the Delta.
        z: height of the main plane [m] (the paper does not give it).
        half: half-extent of the plane in x and y [m].
        heights: the planes of the direction x height study [m].
        actuator_uncertainty: half-width of each actuator's uniform error [rad or m], the forward
            direction's Sobol inputs.
        platform_uncertainty: half-width of each platform coordinate's uniform error [m], the
            inverse direction's Sobol inputs.
        grid: points per side of the plane (the paper's 40).
        base_samples: Saltelli base samples of the Sobol weights.
        design_span: each link's relative range in the design study (the paper's +-10 %).
        design_steps, design_grid: lengths per link and points per side of the design sweep.
        redesign_span, redesign_grid, redesign_evaluations: the redesign's relative bounds, points
            per side and largest number of maps.
    """

    robot: str
    z: float
    half: float
    heights: tuple[float, ...]
    actuator_uncertainty: float
    platform_uncertainty: float = 10e-6
    grid: int = papers.SENSITIVITY_GRID
    base_samples: int = 1024
    design_span: float = papers.DESIGN_SPAN
    design_steps: int = 11
    design_grid: int = 20
    redesign_span: float = 0.2
    redesign_grid: int = 16
    redesign_evaluations: int = 200


#: the bundled Deltas' presets. The revolute plane: z = -1.0 m, +-350 mm; six heights 0.1 m apart
#: from -0.8 m to -1.3 m (the whole square is usable, the motors within -40..80 deg, from -0.75 to
#: -1.05 m; at -1.3 m about 30 % of it; tests/studies/test_sensitivity.py checks this). The prismatic
#: plane: z = 0, +-70 mm (inside the Kossel Mini's 90 mm printable radius); six heights within
#: its sliders' travel (its maps do not depend on the height: vertical rails). Uncertainty: 0.01
#: deg per motor, 10 um per slider.
PRESETS = {
    "delta_revolute": SensitivityPreset(
        "delta_revolute",
        z=-1.0,
        half=0.35,
        heights=(-0.8, -0.9, -1.0, -1.1, -1.2, -1.3),
        actuator_uncertainty=float(np.radians(0.01)),
    ),
    "delta_prismatic": SensitivityPreset(
        "delta_prismatic",
        z=0.0,
        half=0.07,
        heights=(0.15, 0.10, 0.05, 0.0, -0.05, -0.10),
        actuator_uncertainty=10e-6,
    ),
}


#: the preset of each kind of actuation: a model's plane follows from its structure, not its name
KIND_PRESETS = {"revolute": PRESETS["delta_revolute"], "prismatic": PRESETS["delta_prismatic"]}


def preset_for(robot: Robot) -> SensitivityPreset:
    """The preset of the robot's kind of Delta (its closed-form structure), for this robot's
    description (its bundled name, else its file)."""
    from deltatol.description.bundled import bundled_robots
    from deltatol.errors import ModelError

    try:
        kind = robot.closed_form().kind
    except ModelError as exc:
        raise InvalidParameterError(
            "robot",
            robot.name,
            f"the sensitivity study needs a Delta-type model (delta_revolute or delta_prismatic): {exc}",
        ) from None
    name = robot.name if robot.name in bundled_robots() else str(robot.description.path)
    return replace(KIND_PRESETS[kind], robot=name)


def plane(z: float, half: float, n: int = papers.SENSITIVITY_GRID) -> np.ndarray:
    """(n^2, 3) points of an n x n grid on the plane z, x and y in [-half, half] [m]."""
    xs = np.linspace(-half, half, n)
    x, y = np.meshgrid(xs, xs, indexing="ij")
    return np.column_stack([x.ravel(), y.ravel(), np.full(x.size, z)])


def paper_matrices(geom: DeltaGeometry, q: np.ndarray, p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The paper's two matrices at poses ``q`` (N, 3) and platform points ``p`` (N, 3).

    Revolute (eqs. (15)-(17)): ``J_q theta_dot = K p_dot`` with ``J_q = diag((e_i x a_i) . b_i)``
    and ``K`` rows ``b_i^T`` (``a_i`` upper arm, ``b_i`` lower arm, ``e_i`` hip axis); returns
    ``(J_q, K)``. Prismatic (eqs. (8)-(10)): ``J_x p_dot = K rho_dot`` from ``|L_i|^2 = l_i^2``
    with rows ``L_i^T`` of components (x + ..., y + ..., z + rho_i) and ``K = diag(-(z +
    rho_i))``; with rho the slider height (upward, the paper's points downward) ``L_i`` has z
    component ``z - rho_i`` and ``K = diag(z - rho_i)``; returns ``(J_x, K)``. The extracted text
    garbles alpha, beta, gamma of eq. (10); the offsets used are those that make (9a) the
    gradient of (7) for this geometry.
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
        return jq[..., None] * np.eye(3)[None], b
    legs = attach - elbow  # L_i = p + c_i - a_i - rho_i e_z
    kq = p[:, None, 2] - q  # the z component of L_i: z - rho_i
    return legs, kq[..., None] * np.eye(3)[None]


def paper_jacobian(geom: DeltaGeometry, q: np.ndarray, p: np.ndarray, direction: str = "forward") -> np.ndarray:
    """The paper's analytic Jacobian (N, 3, 3) in ``direction`` (:data:`DIRECTIONS`).

    Revolute: ``forward = K^-1 J_q``, ``inverse = J_q^-1 K`` (the paper's own, after eq. (17)).
    Prismatic: ``forward = J_x^-1 K`` (the paper's own, after eq. (10)), ``inverse = K^-1 J_x``.
    See :func:`paper_matrices`.
    """
    _check_direction(direction)
    left, right = paper_matrices(geom, q, p)
    if geom.kind == "revolute":
        jq, k = left, right
        return np.linalg.solve(k, jq) if direction == "forward" else np.linalg.solve(jq, k)
    jx, k = left, right
    return np.linalg.solve(jx, k) if direction == "forward" else np.linalg.solve(k, jx)


def _check_direction(direction: str) -> None:
    if direction not in DIRECTIONS:
        raise InvalidParameterError("direction", direction, f"valid directions are {', '.join(DIRECTIONS)}")


@dataclass(frozen=True)
class SensitivityMap:
    """Index maps on a plane in one Jacobian direction. ``values[name]`` (N,) raw; NaN where the
    point is not usable.

    Attributes:
        points: (N, 3) plane points [m].
        q: (N, 3) their actuated joints [rad or m] (closed-form IK).
        ok: (N,) usable (reachable, inside the joint limits, not singular).
        reasons: why a point is not usable ("" where it is).
        values: index name -> (N,) values of the direction's Jacobian.
        weights: (N, 3) Sobol total-effect weights of the direction's inputs, normalised by their
            largest (the actuators forward, the platform coordinates inverse); NaN without them.
        parameter_rates: name -> (N,) |d tool / d parameter| [m/m] (the same in both directions).
        seconds: wall time [s].
        direction: ``forward`` or ``inverse`` (:data:`DIRECTIONS`).
    """

    points: np.ndarray
    q: np.ndarray
    ok: np.ndarray
    reasons: list[str]
    values: dict[str, np.ndarray]
    weights: np.ndarray
    parameter_rates: dict[str, np.ndarray]
    seconds: float
    direction: str = "forward"

    @property
    def z(self) -> float:
        """The plane's height [m]."""
        return float(self.points[0, 2])

    def normalised(self, name: str) -> np.ndarray:
        v = self.values[name]
        scaled: np.ndarray = v / np.nanmax(np.abs(v))
        return scaled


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
    n: int = papers.SENSITIVITY_GRID,
    z: float | None = None,
    half: float | None = None,
    uncertainty: np.ndarray | None = None,
    base_samples: int = 1024,
    geom: DeltaGeometry | None = None,
    direction: str = "forward",
    weighted: bool = True,
) -> SensitivityMap:
    """Every index on an n x n plane; unusable points (unreachable, outside limits, singular) marked.

    ``z`` and ``half`` [m] default to the preset of the robot's kind of Delta. ``direction``:
    ``forward`` (dp/dq) or ``inverse`` (dq/dp), see :data:`DIRECTIONS`. ``uncertainty``: the
    half-widths of the direction's inputs for the Sobol weights [rad or m] (default 0.01 deg per
    motor or 10 um per slider forward, 10 um per platform coordinate inverse); ``weighted=False``
    skips the weights (the weighted sensitivity is then NaN). ``geom`` replaces the robot's
    closed-form geometry (design studies vary it without rebuilding the Pinocchio model); joint
    limits and plane stay the robot's.
    """
    start = time.perf_counter()
    _check_direction(direction)
    if n < 1:
        raise InvalidParameterError("grid", n, "the grid needs at least 1 x 1 points")
    geom = geom if geom is not None else robot.closed_form()
    preset = KIND_PRESETS[geom.kind]
    points = plane(preset.z if z is None else z, preset.half if half is None else half, n)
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
    if direction == "inverse":
        jac = closed_form.inverse_jacobian(geom, q_safe, p_safe)
    jac_good = np.where(good[:, None, None], jac, np.eye(3)[None])
    if uncertainty is None:
        if direction == "forward":
            uncertainty = np.where(robot.solver.prismatic, 1e-5, np.radians(0.01))  # 10 um or 0.01 deg
        else:
            uncertainty = np.full(3, preset.platform_uncertainty)
    if weighted:
        weights = sobol_weights(jac_good, uncertainty, base_samples)
        weights = weights / weights.max(axis=1, keepdims=True)
    else:
        weights = np.full((len(points), 3), np.nan)
    values = {
        "manipulability": sensitivity.manipulability(jac_good),
        "manipulability_det": sensitivity.manipulability_determinant(jac_good),
        "dexterity": sensitivity.dexterity(jac_good),
        "kinematic_sensitivity": sensitivity.box_sensitivity(jac_good),
        "weighted_sensitivity": (
            sensitivity.box_sensitivity(jac_good, weights) if weighted else np.full(len(points), np.nan)
        ),
    }
    for key in values:
        values[key] = np.where(good, values[key], np.nan)
    # the leg parameters by the kind of actuation (a revolute Delta's hips, a prismatic one's rails)
    stems = ["base_radius" if geom.kind == "revolute" else "rail_radius", "platform_radius", "upper_arm", "lower_arm"]
    if geom.kind == "prismatic":
        stems.remove("upper_arm")
    names = [f"{s_}_{i}" for s_ in stems for i in (1, 2, 3)]
    g = closed_form.parameter_columns(geom, names, closed_form.parameter_jacobian(geom, q_safe, p_safe))
    rates = {name: np.where(good, np.linalg.norm(g[:, :, i], axis=1), np.nan) for i, name in enumerate(names)}
    return SensitivityMap(
        points, q, good, reasons.tolist(), values, weights, rates, time.perf_counter() - start, direction
    )


def radial_trend(points: np.ndarray, values: np.ndarray) -> float:
    """Spearman correlation of an index with the distance from the plane's centre (+1: grows outward)."""
    from scipy.stats import spearmanr

    r = np.hypot(points[:, 0], points[:, 1])
    ok = np.isfinite(values)
    return float(spearmanr(r[ok], values[ok]).statistic)
