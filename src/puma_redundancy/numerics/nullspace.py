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
  row a of X) and N″[X, X] = 2 Σ_{a<b} C(…, x_a, …, x_b, …); these sums are evaluated at
  once by Jacobi's formula for the adjugate of the bordered matrix [J ; yᵀ], y the unit
  null vector (:func:`minors_bases`).

With the kinematic Hessian H[:, i, k] = ∂J_i/∂q_k (m, n, n) and T = ∂²J/∂q² (m, n, n, n)
(:func:`.kinematic_derivatives.jacobian_derivatives`), the joint derivatives are

    ∂N/∂q_k = N′[H[:, :, k]],   Ṅ = N′[J̇],   N̈ = N′[J̈] + N″[J̇, J̇]

along q(t) = q + t u: J̇ = H u and J̈ = T[u, u] (Ṅ, N̈ the first and second derivatives of
N(q + t u) at t = 0). Every formula is exact; the tests check them against finite
differences.

Adjoint of a covector. N′ is linear in X, so for a covector c (n,) each column's
cᵀ N′[X][:, a] is a linear form in X, ⟨Γ_a, X⟩ with Γ_a (m, n) the basis's adjoint of c
(both kernels give it on request): cᵀ ∂N/∂q_k = ⟨Γ, ∂J/∂q_k⟩, which
:func:`.kinematic_derivatives.chain_contraction` evaluates without forming ∂J/∂q (the
extended Jacobian's ∇hᵀ ∂N/∂q).
"""

from __future__ import annotations

from typing import NamedTuple

import numba
import numpy as np

from ..errors import InvalidParameter
from .linalg import triangular_adjugate_times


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


@numba.njit(cache=True)
def _direction(H, J_dot, J_ddot, k, X):
    """X[:] = the direction X_k (m, n) of the bases: H[:, :, k], then J̇, then J̈."""
    nh = H.shape[2]
    for a in range(X.shape[0]):
        for i in range(X.shape[1]):
            X[a, i] = H[a, i, k] if k < nh else J_dot[a, i] if k == nh else J_ddot[a, i]


@numba.njit(cache=True)
def _reflect(M, first, c, v, vv):
    """M[first:] ← M[first:] (I − 2 v vᵀ / vᵀv), v nonzero on columns c… only."""
    for a in range(first, M.shape[0]):
        t = 0.0
        for j in range(c, M.shape[1]):
            t += M[a, j] * v[j]
        t *= 2.0 / vv
        for j in range(c, M.shape[1]):
            M[a, j] -= t * v[j]


@numba.njit(cache=True)
def minors_bases(J, H, J_dot, J_ddot, p, pairs, cov, adjoint):
    """O (1 + p, n, 1): O[0] = N and O[1 + k] = N′[X_k] of the signed minors (module doc)
    for the p directions X_k (:func:`_direction`), with N″[J̇, J̇] added to the last
    (J̈'s) where ``pairs``; J (m, m + 1). Where ``adjoint`` is (1, m, n), the adjoint Γ of
    the covector ``cov`` (n,) into it: covᵀ N′[X] = ⟨Γ, X⟩ for every direction X (N′ is
    linear in X), Γ = (−1)^m det Q ((covᵀy) Φᵀ − (Φᵀcov) yᵀ) with Φ = Q_m adj(L) below.

    J Q = [L 0] by m Householder reflections from the right (Q orthogonal, L lower
    triangular). The generalised cross product turns with Q, C(J) = det Q · Q C([L 0]),
    and the signed minors of [L 0] + X̃ (X̃ = X Q) are those of a triangular block with
    one zero column: C([L 0]) = (−1)^m det L e_n and, by multilinearity,

        C′[X̃] = (−1)^m [ −adj(L) x̃_n ; tr(adj(L) X̃_m) ]

    (x̃_n the last column of X̃, X̃_m the others), the adjugate applied without division
    (:func:`.linalg.triangular_adjugate_times`), so N and N′ are exact polynomials in J,
    valid where J loses rank too (the singular-set analysis takes ∂N/∂q there); with
    adj(L) and Q adj(L) formed once, O(m n) a direction. The second derivative is Jacobi's
    formula for the adjugate of the bordered matrix [J ; yᵀ] (y = Q e_n): with
    Z = L⁻¹ X̃, W = Z_m, z = z_n,

        C″[X̃, X̃] = (−1)^m det L ((tr² W − tr W²) e_n − 2 tr W [z ; 0] + 2 [W z ; 0]);

    it needs L⁻¹ (J of full rank: LinAlgError otherwise; the extended Jacobian takes it
    only along q̇, for N̈). One factorisation for N and every direction; N and N′ carry
    no division (the round-off of the factorisation only), N″ is accurate to ≈ ε cond(J)
    of its size.

    Compiled because the basis with its derivatives is taken every control step, and as
    numpy it is a dozen array calls on 2×3 to 6×7 arrays per direction, whose call
    overhead outweighs the arithmetic; tests/test_nullspace.py checks it against the
    multilinear sums of minors in numpy."""
    m, n = J.shape
    O = np.zeros((p + 1, n, 1))
    L = J.copy()  # becomes [L 0]
    Q = np.eye(n)
    sign = -1.0 if m % 2 else 1.0  # (−1)^m det Q
    v = np.empty(n)
    for c in range(m):  # reflect row c's entries beyond c onto column c
        alpha = 0.0
        for j in range(c, n):
            alpha += L[c, j] * L[c, j]
        if alpha == 0.0:
            continue
        alpha = np.sqrt(alpha)
        for j in range(c, n):
            v[j] = L[c, j]
        v[c] += alpha if v[c] >= 0.0 else -alpha
        vv = 0.0
        for j in range(c, n):
            vv += v[j] * v[j]
        _reflect(L, c, c, v, vv)
        _reflect(Q, 0, c, v, vv)
        sign = -sign
    det = 1.0
    for c in range(m):
        det *= L[c, c]
    L = L[:, :m].copy()
    y = Q[:, m].copy()  # the unit null vector
    for i in range(n):
        O[0, i, 0] = sign * det * y[i]
    if p == 0 and adjoint.shape[0] == 0:
        return O
    adj = np.empty((m, m))  # adj(L)ᵀ, row j = adj(L) e_j
    e, scratch = np.zeros(m), np.empty(m)
    for j in range(m):
        e[j] = 1.0
        triangular_adjugate_times(L, True, e, adj[j], scratch)
        e[j] = 0.0
    Phi = np.zeros((n, m))  # Q_m adj(L): tr(adj(L) X̃_m) = Σ X Φᵀ, Q_m adj(L) x̃_n = Φ X y
    for i in range(n):
        for b in range(m):
            for a in range(m):
                Phi[i, b] += Q[i, a] * adj[b, a]
    if adjoint.shape[0] == 1:
        gy = 0.0
        for i in range(n):
            gy += cov[i] * y[i]
        for a in range(m):
            gphi = 0.0
            for i in range(n):
                gphi += cov[i] * Phi[i, a]
            for i in range(n):
                adjoint[0, a, i] = sign * (gy * Phi[i, a] - gphi * y[i])
    X, Xy = np.empty((m, n)), np.empty(m)
    for k in range(p):
        _direction(H, J_dot, J_ddot, k, X)
        tr = 0.0
        for a in range(m):
            t = 0.0
            for i in range(n):
                t += X[a, i] * y[i]
                tr += X[a, i] * Phi[i, a]
            Xy[a] = t
        for i in range(n):  # N′ = (−1)^m det Q · Q [−adj(L) X y ; tr(adj(L) X̃_m)]
            t = tr * y[i]
            for a in range(m):
                t -= Phi[i, a] * Xy[a]
            O[1 + k, i, 0] += sign * t
        if not (pairs and k == p - 2):
            continue
        if det == 0.0:  # J̇'s second derivative, into J̈'s slot
            raise np.linalg.LinAlgError("the signed minors' second derivative needs J of full row rank")
        W, z = np.zeros((m, m)), np.zeros(m)  # L⁻¹ X̃_m = adj(L) X Q_m / det, L⁻¹ x̃_n
        for a in range(m):
            for b in range(m):
                z[a] += adj[b, a] * Xy[b] / det
        AX = np.zeros((m, n))
        for a in range(m):
            for c in range(m):
                for i in range(n):
                    AX[a, i] += adj[c, a] * X[c, i]
        for a in range(m):
            for b in range(m):
                t = 0.0
                for i in range(n):
                    t += AX[a, i] * Q[i, b]
                W[a, b] = t / det
        trW, trW2 = 0.0, 0.0
        for a in range(m):
            trW += W[a, a]
            for b in range(m):
                trW2 += W[a, b] * W[b, a]
        top = np.empty(m)  # the first m entries of C″ / (−1)^m, then the last
        for a in range(m):
            t = 0.0
            for b in range(m):
                t += W[a, b] * z[b]
            top[a] = 2.0 * det * (t - trW * z[a])
        last = det * (trW * trW - trW2)
        for i in range(n):
            t = last * y[i]
            for a in range(m):
                t += Q[i, a] * top[a]
            O[p, i, 0] += sign * t
    return O


@numba.njit(cache=True)
def split_bases(J, H, J_dot, J_ddot, p, pairs, cov, adjoint):
    """O (1 + p, n, r): O[0] = N and O[1 + k] = N′[X_k] of the column split (module doc) for
    the p directions X_k (:func:`_direction`), with N″[J̇, J̇] added to the last (J̈'s)
    where ``pairs``, any m and n: J_a = P L U once (partial pivoting; LinAlgError at a zero
    pivot), then the solves N_top = −J_a⁻¹ J_b, N′[X_k]_top = −J_a⁻¹ (X_k N) and, with
    ``pairs``, N″[J̇, J̇]_top = −2 J_a⁻¹ (J̇ Ṅ); the lower blocks I and 0.
    Where ``adjoint`` is (r, m, n), the adjoint of the covector ``cov`` (n,) into it:
    covᵀ N′[X][:, a] = ⟨Γ_a, X⟩ for every direction X, Γ_a = −(J_a⁻ᵀ cov_top) N[:, a]ᵀ (one
    more solve, with J_aᵀ = Uᵀ Lᵀ P).

    Compiled because the basis with its derivatives is taken every control step, and as
    numpy it is one solve amid a dozen array calls on 2×3 to 6×7 arrays, whose call
    overhead outweighs the arithmetic; tests/test_nullspace.py checks it against that
    numpy form."""
    m, n = J.shape
    r = n - m
    nh = H.shape[2]
    O = np.zeros((p + 1, n, r))
    M = np.empty((m, m))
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
    if adjoint.shape[0] == r:
        z, x = np.empty(m), np.empty(m)  # Uᵀ z = cov_top, then Lᵀ (P x) = z
        for a in range(m):
            t = cov[a]
            for c in range(a):
                t -= M[c, a] * z[c]
            z[a] = t / M[a, a]
        for a in range(m - 1, -1, -1):
            t = z[a]
            for c in range(a + 1, m):
                t -= M[c, a] * z[c]
            z[a] = t
        for a in range(m):
            x[perm[a]] = z[a]
        for j in range(r):
            for a in range(m):
                for i in range(n):
                    adjoint[j, a, i] = -x[a] * O[0, i, j]
    return O


_NO_COVECTOR = np.zeros(0)


def _null_space(J, H, J_dot, J_ddot, minors: bool) -> NullSpace:
    """NullSpace of the basis ``minors`` names, N′ taken along H's slices, J̇ and J̈
    (those given)."""
    m, n = _shape(J)
    if J_ddot is not None and J_dot is None:
        raise InvalidParameter("N̈ needs J̇ as well as J̈")
    pairs = J_ddot is not None
    p = (0 if H is None else n) + (J_dot is not None) + pairs
    O = (minors_bases if minors else split_bases)(
        J, np.zeros((m, n, 0)) if H is None else H, J if J_dot is None else J_dot,
        J if J_ddot is None else J_ddot, p, pairs, _NO_COVECTOR, np.zeros((0, m, n)))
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
