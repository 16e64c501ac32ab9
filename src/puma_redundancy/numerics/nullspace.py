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

from functools import lru_cache
from typing import NamedTuple

import numba
import numpy as np

from ..errors import InvalidParameter


class NullSpace(NamedTuple):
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


def split_null_space(J: np.ndarray, H: np.ndarray | None = None, J_dot: np.ndarray | None = None,
                     J_ddot: np.ndarray | None = None) -> NullSpace:
    """Column-split basis N = [−J_a⁻¹ J_b ; I] of J (m, n) and, given H, J̇, J̈, its
    derivatives (module doc): one factorisation of J_a for everything. Raises LinAlgError
    where J_a is exactly singular (a zero pivot)."""
    return _null_space(J, H, J_dot, J_ddot, False)


@lru_cache(maxsize=None)
def _minor_tables(m: int, p: int, pairs: bool):
    """The stacks whose signed minors the minors basis sums, for p directions X_k: J itself
    (into N), J with row a replaced by row a of X_k for every k and a (into N′[X_k]) and,
    with ``pairs``, J with rows a < b replaced by those of J̇ = X_{p−2} (twice, into the
    row of J̈ = X_{p−1}: N̈ = N′[J̈] + N″[J̇, J̇]). As (source, into, weight): source[s, a] the
    matrix (0: J, 1 + k: X_k) whose row a stack s takes, into[s] its output row
    (0: N, 1 + k: X_k's), weight[s] its factor."""
    source, into, weight = [[0] * m], [0], [1.0]
    for k in range(p):
        for a in range(m):
            source.append([1 + k if c == a else 0 for c in range(m)])
            into.append(1 + k)
            weight.append(1.0)
    for a in range(m if pairs else 0):
        for b in range(a + 1, m):
            source.append([p - 1 if c in (a, b) else 0 for c in range(m)])
            into.append(p)
            weight.append(2.0)
    return np.array(source, dtype=np.intp), np.array(into, dtype=np.intp), np.array(weight)


_NO_TABLES = (np.zeros((0, 0), dtype=np.intp), np.zeros(0, dtype=np.intp), np.zeros(0))


@numba.njit(cache=True)
def _bases(J, H, J_dot, J_ddot, p, pairs, minors, source, into, weight):
    """O (1 + p, n, r): O[0] = N and O[1 + k] = N′[X_k] for the p directions X_k: H's
    slices X_k = H[:, :, k] (k < H.shape[2]), then J̇, then J̈ (the first p of them), with
    N″[J̇, J̇] added to the last (J̈'s) where ``pairs``; for the basis the flag ``minors``
    names (module doc), any m and n (the minors n = m + 1).

    * minors: O[into[s], :, 0] += weight[s] · C(stack s) over the stacks of
      :func:`_minor_tables`, C the signed minors (−1)^i det(stack without column i) and
      stack s the matrix whose row a is row a of J (source 0) or of X_{source − 1}; each
      determinant by Gaussian elimination with partial pivoting (LAPACK's getrf method),
      exactly zero where a pivot is.
    * split: J_a = P L U once (partial pivoting; LinAlgError at a zero pivot), then the
      solves N_top = −J_a⁻¹ J_b, N′[X_k]_top = −J_a⁻¹ (X_k N) and, with ``pairs``,
      N″[J̇, J̇]_top = −2 J_a⁻¹ (J̇ Ṅ); the lower blocks I and 0.

    Compiled because the basis with its derivatives is taken every control step, and as
    numpy it is one batched det or solve amid a dozen array calls on 2×3 to 3×7 arrays,
    whose call overhead outweighs the arithmetic; tests/test_nullspace.py checks it
    against that numpy form."""
    m, n = J.shape
    r = n - m
    nh = H.shape[2]
    O = np.zeros((p + 1, n, r))
    M = np.empty((m, m))
    if minors:
        for s in range(len(source)):
            for i in range(n):
                for a in range(m):
                    c = 0
                    for j in range(n):
                        if j != i:
                            k = source[s, a] - 1  # the matrix row a comes from: J, or X_k
                            M[a, c] = (J[a, j] if k < 0 else H[a, j, k] if k < nh
                                       else J_dot[a, j] if k == nh else J_ddot[a, j])
                            c += 1
                det = -1.0 if i % 2 else 1.0
                for c in range(m):
                    piv = c
                    for a in range(c + 1, m):
                        if abs(M[a, c]) > abs(M[piv, c]):
                            piv = a
                    if M[piv, c] == 0.0:
                        det = 0.0
                        break
                    if piv != c:
                        det = -det
                        for k in range(c, m):
                            M[c, k], M[piv, k] = M[piv, k], M[c, k]
                    det *= M[c, c]
                    for a in range(c + 1, m):
                        f = M[a, c] / M[c, c]
                        for k in range(c + 1, m):
                            M[a, k] -= f * M[c, k]
                O[into[s], i, 0] += weight[s] * det
        return O
    perm = np.arange(m)
    for a in range(m):
        for c in range(m):
            M[a, c] = J[a, c]
    for c in range(m):  # J_a = P L U: L's multipliers below the diagonal of M, U on and above
        piv = c
        for a in range(c + 1, m):
            if abs(M[a, c]) > abs(M[piv, c]):
                piv = a
        if M[piv, c] == 0.0:
            raise np.linalg.LinAlgError("Singular matrix")
        if piv != c:
            perm[c], perm[piv] = perm[piv], perm[c]
            for k in range(m):
                M[c, k], M[piv, k] = M[piv, k], M[c, k]
        for a in range(c + 1, m):
            M[a, c] /= M[c, c]
            for k in range(c + 1, m):
                M[a, k] -= M[a, c] * M[c, k]
    for stage in range(3 if pairs else 2):  # J_b, then X_k N for every k, then J̇ Ṅ
        width = p * r if stage == 1 else r
        B = np.zeros((m, width))
        for a in range(m):
            for j in range(width):
                if stage == 0:
                    B[a, j] = J[a, m + j]
                elif stage == 1:
                    k, jj = j // r, j % r
                    for i in range(n):
                        x = H[a, i, k] if k < nh else J_dot[a, i] if k == nh else J_ddot[a, i]
                        B[a, j] += x * O[0, i, jj]
                else:
                    for i in range(m):
                        B[a, j] += J_dot[a, i] * O[p - 1, i, j]
        Y = np.empty((m, width))
        for a in range(m):
            for j in range(width):
                Y[a, j] = B[perm[a], j]
        for c in range(m):
            for a in range(c + 1, m):
                for j in range(width):
                    Y[a, j] -= M[a, c] * Y[c, j]
        for a in range(m - 1, -1, -1):
            for j in range(width):
                t = Y[a, j]
                for k in range(a + 1, m):
                    t -= M[a, k] * Y[k, j]
                Y[a, j] = t / M[a, a]
        for a in range(m):
            for j in range(width):
                if stage == 0:
                    O[0, a, j] = -Y[a, j]
                elif stage == 1:
                    O[1 + j // r, a, j % r] = -Y[a, j]
                else:
                    O[p, a, j] -= 2.0 * Y[a, j]
        if stage == 0:
            for j in range(r):
                O[0, m + j, j] = 1.0
    return O


def _null_space(J, H, J_dot, J_ddot, minors: bool) -> NullSpace:
    """NullSpace of the basis ``minors`` names from :func:`_bases`, N′ taken along H's
    slices, J̇ and J̈ (those given)."""
    m, n = _shape(J)
    if J_ddot is not None and J_dot is None:
        raise InvalidParameter("N̈ needs J̇ as well as J̈")
    pairs = J_ddot is not None
    p = (0 if H is None else n) + (J_dot is not None) + pairs
    O = _bases(J, np.zeros((m, n, 0)) if H is None else H, J if J_dot is None else J_dot,
               J if J_ddot is None else J_ddot, p, pairs, minors,
               *(_minor_tables(m, p, pairs) if minors else _NO_TABLES))
    k = 0 if H is None else n
    return NullSpace(O[0], None if H is None else O[1:n + 1].transpose(1, 2, 0),
                     None if J_dot is None else O[k + 1], None if J_ddot is None else O[k + 2])


def minors_null_space(J: np.ndarray, H: np.ndarray | None = None, J_dot: np.ndarray | None = None,
                      J_ddot: np.ndarray | None = None) -> NullSpace:
    """Signed-minors null vector of J (m, m + 1) as (n, 1) and, given H, J̇, J̈, its
    derivatives by multilinearity (module doc): every minor in one compiled call."""
    m, n = _shape(J)
    if n != m + 1:
        raise InvalidParameter(
            f"the signed-minors null vector needs exactly one degree of redundancy (n = m + 1), "
            f"got J of shape {J.shape}; use the column split for r = {n - m}"
        )
    return _null_space(J, H, J_dot, J_ddot, True)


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
