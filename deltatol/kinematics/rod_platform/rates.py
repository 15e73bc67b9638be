"""Description parameters to rod-platform geometry: the rates d(geometry vector)/d(parameters),
from the geometry re-read from models built at stepped values, and first-order as-built
geometries. SI units.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from deltatol.description.structure import build_model
from deltatol.errors import ModelError
from deltatol.kinematics.rod_platform.geometry import (
    GEOMETRY_BLOCKS,
    RodPlatform,
    _block_shapes,
    displaced,
    geometry_vector,
)
from deltatol.kinematics.rod_platform.recognition import Mechanism, _cache, extract, geometry_of, why_not


def _difference(a: RodPlatform, b: RodPlatform) -> np.ndarray:
    """Geometry-vector difference a - b (rotations as world increments log(R_a R_b^T)); entries
    at or under ``_ROUNDING`` are rounding of the two expansions and taken as zero (a rotation
    rate of 1e-14 rad/m would otherwise switch on the kernels' base-rotation terms)."""
    d = geometry_vector(a) - geometry_vector(b)
    start = sum(int(np.prod(s)) for k, s in _block_shapes(a).items() if GEOMETRY_BLOCKS.index(k) < 4)
    rot = [pin.log3(ra @ rb.T) for ra, rb in zip(a.base_rotation, b.base_rotation, strict=True)]
    d[start : start + 3 * a.n_actuated] = np.concatenate(rot)
    d[np.abs(d) <= _ROUNDING] = 0.0
    difference: np.ndarray = d
    return difference


_RATE_STEP = {"length": 1e-3, "offset": 1e-3, "angle": 1e-5}  # [m], [m], [rad]
_AFFINE_TOL = 1e-12  # second difference [m or rad] under which a parameter counts as affine
_ROUNDING = 1e-13  # geometry differences [m or rad] at or under this are the expansions' rounding


@dataclass(frozen=True)
class ParameterRates:
    """d(geometry vector)/d(parameters) of a rod-platform robot.

    Attributes:
        names: the parameters (columns).
        matrix: (m, k) rates [geometry unit per parameter unit].
        affine: (k,) True where the parameter enters the geometry affinely (exact rates).
        curvature: (k,) largest second difference seen [per unit squared].
    """

    names: tuple[str, ...]
    matrix: np.ndarray
    affine: np.ndarray
    curvature: np.ndarray

    @property
    def affine_names(self) -> list[str]:
        return [n for n, a in zip(self.names, self.affine, strict=True) if a]

    @property
    def inert(self) -> list[str]:
        """The parameters that move no entry of the geometry (no actuator, rod, platform point
        or tool offset of the loops): they cannot move the tool at any pose."""
        return [n for n, col in zip(self.names, self.matrix.T, strict=True) if not np.any(col)]


def parameter_rates(robot: Mechanism, names: list[str] | None = None) -> ParameterRates:
    """Rates of the geometry vector w.r.t. description parameters, from the geometry re-extracted
    from models built at stepped values: where they enter affinely (the rates are then exact;
    the bundled lengths all do), for 4 or more parameters that each move few entries a sparse
    recovery from 3 or 5 probes that move them all (``_sparse_rates``), else forward differences,
    each followed by one probe of all parameters at once that must land on the affine
    prediction; else each parameter's central differences and a second difference telling
    which are affine. Computed once per robot and parameter."""
    geom = extract(robot)
    if geom is None:
        raise ModelError(f"{robot.name}: not a rod-platform model ({why_not(robot)})")
    names = list(robot.parameters) if names is None else list(names)
    known = _cache(robot).setdefault("parameter_rates", {})  # per parameter: its column is its own
    assert isinstance(known, dict)
    missing = [name for name in dict.fromkeys(names) if name not in known]
    if missing:
        known.update(
            _sparse_rates(robot, geom, missing)
            or _affine_rates(robot, geom, missing)
            or {n: _parameter_rate(robot, geom, n) for n in missing}
        )
    cols, affine, curv = zip(*(known[name] for name in names), strict=True) if names else ((), (), ())
    matrix = np.array(cols).T.reshape(geom.size, len(names))
    return ParameterRates(tuple(names), matrix, np.array(affine, dtype=bool), np.array(curv, dtype=float))


def _moved(robot: Mechanism, geom: RodPlatform, changes: dict[str, float]) -> np.ndarray:
    """Geometry-vector change from ``geom`` of the robot's description expanded with ``changes``
    [m or rad] on top of its overrides."""
    urdf = robot.description.urdf({**robot.overrides, **changes})
    return _difference(geometry_of(robot, build_model(urdf, robot.lock).model), geom)


#: the sparse recovery is tried from this many parameters, each geometry entry moved by at most
#: ``SPARSE_SUPPORT`` of them (below, it would save little)
SPARSE_FROM = 10
#: from this many parameters it is tried with each entry moved by one of them (a Delta's arm
#: lengths, each its own arm): 3 probes and the check, 4 expansions instead of k + 1
SPARSE_ONE_FROM = 4
#: random probes of the sparse recovery: every geometry entry moved by at most
#: ``SPARSE_SUPPORT`` = (probes - 1) // 2 parameters is then determined
SPARSE_PROBES = 5
SPARSE_SUPPORT = (SPARSE_PROBES - 1) // 2


def _sparse_rates(
    robot: Mechanism, geom: RodPlatform, names: list[str]
) -> dict[str, tuple[np.ndarray, bool, float]] | None:
    """The rates from expansions that move every parameter at once (random signs and sizes):
    3 probes where each geometry entry depends on one parameter (from ``SPARSE_ONE_FROM``
    parameters), else 2 more where each depends on at most ``SPARSE_SUPPORT`` of them (from
    ``SPARSE_FROM`` parameters: a Delta's leg lengths move their own leg, at most 2 of 15 per
    entry); then one more probe that must land on the affine prediction (to ``_AFFINE_TOL``),
    as ``_affine_rates``'s does: 4 or 6 expansions instead of k + 1. None (the caller takes
    ``_affine_rates``) for fewer parameters, denser entries, or a probe off the prediction."""
    if len(names) < SPARSE_ONE_FROM:
        return None
    largest = SPARSE_SUPPORT if len(names) >= SPARSE_FROM else min(1, SPARSE_SUPPORT)
    steps = np.array([_RATE_STEP[robot.description.kind(n)] for n in names])
    values = np.array([robot.parameters[n] for n in names])
    rng = np.random.default_rng(len(names) + 1)

    def probe() -> np.ndarray:
        out: np.ndarray = rng.uniform(0.5, 1.0, len(names)) * steps * rng.choice([-1.0, 1.0], len(names))
        return out

    def at(delta: np.ndarray) -> np.ndarray:
        return _moved(robot, geom, {n: float(v + d) for n, v, d in zip(names, values, delta, strict=True)})

    deltas: list[np.ndarray] = []
    moved: list[np.ndarray] = []
    for support in range(1, largest + 1):
        while len(deltas) < 2 * support + 1:  # the probes of a smaller support are kept
            deltas.append(probe())
            moved.append(at(deltas[-1]))
        rates = sparse_rows(np.array(deltas), np.array(moved).T, support, _AFFINE_TOL)
        if rates is None:
            continue
        check = probe()
        if np.abs(at(check) - rates @ check).max() > _AFFINE_TOL:
            return None
        return {n: (rates[:, j].copy(), True, 0.0) for j, n in enumerate(names)}
    return None


def sparse_rows(deltas: np.ndarray, moved: np.ndarray, support: int, tol: float) -> np.ndarray | None:
    """The (m, k) matrix ``G`` with ``moved = G deltas^T`` whose every row has at most
    ``support`` nonzeros, from P probes ``deltas`` (P, k) and their effects ``moved`` (m, P);
    None where a row has no such fit within ``tol`` or more than one of its smallest size
    (P >= 2 support + 1 random probes make the fit unique). Pure math."""
    m, k = moved.shape[0], deltas.shape[1]
    found = np.zeros((m, k))
    size = np.full(m, -1)  # support size of each row's fit (-1: none yet)
    fits = np.zeros(m, dtype=int)  # fits of that size
    for count in range(support + 1):
        open_rows = size < 0
        if not open_rows.any():
            break
        for cols in itertools.combinations(range(k), count):
            if not cols:  # the rows no parameter moves
                fits[open_rows & (np.abs(moved).max(axis=1) <= tol)] += 1
                continue
            a = deltas[:, cols]  # (P, count)
            x = np.linalg.lstsq(a, moved.T, rcond=None)[0]  # (count, m)
            ok = open_rows & (np.abs(a @ x - moved.T).max(axis=0) <= tol)
            fits[ok] += 1
            first = ok & (fits == 1)
            found[np.ix_(np.flatnonzero(first), np.array(cols))] = x[:, first].T
        size[open_rows & (fits > 0)] = count
    if (size < 0).any() or (fits > 1).any():
        return None
    return found


def _affine_rates(
    robot: Mechanism, geom: RodPlatform, names: list[str]
) -> dict[str, tuple[np.ndarray, bool, float]] | None:
    """Forward differences of every parameter, then one probe that moves them all at once (random
    signs and sizes): where it lands on the affine prediction (to ``_AFFINE_TOL``), the rates are
    exact (k + 1 expansions); else None (the caller takes each parameter's central differences).
    A sum of second-order terms that cancels at a random probe is the only way to fool it."""
    steps = np.array([_RATE_STEP[robot.description.kind(n)] for n in names])
    values = np.array([robot.parameters[n] for n in names])

    def at(changes: dict[str, float]) -> np.ndarray:
        return _moved(robot, geom, changes)

    cols = [at({n: v + h}) / h for n, v, h in zip(names, values, steps, strict=True)]
    rng = np.random.default_rng(len(names))
    probe = -rng.uniform(0.5, 1.0, len(names)) * steps * rng.choice([-1.0, 1.0], len(names))
    predicted = sum((p * c for p, c in zip(probe, cols, strict=True)), np.zeros(geom.size))
    moved = at({n: float(v + p) for n, v, p in zip(names, values, probe, strict=True)})
    if np.abs(moved - predicted).max() > _AFFINE_TOL:
        return None
    return {n: (c, True, 0.0) for n, c in zip(names, cols, strict=True)}


def _parameter_rate(robot: Mechanism, geom: RodPlatform, name: str) -> tuple[np.ndarray, bool, float]:
    """One parameter's column of :func:`parameter_rates`, whether it is affine, its curvature."""
    value = robot.parameters[name]
    step = _RATE_STEP[robot.description.kind(name)]

    def at(v: float, name: str = name) -> RodPlatform:
        urdf = robot.description.urdf({**robot.overrides, name: v})
        return geometry_of(robot, build_model(urdf, robot.lock).model)

    plus, minus = _difference(at(value + step), geom), _difference(at(value - step), geom)
    second = float(np.abs(plus + minus).max())
    if second <= _AFFINE_TOL:
        return (plus - minus) / (2 * step), True, second / step**2
    small = step * 1e-2  # not affine: a smaller step for the first-order rate
    col = (_difference(at(value + small), geom) - _difference(at(value - small), geom)) / (2 * small)
    return col, False, second / step**2


def perturbed(geom: RodPlatform, rates: ParameterRates | np.ndarray, deviations: object) -> RodPlatform:
    """As-built geometries (batch of M) for parameter ``deviations`` (M, k), first order in the rates
    (exact for affine parameters)."""
    matrix = rates.matrix if isinstance(rates, ParameterRates) else np.asarray(rates)
    dev = np.atleast_2d(np.asarray(deviations, dtype=float))
    return displaced(geom, dev @ matrix.T)
