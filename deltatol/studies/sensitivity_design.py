"""Link-length design for the sensitivity paper (002): the sweep of one link (its Figs. 5, 6), a
redesign that minimises the mean sensitivity, and the paper's claims checked for each Jacobian
direction and plane height (:class:`ClaimTable`). Pure computation.
"""

from __future__ import annotations

import functools
from collections.abc import Iterable
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from scipy import optimize

from deltatol.errors import InvalidParameterError
from deltatol.kinematics import closed_form
from deltatol.kinematics.closed_form import DeltaGeometry
from deltatol.kinematics.robot import Robot
from deltatol.studies import papers
from deltatol.studies.sensitivity_maps import (
    DIRECTIONS,
    INDICES,
    KIND_PRESETS,
    SensitivityMap,
    radial_trend,
    sensitivity_map,
)

if TYPE_CHECKING:
    from deltatol.analysis.distributed import DaskChunks


def _scaled(robot: Robot, links: tuple[str, ...], lengths: np.ndarray) -> DeltaGeometry:
    """The robot's closed-form geometry with the named (shared) lengths set [m]."""
    geom = robot.closed_form()
    dev = np.array([[length - robot.parameters[k] for k, length in zip(links, lengths, strict=True)]])
    built = closed_form.perturbed(geom, list(links), dev)
    return DeltaGeometry(
        geom.kind, leg_angle=geom.leg_angle, **{f: getattr(built, f)[0] for f in closed_form.LEG_PARAMETERS}
    )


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
        curve: np.ndarray = values[self.links.index(link), INDICES.index(index)]
        return curve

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
