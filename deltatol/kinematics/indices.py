"""Kinematic performance indices of a Jacobian ``J`` (3 x 3, tool point from actuated joints).

Vectorised over poses: ``jac`` is (N, 3, 3). Pure math.

- Yoshikawa manipulability ``sqrt(det(J J^T))`` (the sensitivity paper writes ``|J J^T|``,
  the determinant itself: both are given);
- dexterity: the inverse condition number ``1 / kappa_2(J)`` in [0, 1];
- point-displacement kinematic sensitivity ``sigma_inf,2 = max ||J v||_2`` over
  ``||v||_inf <= 1`` (Cardou et al.), exact at the cube's vertices;
- weighted kinematic sensitivity: the same over the box ``|v_i| <= w_i``.
"""

from __future__ import annotations

import numpy as np

from deltatol.arrays import all_corners

SINGULAR_CONDITION = 1e8  # a Jacobian this ill-conditioned is reported as singular


def manipulability(jac: np.ndarray) -> np.ndarray:
    """Yoshikawa's sqrt(det(J J^T)) (N,) [m^3 per joint unit^3 for 3 x 3]."""
    out: np.ndarray = np.sqrt(np.abs(np.linalg.det(jac @ jac.transpose(0, 2, 1))))
    return out


def manipulability_determinant(jac: np.ndarray) -> np.ndarray:
    """det(J J^T) (N,): the paper's eq. (2) as printed."""
    out: np.ndarray = np.linalg.det(jac @ jac.transpose(0, 2, 1))
    return out


def condition_number(jac: np.ndarray) -> np.ndarray:
    s = np.linalg.svd(jac, compute_uv=False)
    with np.errstate(divide="ignore"):
        return np.where(s[:, -1] > 0, s[:, 0] / s[:, -1], np.inf)


def dexterity(jac: np.ndarray) -> np.ndarray:
    """1 / kappa_2(J) (N,): 1 isotropic, 0 singular."""
    s = np.linalg.svd(jac, compute_uv=False)
    return s[:, -1] / s[:, 0]


def box_sensitivity(jac: np.ndarray, weights: np.ndarray | None = None) -> np.ndarray:
    """max ||J v||_2 over |v_i| <= w_i (N,): exact, at the vertices of the box.

    ``weights`` (N, n) or (n,); all ones gives ``sigma_inf,2``.
    """
    n = jac.shape[2]
    w = np.ones(n) if weights is None else np.asarray(weights, dtype=float)
    corners = all_corners(n)[: 2 ** (n - 1)]  # v and -v give the same norm
    scaled = jac * (w[:, None, :] if w.ndim == 2 else w[None, None, :])
    out: np.ndarray = np.linalg.norm(np.einsum("ndk,mk->nmd", scaled, corners), axis=2).max(axis=1)
    return out


def singular(jac: np.ndarray) -> np.ndarray:
    """(N,) True where the Jacobian is singular or too ill-conditioned to trust."""
    out: np.ndarray = ~np.isfinite(jac).all(axis=(1, 2)) | (condition_number(np.nan_to_num(jac)) > SINGULAR_CONDITION)
    return out
