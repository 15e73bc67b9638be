"""Study 2, the serial-robot paper: link-by-link tolerance sweeps of a 6-DOF arm.

A DH length is a translation along a frame axis that only the joint values orient, so the
tool point is affine in the lengths: ``p(q, l + dl) = p(q, l) + E(q) dl`` with the columns
of ``E`` unit vectors. Every swept row is therefore exact from one parameter Jacobian per
survey point (verified against Pinocchio FK of as-built models), and the deviation caused by
one link is ``|dl|``, whatever the pose. Pure computation: the CLI writes the files.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from .. import worst_case
from ..parameter_jacobian import ParameterJacobian
from ..robot import Robot
from ..rotations import rotation_angle
from ..tolerance import ToleranceSpec

LINKS = ["d1", "a1", "a2", "a3", "d4", "d6"]
#: the paper's delta_d1 of eq. (4) [m] and its Table 2 [mm], per robot
REFERENCE_TOLERANCE = {"abb_irb2600": 0.25e-3, "kuka_kr6": 0.167e-3}
PAPER_TABLE2_MM = {
    "abb_irb2600": {"d1": 0.25, "a1": 0.084, "a2": 0.393, "a3": 0.065, "d4": 0.447, "d6": 0.048},
    "kuka_kr6": {"d1": 0.167, "a1": 0.037, "a2": 0.135, "a3": 0.045, "d4": 0.147, "d6": 0.04},
}
#: the paper's ranking, most influential first
PAPER_RANKING = {
    "abb_irb2600": ["d4", "a2", "d1", "a1", "a3", "d6"],
    "kuka_kr6": ["d1", "d4", "a2", "a3", "a1", "d6"],
}
TWISTS = [f"twist_{i}" for i in range(1, 7)]
OFFSETS = [f"offset_{i}" for i in range(1, 7)]


def survey_points(robot: Robot, n: int = 12, seed: int = 0) -> np.ndarray:
    """(n, 6) seeded random joint values inside the joint limits [rad]."""
    if not isinstance(n, (int, np.integer)) or n < 1:
        from ..errors import InvalidParameterError

        raise InvalidParameterError("points", n, "the survey needs a whole number of points >= 1")
    return np.random.default_rng(seed).uniform(robot.lower, robot.upper, size=(n, robot.n_actuated))


@dataclass(frozen=True)
class Sweep:
    """All swept rows: point j, link k, sample s -> row ``(j * 6 + k) * n + s``.

    Attributes:
        q: (P, 6) survey points [rad].
        nominal: (P, 3) nominal tool points [m].
        columns: (P, 3, 6) d tool point / d link length (unit vectors).
        spec: the tolerances of the six links.
        samples: samples per link (the paper's 10,001).
    """

    q: np.ndarray
    nominal: np.ndarray
    columns: np.ndarray
    spec: ToleranceSpec
    samples: int
    seconds: float

    @property
    def n_rows(self) -> int:
        return self.q.shape[0] * len(LINKS) * self.samples

    def deviations(self) -> np.ndarray:
        """(P, 6, n) the swept deviations of each link [m]."""
        lin = np.linspace(self.spec.lower, self.spec.upper, self.samples).T  # (6, n)
        return np.broadcast_to(lin, (self.q.shape[0], *lin.shape))

    def positions(self) -> np.ndarray:
        """(P, 6, n, 3) as-built tool points of every row [m]."""
        dev = self.deviations()
        return self.nominal[:, None, None, :] + dev[..., None] * self.columns.transpose(0, 2, 1)[:, :, None, :]

    def deviation_norms(self) -> np.ndarray:
        """(P, 6, n) |as-built - nominal| of every row [m]."""
        return np.abs(self.deviations()) * np.linalg.norm(self.columns, axis=1)[:, :, None]


def sweep(robot: Robot, q: np.ndarray, spec: ToleranceSpec, samples: int = 10001) -> Sweep:
    """The swept rows of every link at the survey points ``q`` (exact: the lengths enter affinely)."""
    if not isinstance(samples, (int, np.integer)) or samples < 1:
        from ..errors import InvalidParameterError

        raise InvalidParameterError("samples", samples, "samples per link must be a whole number >= 1")
    start = time.perf_counter()
    pj = ParameterJacobian(robot, spec.names)
    full = robot.configurations(q)
    nominal = np.stack([robot.solver.tool(c) for c in full])
    columns = np.stack([pj.at(c)[:3] for c in full])
    return Sweep(q, nominal, columns, spec, samples, time.perf_counter() - start)


def verify_sweep(robot: Robot, result: Sweep, checks_per_link: int = 3) -> float:
    """Largest gap [m] between the swept rows and Pinocchio FK of as-built models, at each link's
    two ends and middle of its range (``checks_per_link`` 1: the lower end, 2: both ends), at
    every survey point."""
    gap = 0.0
    positions = result.positions()
    n = result.samples
    for k, tol in enumerate(result.spec.tolerances):
        checks = [
            (0, tol.lower),
            (n - 1, tol.upper),
            (n // 2, tol.lower + (tol.upper - tol.lower) * (n // 2) / max(n - 1, 1)),
        ]
        for s, dev in checks[:checks_per_link]:
            built = robot.variant(**{tol.name: robot.parameters[tol.name] + dev})
            exact = built.fk(result.q, check_limits=False)
            gap = max(gap, float(np.abs(exact - positions[:, k, s]).max()))
    return gap


def ranking(result: Sweep) -> list[tuple[str, float, float, int]]:
    """(link, tolerance [m], largest deviation over all rows [m], rank) sorted by rank."""
    worst = result.deviation_norms().max(axis=(0, 2))
    order = np.argsort(-worst, kind="stable")
    ranks = np.empty(len(order), dtype=int)
    ranks[order] = np.arange(1, len(order) + 1)
    rows = [(t.name, t.half_width, float(worst[i]), int(ranks[i])) for i, t in enumerate(result.spec.tolerances)]
    return sorted(rows, key=lambda r: r[3])


@dataclass(frozen=True)
class AllAtOnce:
    """Worst corner of the whole tolerance box at each survey point."""

    names: list[str]
    linear_position: np.ndarray  # (P,) [m]
    exact_position: np.ndarray  # (P,) [m], Pinocchio FK of the as-built model at that corner
    linear_orientation: np.ndarray  # (P,) [rad], worst corner for orientation
    exact_orientation: np.ndarray  # (P,) [rad]
    signs: np.ndarray  # (P, k) worst-position corners
    candidates: int  # sign vectors examined per point (vs 2^k corners)


def all_at_once(robot: Robot, q: np.ndarray, spec: ToleranceSpec) -> AllAtOnce:
    """Every named parameter at once: the exact worst corner of position and of orientation error."""
    names = spec.names
    pj = ParameterJacobian(robot, names)
    full = robot.configurations(q)
    jac = np.stack([pj.at(c) for c in full])  # (P, 6, k)
    pos_signs, pos_lin = worst_case.worst_corner(jac[:, :3], spec.centre, spec.half_width)
    rot_signs, rot_lin = worst_case.worst_corner(jac[:, 3:], spec.centre, spec.half_width)
    exact_pos = np.zeros(len(q))
    exact_rot = np.zeros(len(q))
    for j, conf in enumerate(full):
        nominal = robot.solver.tool_pose(conf)
        for signs, out, part in ((pos_signs[j, 0], exact_pos, "p"), (rot_signs[j, 0], exact_rot, "r")):
            dev = spec.centre + signs * spec.half_width
            built = robot.variant(**{n: robot.parameters[n] + d for n, d in zip(names, dev, strict=True)})
            built_conf = built.configurations(q[j], check_limits=False)[0]
            pose = built.solver.tool_pose(built_conf)
            if part == "p":
                out[j] = np.linalg.norm(pose.translation - nominal.translation)
            else:
                rel = nominal.rotation.T @ pose.rotation
                out[j] = rotation_angle(rel)
    cands = worst_case.candidate_signs(jac[:1, :3] * spec.half_width).shape[1]
    return AllAtOnce(names, pos_lin[:, 0], exact_pos, rot_lin[:, 0], exact_rot, pos_signs[:, 0], cands)
