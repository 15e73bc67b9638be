"""Study 2, the serial-robot paper: link-by-link tolerance sweeps of a 6-DOF arm.

A DH length is a translation along a frame axis that only the joint values orient, so the
tool point is affine in the lengths: ``p(q, l + dl) = p(q, l) + E(q) dl`` with the columns
of ``E`` unit vectors. Every swept row is therefore exact from one parameter Jacobian per
survey point (verified against Pinocchio FK of as-built models), and the deviation caused by
one link is ``|dl|``, whatever the pose. A preset: the arm, the tolerances of eq. (4) from the
paper's delta d1 (Table 2), the 12 seeded survey points and 10,001 samples per link, and the
comparison with the paper's Table 2 and ranking. Beyond the paper, the worst corner of all six
lengths at once comes from the general engine (:func:`deltatol.analysis.engine.analyze`), with
twist and joint-offset errors too from the exact re-solve of the zonotope's worst corner on
as-built Pinocchio models. Pure computation: ``deltatol.folders.studies`` writes the files.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from deltatol.analysis.corners import zonotope as worst_case
from deltatol.kinematics.parameter_jacobian import ParameterJacobian
from deltatol.kinematics.robot import Robot
from deltatol.rotations import rotation_angle
from deltatol.studies import papers
from deltatol.studies._progress import Bar, no_bar
from deltatol.studies.compensation import ArmCompensation, compensate_arm
from deltatol.tolerance.spec import ToleranceSpec

LINKS = list(papers.SERIAL_LINKS)
TWISTS = [f"twist_{i}" for i in range(1, 7)]
OFFSETS = [f"offset_{i}" for i in range(1, 7)]


def survey_points(robot: Robot, n: int = papers.SERIAL_POINTS, seed: int = 0) -> np.ndarray:
    """(n, 6) seeded random joint values inside the joint limits [rad]."""
    if not isinstance(n, (int, np.integer)) or n < 1:
        from deltatol.errors import InvalidParameterError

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
        rows: int = self.q.shape[0] * len(LINKS) * self.samples
        return rows

    def deviations(self) -> np.ndarray:
        """(P, 6, n) the swept deviations of each link [m]."""
        lin = np.linspace(self.spec.lower, self.spec.upper, self.samples).T  # (6, n)
        return np.broadcast_to(lin, (self.q.shape[0], *lin.shape))

    def positions(self) -> np.ndarray:
        """(P, 6, n, 3) as-built tool points of every row [m]."""
        dev = self.deviations()
        built: np.ndarray = (
            self.nominal[:, None, None, :] + dev[..., None] * self.columns.transpose(0, 2, 1)[:, :, None, :]
        )
        return built

    def deviation_norms(self) -> np.ndarray:
        """(P, 6, n) |as-built - nominal| of every row [m]."""
        moved: np.ndarray = np.abs(self.deviations()) * np.linalg.norm(self.columns, axis=1)[:, :, None]
        return moved


def sweep(robot: Robot, q: np.ndarray, spec: ToleranceSpec, samples: int = papers.SERIAL_SAMPLES) -> Sweep:
    """The swept rows of every link at the survey points ``q`` (exact: the lengths enter affinely)."""
    if not isinstance(samples, (int, np.integer)) or samples < 1:
        from deltatol.errors import InvalidParameterError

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


def worst_lengths(robot: Robot, q: np.ndarray, spec: ToleranceSpec) -> AllAtOnce:
    """The worst corner of ``spec`` at each survey point ``q`` from the general engine (every
    corner solved exactly, proven; for lengths, whose edits are exact, the exact worst corner),
    position and rotation."""
    from deltatol.analysis.engine import analyze

    found = analyze(robot, spec, q)
    rot = found.worst_rotation
    if rot is None:
        from deltatol.errors import ModelError

        raise ModelError(f"{robot.name}: the engine reports no tool rotation (not a serial chain)")
    return AllAtOnce(
        spec.names,
        found.worst.linear,
        found.worst.error,
        rot.linear,
        rot.error,
        found.worst.signs,
        int(found.worst.candidates.max()),
    )


@dataclass(frozen=True)
class SerialLinksPreset:
    """The paper's survey of one arm, as data.

    Attributes:
        robot: bundled name (or path) of the arm.
        reference_tolerance: the paper's delta d1 [m]; eq. (4) scales it to the other links.
        points: survey points (seeded, uniform inside the joint limits); ``seed`` their seed.
        samples: samples per link over its tolerance range.
        angle_tolerance: +- on each twist and joint offset beyond the paper [rad].
        checks_per_link: as-built Pinocchio models per link that verify the swept rows (3: both
            ends and the middle of the range; 1: the lower end).
    """

    robot: str
    reference_tolerance: float
    points: int = papers.SERIAL_POINTS
    samples: int = papers.SERIAL_SAMPLES
    seed: int = 0
    angle_tolerance: float = float(np.radians(0.01))
    checks_per_link: int = 3

    def spec(self, robot: Robot) -> ToleranceSpec:
        """The six links' tolerances by the paper's eq. (4)."""
        return ToleranceSpec.proportional(
            robot.parameters, papers.SERIAL_REFERENCE_LINK, self.reference_tolerance, LINKS
        )

    @property
    def paper_table2_mm(self) -> dict[str, float]:
        return papers.SERIAL_TABLE2_MM[self.robot]

    @property
    def paper_ranking(self) -> list[str]:
        return list(papers.SERIAL_RANKING[self.robot])


#: the paper's two arms, delta d1 from its Table 2
PRESETS = {
    name: SerialLinksPreset(name, table[papers.SERIAL_REFERENCE_LINK] * 1e-3)
    for name, table in papers.SERIAL_TABLE2_MM.items()
}


@dataclass(frozen=True)
class SerialLinksResult:
    """Everything the serial-links study found for one arm (``deltatol.folders.studies`` writes it).

    Attributes:
        preset: what was run; robot: the nominal arm; spec: the six links' tolerances.
        sweep: the swept rows (exact); rows_seconds: time to compute them [s].
        sweep_gap: largest gap of the rows against Pinocchio FK of as-built models [m].
        ranking: (link, tolerance [m], largest deviation [m], rank), by rank.
        lengths: the worst corner of the six lengths at once per point (the engine).
        with_angles: the same with twist and joint-offset errors (exact re-solve).
        compensation: each point's worst length corner compensated in 6-D and in position.
        seconds: wall time of the whole study [s].
    """

    preset: SerialLinksPreset
    robot: Robot
    spec: ToleranceSpec
    sweep: Sweep
    rows_seconds: float
    sweep_gap: float
    ranking: tuple[tuple[str, float, float, int], ...]
    lengths: AllAtOnce
    with_angles: AllAtOnce
    compensation: ArmCompensation
    seconds: float


def run(preset: SerialLinksPreset, bar: Bar = no_bar) -> SerialLinksResult:
    """Run the survey of ``preset``; ``bar(description, total, unit)`` makes progress bars."""
    from deltatol.kinematics.robot import load

    started = time.perf_counter()
    robot = load(preset.robot)
    spec = preset.spec(robot)
    q = survey_points(robot, preset.points, preset.seed)
    result = sweep(robot, q, spec, preset.samples)
    rows_started = time.perf_counter()
    result.deviation_norms()  # the rows' cost, as the writers pay it
    result.positions()
    rows_seconds = time.perf_counter() - rows_started + result.seconds
    with bar("verify the rows on Pinocchio", 1, "run") as update:
        gap = verify_sweep(robot, result, preset.checks_per_link)
        update(1)
    ranked = tuple(ranking(result))
    lengths = worst_lengths(robot, q, spec)
    comp = compensate_arm(robot, q, spec.centre + lengths.signs * spec.half_width, spec.names)
    angles = ToleranceSpec.symmetric({n: preset.angle_tolerance for n in TWISTS + OFFSETS})
    with_angles = all_at_once(robot, q, ToleranceSpec(spec.tolerances + angles.tolerances))
    return SerialLinksResult(
        preset,
        robot,
        spec,
        result,
        rows_seconds,
        gap,
        ranked,
        lengths,
        with_angles,
        comp,
        time.perf_counter() - started,
    )
