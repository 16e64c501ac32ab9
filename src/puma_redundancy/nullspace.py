r"""Null-space bases N(q) of a full-row-rank task Jacobian J (m, n) and their derivatives.

Two constructions from the extended-Jacobian literature (Baillieul 1985; digest §3):

* **column split**, any redundancy r = n − m: J = [J_a J_b] with J_a the first m columns
  (square),

      N = [ −J_a⁻¹ J_b ; I_r ]   (n, r),
      ∂N/∂q_k = [ −J_a⁻¹ (∂J_a/∂q_k N_top + ∂J_b/∂q_k) ; 0 ]

  (from ∂J/∂q_k N + J ∂N/∂q_k = 0 with the lower block constant). It needs J_a
  invertible: it fails where the first m columns lose rank even if J does not.
* **signed minors**, one degree of redundancy only (n = m + 1):

      N_i = (−1)^(i+1) det(J without column i)   (i = 1..n),

  the cofactors of an appended row, so J N = 0 (a matrix with a repeated row has zero
  determinant). For m = 2: N = [J12 J23 − J13 J22, J13 J21 − J11 J23, J11 J22 − J12 J21].
  It vanishes only where J itself loses rank (all minors zero). Its derivative is exact
  by multilinearity of det in the columns: ∂ det A = Σ_c det(A with column c replaced by
  ∂A_c), no inverse needed.

Derivatives take the kinematic Hessian H[:, i, k] = ∂J_i/∂q_k (m, n, n)
(:meth:`RobotModel.jacobian_hessian`) and return dN[:, :, k] = ∂N/∂q_k, shape (n, r, n).
Units: the split N is dimensionless; the minors N is in (m/rad)^m.
"""

from __future__ import annotations

import numpy as np

from .errors import InvalidParameter


def _shape(J: np.ndarray) -> tuple[int, int]:
    m, n = J.shape
    if n <= m:
        raise InvalidParameter(f"J must have more columns than rows for a null space, got shape {J.shape}")
    return m, n


def null_space_split(J: np.ndarray) -> np.ndarray:
    """Column-split basis N = [−J_a⁻¹ J_b ; I] (n, r) of the null space of J (m, n)."""
    m, n = _shape(J)
    return np.vstack([-np.linalg.solve(J[:, :m], J[:, m:]), np.eye(n - m)])


def null_space_split_derivative(J: np.ndarray, H: np.ndarray) -> np.ndarray:
    """∂N/∂q_k of :func:`null_space_split`, as dN[:, :, k] (n, r, n); H as in the module doc."""
    m, n = _shape(J)
    top = -np.linalg.solve(J[:, :m], J[:, m:])  # (m, r)
    # ∂J/∂q_k N for every k at once: dJ_a/dq_k @ top + dJ_b/dq_k, shape (m, r, n)
    dJN = np.einsum("ack,cr->ark", H[:, :m, :], top) + H[:, m:, :]
    dtop = -np.linalg.solve(J[:, :m], dJN.reshape(m, -1)).reshape(dJN.shape)
    return np.concatenate([dtop, np.zeros((n - m, n - m, n))], axis=0)


def _minor_columns(J: np.ndarray) -> list[np.ndarray]:
    m, n = _shape(J)
    if n != m + 1:
        raise InvalidParameter(
            f"the signed-minors null vector needs exactly one degree of redundancy (n = m + 1), "
            f"got J of shape {J.shape}; use the column split for r = {n - m}"
        )
    return [np.delete(np.arange(n), i) for i in range(n)]


def null_space_minors(J: np.ndarray) -> np.ndarray:
    """Signed-minors null vector N_i = (−1)^(i+1) det(J without column i), as (n, 1)."""
    cols = _minor_columns(J)
    signs = (-1.0) ** np.arange(len(cols))
    return (signs * np.linalg.det(np.stack([J[:, c] for c in cols])))[:, None]


def null_space_minors_derivative(J: np.ndarray, H: np.ndarray) -> np.ndarray:
    """∂N/∂q_k of :func:`null_space_minors`, dN[:, 0, k] (n, 1, n), by multilinearity of det."""
    cols = _minor_columns(J)
    m, n = J.shape
    signs = (-1.0) ** np.arange(n)
    A = np.stack([J[:, c] for c in cols])  # (n, m, m): minor i
    dA = np.stack([H[:, c, :] for c in cols])  # (n, m, m, n): ∂(minor i)/∂q_k
    # B[i, k, c] = minor i with its column c replaced by that column's derivative wrt q_k
    B = np.broadcast_to(A[:, None, None], (n, n, m, m, m)).copy()
    for c in range(m):
        B[:, :, c, :, c] = np.moveaxis(dA[:, :, c, :], 2, 1)
    return (signs[:, None] * np.linalg.det(B).sum(axis=2))[:, None, :]


#: name → (basis, derivative); the extended-Jacobian resolvers pick one by name.
NULL_SPACE_METHODS = {
    "split": (null_space_split, null_space_split_derivative),
    "minors": (null_space_minors, null_space_minors_derivative),
}


# -- planar fast path: m = 2, n = 3, Python floats -------------------------------------
# numpy's solve/det/einsum on these 2×3 sizes cost ≈ 5–15 µs of call overhead each; the
# extended Jacobian evaluates a basis and its derivative three times per control step, and
# only needs ∂N/∂q contracted with the criterion gradient, ∇hᵀ∂N/∂q_k (its ∂g/∂q). Measured
# per evaluation: ≈ 25 µs (split) / ≈ 70 µs (minors) through the general functions above,
# ≈ 1 µs for the closed forms below. J is a nested list [[J00, J01, J02], [J10, J11, J12]], H
# a nested list H[a][i][k] = ∂J_ai/∂q_k, v 3 floats; both return N and vᵀ∂N/∂q as 3-lists.


def split_planar(J, H, v):
    """Column-split N = [−J_a⁻¹ J_b ; 1] and vᵀ∂N/∂q_k = λᵀ(∂J/∂q_k N), λ = −J_a⁻ᵀ v_top
    (from ∂N_top/∂q_k = −J_a⁻¹ ∂J/∂q_k N, ∂N₂ = 0), for a 2×3 J. Raises LinAlgError where
    J_a is exactly singular, as the general path."""
    (a, b, c), (d, e, f) = J
    det = a * e - b * d
    if det == 0.0:
        raise np.linalg.LinAlgError("Singular matrix")
    n0, n1 = (b * f - c * e) / det, (c * d - a * f) / det  # −J_a⁻¹ J_b by Cramer's rule
    l0, l1 = (d * v[1] - e * v[0]) / det, (b * v[0] - a * v[1]) / det
    H0, H1 = H
    return [n0, n1, 1.0], [l0 * (H0[0][k] * n0 + H0[1][k] * n1 + H0[2][k])
                           + l1 * (H1[0][k] * n0 + H1[1][k] * n1 + H1[2][k]) for k in range(3)]


def minors_planar(J, H, v):
    """Signed minors N = r₀ × r₁ (the rows of a 2×3 J) and vᵀ∂N/∂q_k =
    v·(∂r₀/∂q_k × r₁ + r₀ × ∂r₁/∂q_k) = ∂r₀/∂q_k·(r₁ × v) + ∂r₁/∂q_k·(v × r₀)."""
    (a, b, c), (d, e, f) = J
    v0, v1, v2 = v
    x0, x1, x2 = e * v2 - f * v1, f * v0 - d * v2, d * v1 - e * v0  # r₁ × v
    y0, y1, y2 = v1 * c - v2 * b, v2 * a - v0 * c, v0 * b - v1 * a  # v × r₀
    H0, H1 = H
    return [b * f - c * e, c * d - a * f, a * e - b * d], [
        H0[0][k] * x0 + H0[1][k] * x1 + H0[2][k] * x2 + H1[0][k] * y0 + H1[1][k] * y1 + H1[2][k] * y2
        for k in range(3)]


#: name → planar (N, vᵀ∂N/∂q) in floats, the fast path of :data:`NULL_SPACE_METHODS`.
PLANAR_NULL_SPACE_METHODS = {"split": split_planar, "minors": minors_planar}
