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

import math

import numpy as np

from ..errors import InvalidParameter
from .kinematic_derivatives import hessian_contract, hessian_contract_rate
from .linalg import cross3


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


def _split_parts(J, v):
    """(det J_a, n0, n1, λ0, λ1): the split's N = [n0, n1, 1] and λ = −J_a⁻ᵀ v_top (Cramer's
    rule), flat; raises LinAlgError where J_a is exactly singular, as the general path."""
    (a, b, c), (d, e, f) = J
    det = a * e - b * d
    if det == 0.0:
        raise np.linalg.LinAlgError("Singular matrix")
    v0, v1 = v[0], v[1]
    return det, (b * f - c * e) / det, (c * d - a * f) / det, (d * v1 - e * v0) / det, (b * v0 - a * v1) / det


def split_planar(J, H, v):
    """Column-split N = [−J_a⁻¹ J_b ; 1] and vᵀ∂N/∂q_k = λᵀ(∂J/∂q_k N), λ = −J_a⁻ᵀ v_top
    (from ∂N_top/∂q_k = −J_a⁻¹ ∂J/∂q_k N, ∂N₂ = 0), for a 2×3 J."""
    _, n0, n1, l0, l1 = _split_parts(J, v)
    return [n0, n1, 1.0], hessian_contract(H, (l0 * n0, l0 * n1, l0), (l1 * n0, l1 * n1, l1))


def split_planar_rate(J, H, dJ, dH, v, dv):
    """:func:`split_planar`'s outputs and their rates along a joint direction u, given
    dJ = ∂J u, dH = ∂H u (nested like J, H) and dv = ∂v u: (N, vᵀ∂N, dN, d(vᵀ∂N)) as
    3-lists, exact. With M_k = ∂J/∂q_k N: dN_top = −J_a⁻¹ (dJ N), dλ = −J_a⁻ᵀ (dv_top +
    dJ_aᵀ λ) (from J_aᵀλ = −v_top), d(λᵀM_k) = dλᵀM_k + λᵀ(dH_k N + ∂J/∂q_k dN)."""
    (a, b, c), (d, e, f) = J
    det, n0, n1, l0, l1 = _split_parts(J, v)
    (da, db, dc), (dd, de, df) = dJ
    r0, r1 = da * n0 + db * n1 + dc, dd * n0 + de * n1 + df  # dJ N
    m0, m1 = (b * r1 - e * r0) / det, (d * r0 - a * r1) / det  # dN_top = −J_a⁻¹ dJ N
    y0, y1 = dv[0] + da * l0 + dd * l1, dv[1] + db * l0 + de * l1
    k0, k1 = (d * y1 - e * y0) / det, (b * y0 - a * y1) / det  # dλ = −J_a⁻ᵀ y
    x = (l0 * n0, l0 * n1, l0)  # λ_a N for a = 0, 1
    z = (l1 * n0, l1 * n1, l1)
    vdN, dvdN = hessian_contract_rate(H, (k0 * n0 + l0 * m0, k0 * n1 + l0 * m1, k0), (k1 * n0 + l1 * m0, k1 * n1 + l1 * m1, k1),
                               dH, x, z)
    return [n0, n1, 1.0], vdN, [m0, m1, 0.0], dvdN


def _minors_pair(J, v):
    """(r₁ × v, v × r₀) for the rows r₀, r₁ of a 2×3 J: vᵀ∂N/∂q_k = hessian_contract(H, ·, ·)."""
    return cross3(J[1], v), cross3(v, J[0])


def minors_planar(J, H, v):
    """Signed minors N = r₀ × r₁ (the rows of a 2×3 J) and vᵀ∂N/∂q_k =
    v·(∂r₀/∂q_k × r₁ + r₀ × ∂r₁/∂q_k) = ∂r₀/∂q_k·(r₁ × v) + ∂r₁/∂q_k·(v × r₀)."""
    return list(cross3(*J)), hessian_contract(H, *_minors_pair(J, v))


def minors_planar_rate(J, H, dJ, dH, v, dv):
    """:func:`minors_planar`'s outputs and their rates along a joint direction u, given
    dJ = ∂J u, dH = ∂H u and dv = ∂v u: (N, vᵀ∂N, dN, d(vᵀ∂N)) as 3-lists, exact. N = r₀ × r₁
    is bilinear in J and vᵀ∂N = hessian_contract(H, r₁ × v, v × r₀) trilinear in (J, H, v), so each
    rate is one term per factor. The pairs (:func:`_minors_pair`) and their rates are written
    out here: with the three calls the function took ≈ 2.8 µs, now ≈ 2.1 (with
    :func:`..kinematic_derivatives.hessian_contract_rate`)."""
    (a, b, c), (d, e, f) = J
    (da, db, dc), (dd, de, df) = dJ
    v0, v1, v2 = v
    t0, t1, t2 = dv
    x = (e * v2 - f * v1, f * v0 - d * v2, d * v1 - e * v0)  # r₁ × v
    y = (v1 * c - v2 * b, v2 * a - v0 * c, v0 * b - v1 * a)  # v × r₀
    dx = ((de * v2 - df * v1) + (e * t2 - f * t1), (df * v0 - dd * v2) + (f * t0 - d * t2),
          (dd * v1 - de * v0) + (d * t1 - e * t0))  # ∂r₁ u × v + r₁ × dv
    dy = ((v1 * dc - v2 * db) + (t1 * c - t2 * b), (v2 * da - v0 * dc) + (t2 * a - t0 * c),
          (v0 * db - v1 * da) + (t0 * b - t1 * a))  # v × ∂r₀ u + dv × r₀
    vdN, dvdN = hessian_contract_rate(H, dx, dy, dH, x, y)
    return ([b * f - c * e, c * d - a * f, a * e - b * d], vdN,
            [db * f - dc * e + b * df - c * de, dc * d - da * f + c * dd - a * df, da * e - db * d + a * de - b * dd],
            dvdN)


#: name → planar (N, vᵀ∂N/∂q) in floats, the fast path of :data:`NULL_SPACE_METHODS`.
PLANAR_NULL_SPACE_METHODS = {"split": split_planar, "minors": minors_planar}
#: name → planar (N, vᵀ∂N/∂q, their rates along a joint direction), exact, in floats.
PLANAR_NULL_SPACE_RATES = {"split": split_planar_rate, "minors": minors_planar_rate}


def signed_minors(J: np.ndarray) -> np.ndarray:
    """Mn_i = (−1)^(i+1) det(J without column i) (n,) for J (m, m + 1): the cross product of
    the rows for m = 2 [m²/rad²]."""
    return null_space_minors(np.asarray(J, dtype=float))[:, 0]


def manipulability(J: np.ndarray) -> float:
    """w = √det(JJᵀ) [m²/rad² for m = 2] (Yoshikawa 1985). For n = m + 1 it is computed as
    ‖(Mn_i)‖ (Cauchy–Binet: det JJᵀ = Σ Mn_i²), which keeps its accuracy at a singularity
    (the square root of a rounded determinant would floor it at ~1e-9)."""
    J = np.asarray(J, dtype=float)
    m, n = J.shape
    if n == m + 1:
        return float(np.linalg.norm(signed_minors(J)))
    return float(math.sqrt(max(np.linalg.det(J @ J.T), 0.0)))
