"""Study 3, the sensitivity paper (002): index maps over a plane, Sobol weights, link-length design.

A preset: a Delta, the plane (parallel to xy; its height [m] and half-extent [m] are deltatol's
choice, the paper gives neither), the actuators' uncertainty for the Sobol weights, and the
paper's claims. Each plane point's actuated joints come from the closed-form IK (standard
working mode) and its Jacobian from the closed form (the fast path), cross-checked against
Pinocchio's closed-loop Jacobian and against the paper's own analytic forms.

Two Jacobian directions are mapped (:data:`DIRECTIONS`):

- ``forward``: joint rates to platform velocity, ``p_dot = J q_dot`` ([m/rad] or [m/m]), the
  Jacobian of deltatol (and of the paper's prismatic robot, ``J = J_x^-1 K`` after its eq. (10));
- ``inverse``: platform velocity to joint rates, ``q_dot = J^-1 p_dot`` ([rad/m] or [m/m]), the
  paper's revolute Jacobian ``J = J_q^-1 K`` (the line after its eq. (17)).

The indices of the inverse direction are those of ``J^-1``: its manipulability is the reciprocal
of the forward one, its dexterity the same, its kinematic sensitivity ``max |J^-1 v|`` over a
cube of platform displacements; its Sobol weights are those of equal, independent platform
displacement errors. Every claim of the paper is checked for both directions and several plane
heights (:class:`ClaimTable`). Pure computation: ``deltatol.folders.studies`` writes the files.
"""

from __future__ import annotations

import functools
import time
from collections.abc import Iterable
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING

import numpy as np
from scipy import optimize

from deltatol.errors import InvalidParameterError
from deltatol.kinematics import closed_form
from deltatol.kinematics import indices as sensitivity
from deltatol.kinematics.closed_form import DeltaGeometry
from deltatol.kinematics.robot import Robot, load
from deltatol.studies import papers
from deltatol.studies._progress import Bar, no_bar

if TYPE_CHECKING:
    from deltatol.analysis.distributed import DaskChunks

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
#: -1.05 m; at -1.3 m about 30 % of it; tests/test_sensitivity.py checks this). The prismatic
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


@dataclass(frozen=True)
class DesignSweep:
    """The plane's spread and mean of each index as one link length varies (the paper's Figs. 5, 6).

    Attributes:
        links: the varied links (shared lengths: all three legs at once).
        factors: (S,) length / nominal length.
        std: (L, I, S) standard deviation over the plane of index ``INDICES[i]`` with link ``l``
            at ``factors[s]`` times its nominal length.
        mean: (L, I, S) its mean over the plane.
        z: the plane's height [m]; direction: the Jacobian direction.
    """

    links: tuple[str, ...]
    factors: np.ndarray
    std: np.ndarray
    mean: np.ndarray
    z: float
    direction: str = "forward"

    def curve(self, link: str, index: str, statistic: str = "std") -> np.ndarray:
        """(S,) the ``std`` or ``mean`` of ``index`` over the plane along the sweep of ``link``."""
        values = self.std if statistic == "std" else self.mean
        return values[self.links.index(link), INDICES.index(index)]

    def slope(self, link: str, index: str = "kinematic_sensitivity") -> float:
        """Relative change of the plane's mean ``index`` from the shortest to the longest ``link``
        (the design claims' sign), against the nominal design's mean."""
        curve = self.curve(link, index, "mean")
        return float((curve[-1] - curve[0]) / curve[len(curve) // 2])


def design_sweep(
    robot: Robot,
    links: tuple[str, ...] | None = None,
    span: float = papers.DESIGN_SPAN,
    steps: int = 11,
    n: int = 20,
    z: float | None = None,
    half: float | None = None,
    direction: str = "forward",
    weighted: bool = True,
    map_chunks: DaskChunks | None = None,
) -> DesignSweep:
    """Standard deviation and mean over the plane of each index as one link length varies by
    +-``span`` (the paper's Figs. 5 and 6): the paper's two links of the robot's kind of Delta
    unless ``links`` are given. ``map_chunks`` runs the maps on a Dask cluster (each map is a
    pure function of the robot and its lengths: the same bits as in this process)."""
    geom0 = robot.closed_form()
    links = links or papers.DESIGN_LINKS[geom0.kind]
    factors = np.linspace(1 - span, 1 + span, steps)
    std = np.zeros((len(links), len(INDICES), steps))
    mean = np.zeros_like(std)
    tasks = [(li, s, link, float(f)) for li, link in enumerate(links) for s, f in enumerate(factors)]
    fn = functools.partial(_sweep_maps, n=n, z=z, half=half, direction=direction, weighted=weighted)
    if map_chunks is None:
        done: Iterable[tuple[int, list[tuple[int, int, np.ndarray, np.ndarray]]]] = [(0, fn(robot, tasks))]
    else:
        step = max(1, -(-len(tasks) // map_chunks.parts))
        done = map_chunks.on_robot(fn, [tasks[i : i + step] for i in range(0, len(tasks), step)])
    for _, rows in done:
        for li, s, std_i, mean_i in rows:
            std[li, :, s], mean[li, :, s] = std_i, mean_i
    plane_z = KIND_PRESETS[geom0.kind].z if z is None else z
    return DesignSweep(tuple(links), factors, std, mean, plane_z, direction)


def _sweep_maps(
    robot: Robot,
    tasks: list[tuple[int, int, str, float]],
    n: int,
    z: float | None,
    half: float | None,
    direction: str,
    weighted: bool,
) -> list[tuple[int, int, np.ndarray, np.ndarray]]:
    """The design sweep's maps of ``tasks`` (link index, step, link, length factor): per task,
    the (I,) standard deviations and means over the plane of :data:`INDICES` (NaN where no
    point is usable)."""
    out = []
    for li, s, link, factor in tasks:
        geom = _scaled(robot, (link,), np.array([robot.parameters[link] * factor]))
        m = sensitivity_map(
            robot, n=n, z=z, half=half, base_samples=256, geom=geom, direction=direction, weighted=weighted
        )
        std = np.full(len(INDICES), np.nan)
        mean = np.full(len(INDICES), np.nan)
        for ii, idx in enumerate(INDICES):
            values = m.values[idx]
            if np.isfinite(values).any():
                std[ii], mean[ii] = float(np.nanstd(values)), float(np.nanmean(values))
        out.append((li, s, std, mean))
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
    links = papers.DESIGN_LINKS[robot.closed_form().kind]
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


@dataclass(frozen=True)
class ClaimTable:
    """Every claim of the paper checked for each Jacobian direction and plane height.

    Attributes:
        claims: (C,) what the paper says, e.g. ``manipulability grows to the edges``.
        kinds: (C,) ``trend`` (a map's centre-to-edge trend: the value is the Spearman correlation
            of the index with the distance from the plane's centre) or ``design`` (a link's effect:
            the value is the relative change of the plane's mean kinematic sensitivity from the
            shortest to the longest link of the +-10 % sweep).
        subjects: (C,) the index or the link.
        expected: (C,) the sign the paper claims (+1 grows, -1 falls).
        directions: (D,) the Jacobian directions (:data:`DIRECTIONS`).
        heights: (H,) the planes' heights [m].
        values: (C, D, H) the values (see ``kinds``).
        holds: (C, D, H) True where the value has the claimed sign.
        usable: (H,) fraction of each plane's points that are usable.
        paper_direction: the direction of the paper's own Jacobian for this kind of Delta.
    """

    claims: tuple[str, ...]
    kinds: tuple[str, ...]
    subjects: tuple[str, ...]
    expected: np.ndarray
    directions: tuple[str, ...]
    heights: np.ndarray
    values: np.ndarray
    holds: np.ndarray
    usable: np.ndarray
    paper_direction: str

    def value(self, claim: int, direction: str, z: float) -> float:
        return float(self.values[claim, self.directions.index(direction), self._height(z)])

    def held(self, claim: int, direction: str, z: float) -> bool:
        return bool(self.holds[claim, self.directions.index(direction), self._height(z)])

    def _height(self, z: float) -> int:
        i = int(np.argmin(np.abs(self.heights - z)))
        if abs(self.heights[i] - z) > 1e-9:
            raise InvalidParameterError(
                "z", z, f"the table's heights are {', '.join(f'{h:g}' for h in self.heights)} m"
            )
        return i

    def all_hold(self, direction: str, z: float) -> bool:
        """True where every claim holds for that direction and height."""
        return bool(self.holds[:, self.directions.index(direction), self._height(z)].all())


def claims_of(kind: str) -> list[tuple[str, str, str, int]]:
    """(claim, kind, subject, expected sign) of the paper for a ``revolute`` or ``prismatic`` Delta."""
    words = {1: "grows", -1: "falls"}
    out = [(f"{index} {words[sign]} to the edges", "trend", index, sign) for index, sign in papers.TRENDS[kind].items()]
    out += [
        (f"sensitivity {words[sign]} with a longer {link}", "design", link, sign)
        for link, sign in papers.DESIGN_TRENDS[kind].items()
    ]
    return out


def claim_table(
    kind: str, planes: dict[tuple[str, float], SensitivityMap], sweeps: dict[tuple[str, float], DesignSweep]
) -> ClaimTable:
    """The claims of a ``kind`` of Delta from the maps and design sweeps keyed by (direction, z)."""
    claims = claims_of(kind)
    heights = np.array(sorted({z for _, z in planes}, reverse=True))
    values = np.full((len(claims), len(DIRECTIONS), len(heights)), np.nan)
    usable = np.zeros(len(heights))
    for d, direction in enumerate(DIRECTIONS):
        for h, z in enumerate(heights):
            m = planes[direction, z]
            usable[h] = float(m.ok.mean())
            for c, (_, what, subject, _) in enumerate(claims):
                if what == "trend":
                    values[c, d, h] = radial_trend(m.points, m.values[subject])
                else:
                    values[c, d, h] = sweeps[direction, z].slope(subject)
    expected = np.array([sign for *_, sign in claims])
    holds = np.sign(values) == expected[:, None, None]
    return ClaimTable(
        tuple(c for c, *_ in claims),
        tuple(w for _, w, *_ in claims),
        tuple(s for _, _, s, _ in claims),
        expected,
        DIRECTIONS,
        heights,
        values,
        holds,
        usable,
        papers.JACOBIAN_DIRECTION[kind],
    )


@dataclass(frozen=True)
class SensitivityResult:
    """Everything the sensitivity study found for one Delta (``deltatol.folders.studies`` writes it).

    Attributes:
        preset: what was run.
        robot: the nominal robot.
        map: the main plane's maps, forward direction (the study's tables and figures).
        pinocchio_gap: largest |closed-form - Pinocchio closed-loop Jacobian| on about 25 points.
        paper_gap: largest |paper's analytic - closed-form Jacobian| over the plane, forward.
        paper_inverse_gap: the same for the inverse direction.
        trends: index -> Spearman correlation of the main map with the distance from the centre.
        sweep: the design sweep on the main plane, forward.
        redesign: the optimised link lengths.
        planes: (direction, z) -> the maps of every direction and height.
        claims: the paper's claims for every direction and height.
        seconds: wall time of the whole study [s].
    """

    preset: SensitivityPreset
    robot: Robot
    map: SensitivityMap
    pinocchio_gap: float
    paper_gap: float
    paper_inverse_gap: float
    trends: dict[str, float]
    sweep: DesignSweep
    redesign: Redesign
    planes: dict[tuple[str, float], SensitivityMap]
    claims: ClaimTable
    seconds: float

    @property
    def kind(self) -> str:
        """``revolute`` or ``prismatic``: the Delta's kind of actuation, from its structure."""
        return self.robot.closed_form().kind

    def design_claims(self) -> dict[str, tuple[int, int, bool]]:
        """link -> (sign of the mean sensitivity's change on the main plane, forward; the paper's
        sign; agrees)."""
        out = {}
        for link, sign in papers.DESIGN_TRENDS[self.kind].items():
            curve = self.sweep.curve(link, "kinematic_sensitivity", "mean")
            found = int(np.sign(curve[-1] - curve[0]))
            out[link] = (found, sign, found == sign)
        return out


def sweep_seconds(robot: Robot, preset: SensitivityPreset) -> float:
    """Rough time [s] in this process of the study's design sweeps (``distributed``'s size rule):
    the main sweep's weighted maps and each direction and height's two unweighted ends."""
    from deltatol.analysis import distributed

    links = len(papers.DESIGN_LINKS[robot.closed_form().kind])
    points = preset.design_grid**2
    claims = len(DIRECTIONS) * len(preset.heights) * links * 2
    return distributed.design_seconds(links * preset.design_steps, points, 256) + distributed.design_seconds(
        claims, points, 0
    )


def run(preset: SensitivityPreset, bar: Bar = no_bar, map_chunks: DaskChunks | None = None) -> SensitivityResult:
    """Run the study of ``preset``; ``bar(description, total, unit)`` makes progress bars;
    ``map_chunks`` runs the design sweeps' maps on a Dask cluster (the same bits)."""
    started = time.perf_counter()
    robot = load(preset.robot)
    geom = robot.closed_form()
    sensitivity_map(robot, n=2)  # the first call imports SALib: keep that out of the timed map
    uncertainty = {
        "forward": np.full(3, preset.actuator_uncertainty),
        "inverse": np.full(3, preset.platform_uncertainty),
    }
    main = sensitivity_map(
        robot,
        n=preset.grid,
        z=preset.z,
        half=preset.half,
        uncertainty=uncertainty["forward"],
        base_samples=preset.base_samples,
    )
    sub = np.flatnonzero(main.ok)[:: max(1, int(main.ok.sum()) // 25)]
    pin_gap = (
        float(np.abs(robot.jacobian(main.q[sub]) - closed_form.jacobian(geom, main.q[sub])).max()) if sub.size else 0.0
    )
    paper_gap = paper_inverse_gap = 0.0
    if main.ok.any():
        q_ok, p_ok = main.q[main.ok], main.points[main.ok]
        paper_gap = float(np.abs(paper_jacobian(geom, q_ok, p_ok) - closed_form.jacobian(geom, q_ok)).max())
        paper_inverse_gap = float(
            np.abs(paper_jacobian(geom, q_ok, p_ok, "inverse") - closed_form.inverse_jacobian(geom, q_ok)).max()
        )
    trends = {idx: radial_trend(main.points, main.values[idx]) for idx in INDICES}
    with bar("design sweep", 1, "sweep") as update:
        sweep = design_sweep(
            robot, span=preset.design_span, steps=preset.design_steps, n=preset.design_grid, map_chunks=map_chunks
        )
        update(1)
    planes: dict[tuple[str, float], SensitivityMap] = {}
    sweeps: dict[tuple[str, float], DesignSweep] = {}
    with bar("directions x heights", len(DIRECTIONS) * len(preset.heights), "plane") as update:
        for direction in DIRECTIONS:
            for z in preset.heights:
                if direction == "forward" and abs(z - preset.z) < 1e-12:
                    planes[direction, z] = main
                else:
                    planes[direction, z] = sensitivity_map(
                        robot, n=preset.grid, z=z, half=preset.half, uncertainty=uncertainty[direction],
                        base_samples=preset.base_samples, direction=direction,
                    )  # fmt: skip
                # the design claims need only the sweep's ends (the same lengths as the full sweep's)
                sweeps[direction, z] = design_sweep(
                    robot, span=preset.design_span, steps=2, n=preset.design_grid, z=z, half=preset.half,
                    direction=direction, weighted=False, map_chunks=map_chunks,
                )  # fmt: skip
                update(1)
    claims = claim_table(geom.kind, planes, sweeps)
    with bar("redesign", 1, "run") as update:
        red = redesign(
            robot, span=preset.redesign_span, n=preset.redesign_grid, max_evaluations=preset.redesign_evaluations
        )
        update(1)
    return SensitivityResult(
        preset,
        robot,
        main,
        pin_gap,
        paper_gap,
        paper_inverse_gap,
        trends,
        sweep,
        red,
        planes,
        claims,
        time.perf_counter() - started,
    )
