"""Variant generation: parameter deviations drawn from a tolerance specification.

Every function returns an (M, k) array of deviations from nominal [m or rad], one row per
variant and one column per parameter of the spec; add them to the nominal values to get the
overrides that ``deltatol.load`` takes (:func:`overrides`).
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from deltatol._choices import MODES as MODES  # re-exported: defined without numpy for the CLI
from deltatol.arrays import all_corners, check_seed
from deltatol.errors import InvalidParameterError
from deltatol.limits import check_deviations
from deltatol.tolerance.spec import ToleranceSpec

if TYPE_CHECKING:
    from deltatol.kinematics.robot import Robot

MAX_CORNERS = 2**20


def sweep(spec: ToleranceSpec, n: int) -> np.ndarray:
    """One parameter at a time across its range in ``n`` evenly spaced samples, the others nominal.

    Rows ``i * n .. (i + 1) * n - 1`` sweep parameter ``i`` from its lower to its upper bound
    (the serial-robot paper's 10,001 samples: ``n = 10001``).
    """
    _check_count(n, "sweep samples")
    k = len(spec)
    check_deviations(k * n, k, "a sweep")
    out = np.zeros((k * n, k))
    for i, tol in enumerate(spec.tolerances):
        out[i * n : (i + 1) * n, i] = np.linspace(tol.lower, tol.upper, n)
    return out


def corners(spec: ToleranceSpec) -> np.ndarray:
    """Every corner of the tolerance box (2^k rows)."""
    if 2 ** len(spec) > MAX_CORNERS:
        raise InvalidParameterError(
            "corners", 2 ** len(spec), f"more than {MAX_CORNERS} corners; use worst_case for the exact worst one"
        )
    check_deviations(2 ** len(spec), len(spec), "the corners")
    corners: np.ndarray = spec.centre + all_corners(len(spec)) * spec.half_width
    return corners


def monte_carlo(spec: ToleranceSpec, n: int, seed: int = 0) -> np.ndarray:
    """``n`` seeded samples, each parameter from its own distribution, independently."""
    _check_count(n, "Monte Carlo samples")
    check_seed(seed)
    check_deviations(n, len(spec), "a Monte Carlo sample")
    rng = np.random.default_rng(seed)
    cols = []
    for tol in spec.tolerances:
        if tol.distribution == "uniform":
            cols.append(rng.uniform(tol.lower, tol.upper, n))
        elif tol.distribution == "normal":
            cols.append(rng.normal(tol.centre, tol.std, n))
        else:
            from scipy import stats  # here: its import costs 1-3 s that other distributions do not need

            a, b = (tol.lower - tol.centre) / tol.std, (tol.upper - tol.centre) / tol.std
            cols.append(stats.truncnorm.rvs(a, b, loc=tol.centre, scale=tol.std, size=n, random_state=rng))
    return np.stack(cols, axis=1)


def sobol(spec: ToleranceSpec, n: int, seed: int = 0) -> np.ndarray:
    """SALib's Sobol' (Saltelli) design over the box: ``n * (2k + 2)`` rows, for Sobol indices."""
    from SALib.sample import sobol as sobol_sample

    _check_count(n, "Sobol base samples")
    check_seed(seed)
    spec.require_width("a Sobol design")
    check_deviations(n * (2 * len(spec) + 2), len(spec), "a Sobol design")
    problem = {"num_vars": len(spec), "names": spec.names, "bounds": np.stack([spec.lower, spec.upper], 1).tolist()}
    return np.asarray(sobol_sample.sample(problem, n, calc_second_order=True, seed=seed))


def generate(spec: ToleranceSpec, mode: str, n: int = 0, seed: int = 0) -> np.ndarray:
    """Deviations of the named ``mode`` (one of :data:`MODES`)."""
    if mode == "sweep":
        return sweep(spec, n)
    if mode == "corners":
        return corners(spec)
    if mode == "monte-carlo":
        return monte_carlo(spec, n, seed)
    if mode == "sobol":
        return sobol(spec, n, seed)
    raise InvalidParameterError("mode", mode, f"valid modes are {', '.join(MODES)}")


def overrides(nominal: dict[str, float], spec: ToleranceSpec, deviations: np.ndarray) -> list[dict[str, float]]:
    """Parameter overrides (as ``deltatol.load`` takes them) of each deviation row."""
    return [{name: nominal[name] + float(d) for name, d in zip(spec.names, row, strict=True)} for row in deviations]


def write(
    robot: Robot,
    spec: ToleranceSpec,
    deviations: np.ndarray,
    out_dir: str | Path,
    progress: bool = False,
    texts: Callable[[list[dict[str, float]]], Iterable[tuple[int, str]]] | None = None,
) -> int:
    """One URDF per deviation row and ``index.csv`` (as-built values and deviations [m or rad]) in
    ``out_dir``, written whole: a rerun with fewer variants leaves no file of the previous one.
    ``texts`` makes the URDF texts from the variants' full overrides, as ``(index, text)`` in
    any order (``deltatol.analysis.distributed.urdf_texts`` on a cluster); default: expanded here, in
    order. Returns the number of variants written."""
    from tqdm import tqdm

    from deltatol.io.output import atomic_dir, write_csv, write_text

    nominal = robot.parameters
    every = overrides(nominal, spec, deviations)
    width = len(str(len(every)))
    files = [f"{robot.name}_{i:0{width}d}.urdf" for i in range(len(every))]
    full = [{**robot.overrides, **over} for over in every]
    made = texts(full) if texts is not None else ((i, robot.description.urdf(o)) for i, o in enumerate(full))
    rows = [
        [i, files[i], *(over[n] for n in spec.names), *(over[n] - nominal[n] for n in spec.names)]
        for i, over in enumerate(every)
    ]
    with atomic_dir(out_dir, "index.csv") as out:
        for i, text in tqdm(made, total=len(every), desc="variants", unit="urdf", disable=not progress):
            write_text(out / files[i], text)
        units = ["rad" if robot.description.kind(n) == "angle" else "m" for n in spec.names]
        header = [
            "variant",
            "file",
            *(f"{n}_{u}" for n, u in zip(spec.names, units, strict=True)),  # as-built values
            *(f"{n}_deviation_{u}" for n, u in zip(spec.names, units, strict=True)),
        ]
        write_csv(out / "index.csv", header, rows)
    return len(rows)


def _check_count(n: int, what: str) -> None:
    if not isinstance(n, (int, np.integer)) or n < 1:
        raise InvalidParameterError(what, n, "must be a whole number >= 1")
