r"""Null-space bases N of a full-row-rank task Jacobian J (m, n), and their derivatives.

Two bases from the extended-Jacobian literature (Baillieul 1985), both functions of J alone:

* **column split**, any redundancy r = n − m ≥ 1: J = [J_a J_b] with J_a the first m
  columns (square),

      N = [ −J_a⁻¹ J_b ; I_r ]   (n, r), dimensionless.

  It needs J_a invertible: it fails where the first m columns lose rank even if J does not.
* **signed minors**, one degree of redundancy (n = m + 1):

      N_i = (−1)^(i+1) det(J without column i)   (i = 1..n),   (n, 1) [(m/rad)^m],

  the generalised cross product C(r_1, …, r_m) of the rows of J (the cofactors of an
  appended row, so J N = 0). For m = 2, N = r_1 × r_2. It vanishes only where J itself
  loses rank. (It equals ±[adj(J_a) J_b ; −det J_a], the split's basis times −det J_a,
  which stays finite where J_a is singular.)

Derivatives. Write N′[X] for the derivative of N(J) in the direction X (m, n) of J and
N″[X, X] for the second one:

* split: N′[X] = [ −J_a⁻¹ X N ; 0 ],  N″[X, X] = [ −2 J_a⁻¹ X N′[X] ; 0 ]
  (from J N = 0 with the lower block constant);
* minors: C is linear in each row, so N′[X] = Σ_a C(…, x_a, …) (row a of J replaced by
  row a of X) and N″[X, X] = 2 Σ_{a<b} C(…, x_a, …, x_b, …); no inverse is needed.

With the kinematic Hessian H[:, i, k] = ∂J_i/∂q_k (m, n, n) and T = ∂²J/∂q² (m, n, n, n)
(:func:`.kinematic_derivatives.jacobian_derivatives`), the joint derivatives are

    ∂N/∂q_k = N′[H[:, :, k]],   Ṅ = N′[J̇],   N̈ = N′[J̈] + N″[J̇, J̇]

along q(t) = q + t u: J̇ = H u and J̈ = T[u, u] (Ṅ, N̈ the first and second derivatives of
N(q + t u) at t = 0). Every formula is exact; the tests check them against finite
differences.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from ..errors import InvalidParameter


@dataclass(frozen=True)
class NullSpace:
    """A null-space basis of J and the derivatives asked of it.

    Attributes:
        N: the basis (n, r).
        dN: dN[:, :, k] = ∂N/∂q_k (n, r, n), or None without H.
        N_dot: Ṅ = N′[J̇] (n, r), or None without J̇.
        N_ddot: N̈ = N′[J̈] + N″[J̇, J̇] (n, r), or None without J̇ and J̈.
    """

    N: np.ndarray
    dN: np.ndarray | None = None
    N_dot: np.ndarray | None = None
    N_ddot: np.ndarray | None = None


def _shape(J: np.ndarray) -> tuple[int, int]:
    m, n = J.shape
    if n <= m:
        raise InvalidParameter(f"J must have more columns than rows for a null space, got shape {J.shape}")
    return m, n


def _directions(H, J_dot, J_ddot, m: int, n: int) -> np.ndarray:
    """The directions X (p, m, n) whose N′[X] is asked: H's n slices ∂J/∂q_k, then J̇, then J̈."""
    if J_ddot is not None and J_dot is None:
        raise InvalidParameter("N̈ needs J̇ as well as J̈")
    parts = [] if H is None else [H.transpose(2, 0, 1)]
    parts += [X[None] for X in (J_dot, J_ddot) if X is not None]
    return np.concatenate(parts) if parts else np.zeros((0, m, n))


def _assemble(N, first, n, H, J_dot, J_ddot, second) -> NullSpace:
    """NullSpace from N and N′ of :func:`_directions` (first, (p, n, r)) and N″[J̇, J̇]."""
    k = 0
    dN = None
    if H is not None:
        dN, k = first[:n].transpose(1, 2, 0), n
    N_dot = None if J_dot is None else first[k]
    N_ddot = None if J_ddot is None else first[k + 1] + second
    return NullSpace(N, dN, N_dot, N_ddot)


def split_null_space(J: np.ndarray, H: np.ndarray | None = None, J_dot: np.ndarray | None = None,
                     J_ddot: np.ndarray | None = None) -> NullSpace:
    """Column-split basis N = [−J_a⁻¹ J_b ; I] of J (m, n) and, given H, J̇, J̈, its
    derivatives (module doc): one solve with J_a for everything. Raises LinAlgError where
    J_a is exactly singular."""
    m, n = _shape(J)
    r = n - m
    X = _directions(H, J_dot, J_ddot, m, n)
    p = len(X)
    # J_a⁻¹ [J_b | X_1 | … | X_p] in one solve
    Y = np.linalg.solve(J[:, :m], np.concatenate([J[:, m:], X.transpose(1, 0, 2).reshape(m, p * n)], axis=1))
    N = np.concatenate([-Y[:, :r], np.eye(r)])
    P = Y[:, r:].reshape(m, p, n).transpose(1, 0, 2)  # J_a⁻¹ X_p, (p, m, n)
    first = np.zeros((p, n, r))
    first[:, :m] = -(P @ N)  # N′[X_p] = [−J_a⁻¹ X_p N ; 0]
    second = None
    if J_ddot is not None:  # N″[J̇, J̇] = [−2 J_a⁻¹ J̇ Ṅ ; 0]
        second = np.zeros((n, r))
        second[:m] = -2.0 * (P[-2] @ first[-2])
    return _assemble(N, first, n, H, J_dot, J_ddot, second)


@lru_cache(maxsize=None)
def _minor_tables(m: int, n: int, p: int, pairs: bool):
    """Index tables of the signed minors of an (m, n) matrix with p replacement directions:
    the columns kept for each minor (n, m), the signs (−1)^i (n,), the row masks of the
    one-row replacements (m, m, 1) and, with ``pairs``, of the two-row replacements a < b
    (pairs, m, 1), and the weights W that sum the replaced stacks' minors into N′[X_p]
    (one row each) and, with ``pairs``, into 2 Σ_{a<b} (a last row)."""
    cols = np.array([[c for c in range(n) if c != i] for i in range(n)], dtype=np.intp).reshape(n, m)
    signs = (-1.0) ** np.arange(n)
    one = np.eye(m, dtype=bool)[:, :, None]
    ab = [(a, b) for a in range(m) for b in range(a + 1, m)] if pairs else []
    two = np.zeros((len(ab), m, 1), dtype=bool)
    for k, (a, b) in enumerate(ab):
        two[k, [a, b]] = True
    W = np.zeros((p + pairs, p * m + len(ab)))
    for k in range(p):
        W[k, k * m:(k + 1) * m] = 1.0
    if pairs:
        W[p, p * m:] = 2.0
    return cols, signs, one, two, W


def minors_null_space(J: np.ndarray, H: np.ndarray | None = None, J_dot: np.ndarray | None = None,
                      J_ddot: np.ndarray | None = None) -> NullSpace:
    """Signed-minors null vector of J (m, m + 1) as (n, 1) and, given H, J̇, J̈, its
    derivatives by multilinearity (module doc): every determinant in one batched call."""
    m, n = _shape(J)
    if n != m + 1:
        raise InvalidParameter(
            f"the signed-minors null vector needs exactly one degree of redundancy (n = m + 1), "
            f"got J of shape {J.shape}; use the column split for r = {n - m}"
        )
    X = _directions(H, J_dot, J_ddot, m, n)
    p, pairs = len(X), J_ddot is not None
    cols, signs, one, two, W = _minor_tables(m, n, p, pairs)
    # J; J with row a replaced by row a of X_p, for every p and a; with rows a < b replaced by J̇'s
    R = np.concatenate([J[None], np.where(one, X[:, None], J).reshape(p * m, m, n)]
                       + ([np.where(two, J_dot, J)] if pairs else []))
    D = np.linalg.det(R[:, :, cols].transpose(0, 2, 1, 3)) * signs  # the signed minors of each, (stack, n)
    sums = (W @ D[1:])[:, :, None]  # N′[X_p] (p, n, 1), then N″[J̇, J̇]
    return _assemble(D[0][:, None], sums[:p], n, H, J_dot, J_ddot, sums[p] if pairs else None)


#: name → basis function (J, H=None, J̇=None, J̈=None) -> :class:`NullSpace`; the
#: extended-Jacobian resolvers pick one by name.
NULL_SPACE_METHODS = {"split": split_null_space, "minors": minors_null_space}


def null_space_split(J: np.ndarray) -> np.ndarray:
    """Column-split basis N = [−J_a⁻¹ J_b ; I] (n, r) of the null space of J (m, n)."""
    return split_null_space(J).N


def null_space_split_derivative(J: np.ndarray, H: np.ndarray) -> np.ndarray:
    """∂N/∂q_k of :func:`null_space_split` as dN[:, :, k] (n, r, n); H as in the module doc."""
    return split_null_space(J, H).dN


def null_space_minors(J: np.ndarray) -> np.ndarray:
    """Signed-minors null vector N_i = (−1)^(i+1) det(J without column i), as (n, 1)."""
    return minors_null_space(J).N


def null_space_minors_derivative(J: np.ndarray, H: np.ndarray) -> np.ndarray:
    """∂N/∂q_k of :func:`null_space_minors` as dN[:, 0, k] (n, 1, n), by multilinearity."""
    return minors_null_space(J, H).dN


def signed_minors(J: np.ndarray) -> np.ndarray:
    """Mn_i = (−1)^(i+1) det(J without column i) (n,) for J (m, m + 1): the cross product of
    the rows for m = 2 [m²/rad²]."""
    return null_space_minors(np.asarray(J, dtype=float))[:, 0]


def manipulability(J: np.ndarray) -> float:
    """w = √det(JJᵀ) [m²/rad² for m = 2] (Yoshikawa 1985), as the product of the singular
    values of J: accurate to round-off at a singularity as well (the square root of a
    rounded determinant would floor it at ~1e-8). For n = m + 1 it equals the norm of the
    signed minors (Cauchy–Binet: det JJᵀ = Σ Mn_i²)."""
    return float(np.prod(np.linalg.svd(np.asarray(J, dtype=float), compute_uv=False)))
