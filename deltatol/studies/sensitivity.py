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

The maps live in :mod:`deltatol.studies.sensitivity_maps`, the design and the claims in
:mod:`deltatol.studies.sensitivity_design`; this module runs the study and re-exports both.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from deltatol.kinematics import closed_form
from deltatol.kinematics.robot import Robot, load
from deltatol.studies import papers
from deltatol.studies._progress import Bar, no_bar
from deltatol.studies.sensitivity_design import ClaimTable as ClaimTable
from deltatol.studies.sensitivity_design import DesignSweep as DesignSweep
from deltatol.studies.sensitivity_design import Redesign as Redesign
from deltatol.studies.sensitivity_design import claim_table as claim_table
from deltatol.studies.sensitivity_design import claims_of as claims_of
from deltatol.studies.sensitivity_design import design_sweep as design_sweep
from deltatol.studies.sensitivity_design import redesign as redesign
from deltatol.studies.sensitivity_maps import DIRECTIONS as DIRECTIONS
from deltatol.studies.sensitivity_maps import INDICES as INDICES
from deltatol.studies.sensitivity_maps import KIND_PRESETS as KIND_PRESETS
from deltatol.studies.sensitivity_maps import MAPPED as MAPPED
from deltatol.studies.sensitivity_maps import PRESETS as PRESETS
from deltatol.studies.sensitivity_maps import SensitivityMap as SensitivityMap
from deltatol.studies.sensitivity_maps import SensitivityPreset as SensitivityPreset
from deltatol.studies.sensitivity_maps import paper_jacobian as paper_jacobian
from deltatol.studies.sensitivity_maps import paper_matrices as paper_matrices
from deltatol.studies.sensitivity_maps import plane as plane
from deltatol.studies.sensitivity_maps import preset_for as preset_for
from deltatol.studies.sensitivity_maps import radial_trend as radial_trend
from deltatol.studies.sensitivity_maps import sensitivity_map as sensitivity_map
from deltatol.studies.sensitivity_maps import sobol_weights as sobol_weights

if TYPE_CHECKING:
    from deltatol.analysis.distributed import DaskChunks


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
