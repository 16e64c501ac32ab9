r"""Singularity-avoidance criteria of the thesis (ch. IV): functions of the task Jacobian
J(q) (m, n) that vanish at a singularity and grow away from it, to be maximised by
self-motion. All are criteria of q, written with the minors of J:

* ``manipulability``: w = √det(JJᵀ) (Yoshikawa 1985) [m^m/rad^m]; by Cauchy–Binet
  det(JJᵀ) = E_m, the sum of the squared m×m minors of J, so w = √E_m;
* ``trace_criterion``: the thesis's trace criterion (ch. IV), h = 1 / tr(JJᵀ) [rad²/m²]
  = 1/(Me11 + Me22) with Me = JJᵀ; tr(JJᵀ) = Σ σ_i² = E_1, the sum of J's squared entries,
  so h = 1/E_1. It does not vanish at a singularity (tr JJᵀ = σ_1² stays positive there
  where one σ is 0) and it grows where J shrinks as a whole: ascending it folds the arm
  towards short reach, it does not steer away from rank loss;
* ``inverse_trace_criterion``: h = 1 / tr((JJᵀ)⁻¹) [m²/rad²], the harmonic mean of the
  squared singular values over m; tr((JJᵀ)⁻¹) = tr adj(JJᵀ) / det(JJᵀ) and
  tr adj(JJᵀ) = E_{m−1} (Cauchy–Binet on each principal minor), so h = E_m / E_{m−1}: a
  ratio of polynomials in J, zero and still smooth at a corank-1 singularity; a measure
  of distance to the singularities where the thesis's is not;
* ``minors_product``: h = Π_i Mn_i, the product of the n signed m×m minors of J for one
  degree of redundancy (n = m + 1; the criterion the thesis attributes to Chang 1989)
  [(m/rad)^(m n)].

Here E_k = Σ_{R, S} det(J[R, S])² over all k-row sets R and k-column sets S; by
Cauchy–Binet on each row set, E_k = Σ_R det(G[R, R]), the sum of the k×k principal minors
of the Gram matrix G = JJᵀ (:func:`gram_derivatives`), which the inverse trace sums: m + 1
blocks of G instead of the C(m, k) C(n, k) blocks of J. A minor D = det M of a k×k block M
(of J or of G) is differentiated through the derivatives of the determinant in the
entries of M, which are signed minors of M itself (Laplace's expansion; no inverse, so
they hold where M is singular):

    C_j = ∂^j det / ∂M_{a₁b₁} ⋯ ∂M_{a_j b_j}
        = ± det(M without rows a₁ … a_j and columns b₁ … b_j)   (distinct a's and b's; else 0),

C₁ = adj(M)ᵀ and each C_{j+1} the C_j of the blocks with one row and column deleted, all
from one adjugate routine (:func:`..numerics.linalg.adjugate`: LU with a division-free
triangular adjugate), and with ∂_q M from ∂J/∂q and ∂²J/∂q² (:func:`..numerics.kinematic_derivatives.jacobian_derivatives`;
for G's blocks from those of G)

    ∇D = C₁ : ∂M,   Hess D = C₁ : ∂²M + C₂ : (∂M ⊗ ∂M),

and the Hessian's rate along v by the product rule (Ċ_j = C_{j+1} : Ṁ, Ṁ = ∂M v). The
criteria then follow from the minors by the chain and product rules (:func:`_compose`,
:func:`_quotient`, :func:`_product`). Every law is exact (checked against finite differences in
tests/test_criteria.py) and the same code for any m and n; the minors and their gradients
come from one compiled loop over the blocks (:func:`_minor_gradients`).
"""

from __future__ import annotations

import itertools
import math

import numba
import numpy as np

from ..errors import InvalidParameter
from ..numerics.linalg import adjugate, lu_in_place
from ..numerics.kinematic_derivatives import JacobianDerivatives, chain_derivatives, chain_inputs, jacobian_derivatives
from .criterion import Criterion, Derivatives, register_criterion


@numba.njit(cache=True)
def _minor_gradients(Jf, Hf, flat, k, per_minor, squared):
    r"""(D (p,), C₁, G, E = Σ_t D_t²) of the minors D_t = det M_t of the k×k blocks M_t of
    J, given as J's entries Jf (m n,) and their gradients Hf (m n, n) (J and H flattened)
    with the blocks' entries ``flat`` (p, k²) into them, row-major in the block.

    C₁[a, b] = ∂det/∂M_{ab} = adj(M)_{ba}, the cofactors, by
    :func:`..numerics.linalg.adjugate` (O(k³), exact where a block is singular, as the
    minors of a regular J often are), and ∇D = C₁ : ∂M. With ``per_minor``: C₁ as (p, k²)
    and G = ∇D_t as (p, n); else C₁ is empty and G is the gradient of the sum, as (1, n):
    with ``squared`` of E = Σ_t D_t², ∇E = 2 Σ_t D_t ∇D_t, contracted with Hf once as
    W · Hf, W = 2 Σ_t D_t C₁_t in J's entries; without, of E = Σ_t D_t (W = Σ_t C₁_t).

    Compiled: the minors are many k×k blocks (126 of 5×5 for a 6-D task on a 7-joint arm)
    whose cofactors numpy computes in several array calls per block at every control
    step; tests/test_singularity.py checks it against their numpy form."""
    p, K = flat.shape
    n = Hf.shape[1]
    D = np.zeros(p)
    C1 = np.zeros((p if per_minor else 0, K))
    G = np.zeros((p if per_minor else 1, n))
    W = np.zeros(Jf.shape[0])  # 2 Σ_t D_t C₁_t in J's entries (without per_minor)
    B = np.empty((k, k))  # the block M_t
    adj, work = np.empty((k, k)), np.empty((k + 4, k))
    E = 0.0
    for t in range(p):
        for j in range(K):
            B[j // k, j % k] = Jf[flat[t, j]]
        d = adjugate(B, adj, work)
        D[t] = d
        E += d * d if squared else d
        for j in range(K):
            c = adj[j % k, j // k]  # C₁ at entry (a, b) = (j // k, j % k)
            if per_minor:
                C1[t, j] = c
                for l in range(n):
                    G[t, l] += c * Hf[flat[t, j], l]
            else:
                W[flat[t, j]] += 2.0 * d * c if squared else c
    if not per_minor:
        for r in range(W.shape[0]):
            w = W[r]
            if w != 0.0:
                for l in range(n):
                    G[0, l] += w * Hf[r, l]
    return D, C1, G, E


@numba.njit(cache=True)
def _chain_minor_gradients(J6, R, axes, C, flat, k, per_minor, squared):
    """(D, G, E) of :func:`_minor_gradients` for the task Jacobian at the chain's state
    (J6, R, axes, C of :func:`..numerics.kinematic_derivatives.chain_inputs`): J and ∂J/∂q
    by :func:`..numerics.kinematic_derivatives.chain_derivatives`, then the minors, in one
    compiled call. A gradient projection asks for the gradient alone, and handing J and
    ∂J/∂q back to Python between two calls (each returned array is a new Python object)
    costs as much as the minors' arithmetic."""
    J, H, _, _ = chain_derivatives(J6, R, axes, C, 1, np.zeros(0))
    size = J.size
    D, _, G, E = _minor_gradients(J.reshape(size), H.reshape(size, H.shape[2]), flat, k, per_minor, squared)
    return D, G, E


@numba.njit(cache=True)
def _gram_first(J, H):
    """G = J Jᵀ (m, m) and ∂G/∂q (m, m, n), ∂_l G_ab = Σ_i H[a, i, l] J[b, i] + J[a, i] H[b, i, l],
    from J (m, n) and H = ∂J/∂q (m, n, n)."""
    m, n = J.shape
    G = np.zeros((m, m))
    dG = np.zeros((m, m, n))
    for a in range(m):
        for b in range(a, m):
            s = 0.0
            for i in range(n):
                s += J[a, i] * J[b, i]
            G[a, b] = G[b, a] = s
            for l in range(n):
                s = 0.0
                for i in range(n):
                    s += H[a, i, l] * J[b, i] + J[a, i] * H[b, i, l]
                dG[a, b, l] = dG[b, a, l] = s
    return G, dG


@numba.njit(cache=True)
def _chain_gram_gradients(J6, R, axes, C, top, k_top, sub, k_sub):
    """(E_top, ∇E_top, E_sub, ∇E_sub): the plain sums of two sets of principal minors of
    G = J Jᵀ (``top`` of size ``k_top``, ``sub`` of ``k_sub``, flat indices into G) with their
    gradients, at the chain's state, in one compiled call (:func:`_chain_minor_gradients`'s
    reason)."""
    J, H, _, _ = chain_derivatives(J6, R, axes, C, 1, np.zeros(0))
    G, dG = _gram_first(J, H)
    m, n = G.shape[0], H.shape[2]
    Gf, dGf = G.reshape(m * m), dG.reshape(m * m, n)
    _, _, Gt, Et = _minor_gradients(Gf, dGf, top, k_top, False, False)
    _, _, Gs, Es = _minor_gradients(Gf, dGf, sub, k_sub, False, False)
    return Et, Gt[0], Es, Gs[0]


@numba.njit(cache=True)
def _bits(mask):
    """The number of set bits of ``mask``."""
    count = 0
    while mask:
        count += mask & 1
        mask >>= 1
    return count


@numba.njit(cache=True)
def _subset_dets(M, size, table, scratch, perm):
    """table[R, C] = det M[R, C] for every ``size``-set R of rows and C of columns of the
    k×k block M, the sets as bit masks (1 for the empty block); by :func:`lu_in_place`."""
    k = M.shape[0]
    for R in range(1 << k):
        if _bits(R) != size:
            continue
        for C in range(1 << k):
            if _bits(C) != size:
                continue
            i = 0
            for r in range(k):
                if R >> r & 1:
                    j = 0
                    for c in range(k):
                        if C >> c & 1:
                            scratch[i, j] = M[r, c]
                            j += 1
                    i += 1
            det = lu_in_place(scratch, size, perm)
            for c in range(size):
                det *= scratch[c, c]
            table[R, C] = det


@numba.njit(cache=True)
def _cofactor_tensors(Mf, k, Mv):
    r"""(C₂ (p, K, K), Ċ₂ = C₃ : Ṁ (p, K, K) or empty) of the flat k×k blocks Mf (p, K),
    K = k², with the blocks' rates Mv (p, K) (an empty array: no Ċ₂).

    C_j, the j-th derivative of det in the block's entries, is a signed complementary
    minor (Laplace's expansion): for distinct rows a₁ … a_j and distinct columns b₁ … b_j,

        C_j[(a₁, b₁), …, (a_j, b_j)] = σ(a) σ(b) det M[R̄, C̄],

    R̄, C̄ the rows and columns left and σ(a) the sign of the permutation (a₁ … a_j, R̄) of
    0 … k − 1, whose parity is inv(a) + Σ aᵢ − j(j − 1)/2 (inv the inversions among the
    aᵢ). The (k − 2)- and (k − 3)-minors are each computed once (:func:`_subset_dets`,
    LU with partial pivoting: exact where a block is singular), then scattered with their
    signs, C₃ contracted with Ṁ as it is formed: nothing larger than the block's K²
    entries is stored (the ε ⊗ ε tensor of Euler's construction has K^k: 2.2e9 for 6 × 6
    blocks), and the minor tables are 4^k entries (k ≤ 6 for a task of at most 6-D)."""
    p, K = Mf.shape
    third = Mv.shape[0] == p and p > 0
    C2 = np.zeros((p, K, K))
    C3 = np.zeros((p if third else 0, K, K))
    full = (1 << k) - 1
    M = np.empty((k, k))
    D2, D3 = np.zeros((1 << k, 1 << k)), np.zeros((1 << k, 1 << k))
    scratch, perm = np.empty((k, k)), np.empty(k)
    for t in range(p):
        for i in range(k):
            for j in range(k):
                M[i, j] = Mf[t, i * k + j]
        _subset_dets(M, k - 2, D2, scratch, perm)
        if third:
            _subset_dets(M, k - 3, D3, scratch, perm)
        for a in range(k):
            for c in range(k):
                if c == a:
                    continue
                rows2 = full ^ (1 << a) ^ (1 << c)
                parity_r = (a > c) + a + c - 1
                for b in range(k):
                    for d in range(k):
                        if d == b:
                            continue
                        cols2 = full ^ (1 << b) ^ (1 << d)
                        parity = parity_r + (b > d) + b + d - 1
                        C2[t, a * k + b, c * k + d] = (-1.0 if parity % 2 else 1.0) * D2[rows2, cols2]
                        if not third:
                            continue
                        s = 0.0
                        for e in range(k):
                            if e == a or e == c:
                                continue
                            pe = parity + (a > e) + (c > e) + e - 2  # inv and Σ grow by e's
                            for f in range(k):
                                if f == b or f == d:
                                    continue
                                pf = pe + (b > f) + (d > f) + f - 2
                                s += ((-1.0 if pf % 2 else 1.0) * D3[rows2 ^ (1 << e), cols2 ^ (1 << f)]
                                      * Mv[t, e * k + f])
                        C3[t, a * k + b, c * k + d] = s
    return C2, C3


_NO_RATES = np.zeros((0, 0))


class JacobianMinors:
    r"""The k×k minors D_p = det J[R_p, S_p] of the task Jacobian for fixed row and column
    sets, and their derivatives in q (module doc).

    The minors, C₁ and the gradients come from :func:`_minor_gradients`. For the Hessians
    the blocks are held flat, M (p, K) with K = k², and C₂, C₃ come from
    :func:`_cofactor_tensors`.

    Args:
        rows, cols: the row and column sets, (p, k) integer arrays (rows of J, joints).
        n: the number of joints (columns of J).
    """

    def __init__(self, rows, cols, n: int):
        rows, cols = np.asarray(rows, dtype=int), np.asarray(cols, dtype=int)
        self.p, self.k = rows.shape
        k, K = self.k, self.k ** 2
        self._flat = (rows[:, :, None] * n + cols[:, None, :]).reshape(self.p, K).astype(np.intp)  # into J.ravel()

    @classmethod
    def all_of_size(cls, m: int, n: int, k: int) -> "JacobianMinors":
        """Every k×k minor of an (m, n) Jacobian: all k-row sets with all k-column sets."""
        pairs = list(itertools.product(itertools.combinations(range(m), k), itertools.combinations(range(n), k)))
        return cls([r for r, _ in pairs], [c for _, c in pairs], n)

    @classmethod
    def principal_of_size(cls, m: int, k: int) -> "JacobianMinors":
        """Every k×k principal minor of an (m, m) matrix (the Gram matrix JJᵀ)."""
        sets = list(itertools.combinations(range(m), k))
        return cls(sets, sets, m)

    def chain_gradients(self, inputs, per_minor: bool, squared: bool):
        """:func:`_chain_minor_gradients` at ``inputs`` = (J6, R, axes, C) (of
        :func:`..numerics.kinematic_derivatives.chain_inputs`): (D (p,), ∇D (p, n), Σ D²) with
        ``per_minor``, else (D, ∇E (1, n), E) for E = Σ D² (``squared``) or Σ D."""
        return _chain_minor_gradients(*inputs, self._flat, self.k, per_minor, squared)

    def evaluate(self, d, along: np.ndarray | None = None):
        """(D (p,), ∇D (p, n), Hess D (p, n, n) or None, its rate along v (p, n, n) or None)
        from ``d`` (:class:`~..numerics.kinematic_derivatives.JacobianDerivatives`, with T
        for the Hessians and T_rate for the rates; the matrix of any shape, the last axis
        of H the joints)."""
        size, n = d.J.size, d.H.shape[-1]
        D, C1, G, _ = _minor_gradients(d.J.reshape(-1), d.H.reshape(size, n), self._flat, self.k, True, True)
        if d.T is None:
            return D, G, None, None
        p, k, K, idx = self.p, self.k, self.k ** 2, self._flat
        M, dM = d.J.reshape(-1)[idx], d.H.reshape(size, n)[idx]  # (p, K), (p, K, n)
        v = None if along is None else np.asarray(along, dtype=float)
        Mv = _NO_RATES if v is None else dM @ v  # rates of M along v
        C2, C2v = _cofactor_tensors(M, k, Mv)
        ddM = d.T.reshape(size, n * n)[idx]  # (p, K, n²)
        dMt = dM.transpose(0, 2, 1)
        HD = (C1[:, None, :] @ ddM).reshape(p, n, n) + dMt @ C2 @ dM
        if along is None:
            return D, G, HD, None
        ddM = ddM.reshape(p, K, n, n)
        dMv = ddM @ v  # rates of ∂M along v
        RD = (C1[:, None, :] @ d.T_rate.reshape(size, n * n)[idx]).reshape(p, n, n)
        C1v = (C2 @ Mv[:, :, None])[:, :, 0]  # Ċ₁ = C₂ : Ṁ
        RD += (C1v[:, None, :] @ ddM.reshape(p, K, n * n)).reshape(p, n, n)
        S = dMv.transpose(0, 2, 1) @ C2 @ dM
        RD += S + S.transpose(0, 2, 1)
        RD += dMt @ C2v @ dM  # Ċ₂ = C₃ : Ṁ (zero for k < 3)
        return D, G, HD, RD


def _squared_sum(minors: JacobianMinors, model, q, order: int, along) -> Derivatives:
    """E = Σ_p D_p² of J's minors at q with its derivatives to ``order`` (module doc): the
    gradient alone in one compiled call (:meth:`JacobianMinors.chain_gradients`), the
    Hessian (and its rate along v) from the minors'."""
    if order < 2:
        _, G, E = minors.chain_gradients(chain_inputs(model, q), False, True)
        return Derivatives(E, G[0])
    d = jacobian_derivatives(model, q, order, along)
    D, G, HD, RD = minors.evaluate(d, along)
    value, grad = float(D @ D), 2.0 * (D @ G)
    hess = 2.0 * (G.T @ G + np.einsum("p,pql->ql", D, HD))
    if RD is None:
        return Derivatives(value, grad, hess)
    Dv, Gv = G @ along, HD @ along  # rates of D and ∇D along v
    GG = Gv.T @ G
    rate = 2.0 * (GG + GG.T + np.einsum("p,pql->ql", Dv, HD) + np.einsum("p,pql->ql", D, RD))
    return Derivatives(value, grad, hess, rate)


def gram_derivatives(d, along) -> JacobianDerivatives:
    r"""G = J Jᵀ (m, m) and its derivatives in q in the layout of ``d`` (G[a, b] as J's
    entries, the joints last): ∂_k G = H_k Jᵀ + J H_kᵀ, ∂_kl G = T_kl Jᵀ + H_k H_lᵀ + (…)ᵀ
    and the rate of ∂_kl G along v by the product rule (J̇ = H v, Ḣ_k = T_k v)."""
    J, H = d.J, d.H
    G, dG = _gram_first(J, H)
    if d.T is None:
        return JacobianDerivatives(G, dG)
    B = np.einsum("aikl,bi->abkl", d.T, J) + np.einsum("aik,bil->abkl", H, H)
    ddG = B + B.transpose(1, 0, 2, 3)
    if d.T_rate is None:
        return JacobianDerivatives(G, dG, ddG)
    Jd, Hd = H @ along, d.T @ along  # J̇ (m, n), Ḣ (m, n, n)
    R = (np.einsum("aikl,bi->abkl", d.T_rate, J) + np.einsum("aikl,bi->abkl", d.T, Jd)
         + np.einsum("aik,bil->abkl", Hd, H) + np.einsum("aik,bil->abkl", H, Hd))
    return JacobianDerivatives(G, dG, ddG, R + R.transpose(1, 0, 2, 3))


def _plain_sum(minors: JacobianMinors, d, along) -> Derivatives:
    """E = Σ_p D_p with its Hessian (and its rate along v), from the minors' (``d`` with T)."""
    D, G, HD, RD = minors.evaluate(d, along)
    return Derivatives(float(D.sum()), G.sum(axis=0), None if HD is None else HD.sum(axis=0),
                       None if RD is None else RD.sum(axis=0))


def _compose(psi: tuple[float, float, float, float], s: Derivatives, along) -> Derivatives:
    """ψ(s) by the chain rule, with ``psi`` = (ψ, ψ′, ψ″, ψ‴) at s.value:
    ∇ψ = ψ′∇s, Hess ψ = ψ″∇s∇sᵀ + ψ′ Hess s, and its rate along v
    ψ‴ṡ∇s∇sᵀ + ψ″(∇ṡ∇sᵀ + ∇s∇ṡᵀ + ṡ Hess s) + ψ′ Ṙ_s, ṡ = ∇s·v, ∇ṡ = Hess s v."""
    f, f1, f2, f3 = psi
    g = s.gradient
    grad = f1 * g
    if s.hessian is None:
        return Derivatives(f, grad)
    gg = np.outer(g, g)
    hess = f2 * gg + f1 * s.hessian
    if s.hessian_rate is None:
        return Derivatives(f, grad, hess)
    sv, gv = float(g @ along), s.hessian @ along
    ggv = np.outer(gv, g)
    rate = f3 * sv * gg + f2 * (ggv + ggv.T + sv * s.hessian) + f1 * s.hessian_rate
    return Derivatives(f, grad, hess, rate)


def _quotient(a: Derivatives, b: Derivatives, along) -> Derivatives:
    """h = a / b by differentiating a = h b (b ≠ 0): ∇h = (∇a − h∇b)/b,
    Hess h = (Hess a − h Hess b − ∇h∇bᵀ − ∇b∇hᵀ)/b, and its rate along v
    (Ṙ_a − h Ṙ_b − ḣ Hess b − ḃ Hess h − X − Xᵀ)/b with X = ∇ḣ∇bᵀ + ∇h∇ḃᵀ, ḣ = ∇h·v,
    ∇ḣ = Hess h v (and so for b)."""
    h = a.value / b.value
    grad = (a.gradient - h * b.gradient) / b.value
    if a.hessian is None:
        return Derivatives(h, grad)
    X = np.outer(grad, b.gradient)
    hess = (a.hessian - h * b.hessian - X - X.T) / b.value
    if a.hessian_rate is None:
        return Derivatives(h, grad, hess)
    hv, bv = float(grad @ along), float(b.gradient @ along)
    X = np.outer(hess @ along, b.gradient) + np.outer(grad, b.hessian @ along)
    rate = (a.hessian_rate - h * b.hessian_rate - hv * b.hessian - bv * hess - X - X.T) / b.value
    return Derivatives(h, grad, hess, rate)


@numba.njit(cache=True)
def _all_but(f, count, scale):
    """(P1 (p,), P2 (p, p), P3 (p, p, p)): ``scale`` times the products of all but one, two
    or three of the p factors f, zero where excluded indices coincide, up to ``count`` (the
    others empty). No division, so a factor may be zero. Compiled: formed at every control step, where
    numpy's masked products over p^count entries cost more than these loops."""
    p = f.shape[0]
    P1 = np.full(p, scale)
    P2 = np.zeros((p, p) if count >= 2 else (0, 0))
    P3 = np.zeros((p, p, p) if count >= 3 else (0, 0, 0))
    for i in range(p):
        for l in range(p):
            if l != i:
                P1[i] *= f[l]
        for j in range(p if count >= 2 else 0):
            if j == i:
                continue
            s = scale
            for l in range(p):
                if l != i and l != j:
                    s *= f[l]
            P2[i, j] = s
            for t in range(p if count >= 3 else 0):
                if t == i or t == j:
                    continue
                s = scale
                for l in range(p):
                    if l != i and l != j and l != t:
                        s *= f[l]
                P3[i, j, t] = s
    return P1, P2, P3


def _product(f, G, Hs, Rs, along, scale: float = 1.0) -> Derivatives:
    """``scale`` Π_i f_i of p factors (values f (p,), gradients G (p, n), Hessians Hs and
    rates Rs (p, n, n) or None) by the product rule, with P1, P2, P3 ``scale`` times the
    products of all but one, two, three factors (no division, so a factor may be zero):

        ∇h = Σ_i P1_i ∇f_i,   Hess h = Σ_i P1_i Hess f_i + Σ_{i≠j} P2_ij ∇f_i ∇f_jᵀ,

    and the rate along v with Ṗ1 = P2 ḟ, Ṗ2 = P3 ḟ, ḟ = G v, ∇ḟ = Hs v."""
    P1, P2, P3 = _all_but(f, 1 if Hs is None else 2 if Rs is None else 3, scale)
    value, grad = float(P1[0] * f[0]), P1 @ G
    if Hs is None:
        return Derivatives(value, grad)
    hess = np.einsum("i,ikl->kl", P1, Hs) + G.T @ P2 @ G
    if Rs is None:
        return Derivatives(value, grad, hess)
    fv, Gv = G @ along, Hs @ along
    X = Gv.T @ P2 @ G
    rate = (np.einsum("i,ikl->kl", P2 @ fv, Hs) + np.einsum("i,ikl->kl", P1, Rs)
            + G.T @ (P3 @ fv) @ G + X + X.T)
    return Derivatives(value, grad, hess, rate)


class _JacobianCriterion(Criterion):
    """A criterion of J(q) for one robot model."""

    variable = "q"

    def __init__(self, model=None):
        if model is None:
            raise InvalidParameter(f"criterion {type(self).__name__} needs a robot model (model=RobotModel)")
        self.model = model

    @staticmethod
    def _direction(order, along):
        """``along`` as an array where the Hessian's rate is asked (order 2), else None."""
        return None if along is None or order < 2 else np.asarray(along, dtype=float)


@register_criterion("manipulability")
class Manipulability(_JacobianCriterion):
    r"""w = √det(JJᵀ) = √E_m (Yoshikawa 1985; Cauchy–Binet, module doc): the volume of the
    velocity ellipsoid, zero exactly at the singularities, where it is not differentiable
    (LinAlgError). E_m as the sum of J's squared m×m minors, not as det(JJᵀ): each minor is
    accurate to round-off of ‖J‖^m, so w keeps its accuracy near a singularity, where
    √det(JJᵀ) would floor at ≈ 1e-8."""

    def __init__(self, model=None):
        super().__init__(model)
        self._minors = JacobianMinors.all_of_size(model.m, model.nq, model.m)

    def evaluate(self, q, dq, order=1, along=None):
        along = self._direction(order, along)
        E = _squared_sum(self._minors, self.model, q, order, along)
        if not E.value > 0.0:
            raise np.linalg.LinAlgError("the manipulability is not differentiable where J loses rank (w = 0)")
        w = math.sqrt(E.value)
        return _compose((w, 0.5 / w, -0.25 / (w * E.value), 0.375 / (w * E.value * E.value)), E, along)


@register_criterion("trace_criterion")
class TraceCriterion(_JacobianCriterion):
    r"""The thesis's trace criterion (ch. IV): h = 1 / tr(JJᵀ) = 1 / Σ σ_i² = 1 / E_1
    [rad²/m²] (module doc), by the chain rule from E_1 with ψ(s) = 1/s: ψ′ = −1/s²,
    ψ″ = 2/s³, ψ‴ = −6/s⁴. E_1 > 0 wherever J ≠ 0, so h is smooth at every singularity
    of rank ≥ 1."""

    def __init__(self, model=None):
        super().__init__(model)
        self._entries = JacobianMinors.all_of_size(model.m, model.nq, 1)

    def evaluate(self, q, dq, order=1, along=None):
        along = self._direction(order, along)
        E = _squared_sum(self._entries, self.model, q, order, along)
        s = E.value
        if not s > 0.0:
            raise np.linalg.LinAlgError("the trace criterion 1/tr(JJᵀ) has no value where J = 0")
        return _compose((1.0 / s, -1.0 / s**2, 2.0 / s**3, -6.0 / s**4), E, along)


@register_criterion("inverse_trace_criterion")
class InverseTraceCriterion(_JacobianCriterion):
    r"""h = 1 / tr((JJᵀ)⁻¹) = 1 / Σ σ_i⁻² = E_m / E_{m−1} (module doc): σ_min² ≥ h ≥ σ_min²/m, so
    it tracks the smallest singular value of J and vanishes at a singularity (the
    project's reading of the thesis's third criterion; the thesis's own is
    :class:`TraceCriterion`)."""

    def __init__(self, model=None):
        super().__init__(model)
        m = model.m
        self._top = JacobianMinors.principal_of_size(m, m)
        self._sub = JacobianMinors.principal_of_size(m, m - 1) if m > 1 else None  # E_0 = 1
        self._sub_blocks = (np.zeros((0, 0), dtype=np.intp), 0) if self._sub is None else (self._sub._flat, m - 1)

    def evaluate(self, q, dq, order=1, along=None):
        along = self._direction(order, along)
        if order < 2:  # the gradient alone, in one compiled call
            Et, Gt, Es, Gs = _chain_gram_gradients(*chain_inputs(self.model, q), self._top._flat, self._top.k,
                                                   *self._sub_blocks)
            top, sub = Derivatives(Et, Gt), Derivatives(Es, Gs)
        else:
            g = gram_derivatives(jacobian_derivatives(self.model, q, order, along), along)
            top = _plain_sum(self._top, g, along)
            sub = None if self._sub is None else _plain_sum(self._sub, g, along)
        return top if self._sub is None else _quotient(top, sub, along)


@register_criterion("minors_product")
class MinorsProduct(_JacobianCriterion):
    r"""h = Π_i Mn_i, the product of the signed minors Mn_i = (−1)^i det(J without column i)
    (i = 0 … n − 1) of J for n = m + 1 (after Chang 1989): Mn spans the null space of J
    (:func:`..numerics.nullspace.null_space_minors`).

    It vanishes at a singularity (all minors zero) but also wherever any single minor is
    zero, which happens at regular configurations; its sign changes there, so maximising
    it is not the same as keeping J away from rank loss (the thesis found it fails)."""

    def __init__(self, model=None):
        super().__init__(model)
        m, n = model.m, model.nq
        if n != m + 1:
            raise InvalidParameter(
                f"minors_product needs one degree of redundancy, n = m + 1 (its factors are the n signed "
                f"m×m minors of J), got m = {m}, n = {n}")
        cols = [[j for j in range(n) if j != i] for i in range(n)]
        self._minors = JacobianMinors([list(range(m))] * n, cols, n)
        #: Π_i (−1)^i: the signed minors' product is this sign times the minors' (a sign
        #: flip is exact in floating point, so either order gives the same numbers)
        self._sign = float((-1.0) ** (n * (n - 1) // 2))

    def evaluate(self, q, dq, order=1, along=None):
        along = self._direction(order, along)
        if order < 2:  # the gradient alone, in one compiled call
            D, G, _ = self._minors.chain_gradients(chain_inputs(self.model, q), True, True)
            HD = RD = None
        else:
            D, G, HD, RD = self._minors.evaluate(jacobian_derivatives(self.model, q, order, along), along)
        return _product(D, G, HD, RD, along, self._sign)
