r"""Singularity-avoidance criteria of chapter IV (digest §5): functions of J(q) that vanish
at a singularity and grow away from it, to be maximised by self-motion.

* ``manipulability``: w = √det(JJᵀ) (Yoshikawa 1985) [m²/rad² for the planar arm];
* ``minors_product``: Π Mn_i, the product of the signed 2×2 minors of J (the criterion the
  thesis attributes to Chang 1989) [m⁶/rad⁶]; two-row tasks with one degree of redundancy;
* ``trace_criterion``: 1 / tr((JJᵀ)⁻¹) [m²/rad²], the harmonic mean of the squared
  singular values over m (Σ 1/σ_i² grows without bound at a singularity).

All are criteria of q. With A = JJᵀ (m, m), ∂_k = ∂/∂q_k and H_k = ∂J/∂q_k, T_kl = ∂²J/∂q_k∂q_l
(:mod:`..kinematic_derivatives`):

    ∂_k A = H_k Jᵀ + J H_kᵀ,   ∂_k∂_l A = T_kl Jᵀ + H_k H_lᵀ + H_l H_kᵀ + J T_klᵀ,
    ∂_k ln det A = tr(A⁻¹∂_kA),   ∂_l tr(A⁻¹∂_kA) = tr(A⁻¹∂_k∂_lA) − tr(A⁻¹∂_lA A⁻¹∂_kA),
    ∂_k tr A⁻¹ = −tr(A⁻¹∂_kA A⁻¹),

so gradients and Hessians are analytic (checked by finite differences in
tests/test_criteria.py). They are defined where J has full rank (A invertible); at an
exact singularity w and 1/tr(A⁻¹) are zero and not differentiable.

**Planar fast path**: on a planar 3-joint arm every criterion is a function of the minors
D_jl of J alone (det A = Σ D_jl², tr A = Σ |J_i|², ∂tr A linear in D), and their
derivatives follow from J itself: gradients (:func:`..kinematic_derivatives.planar_minors`),
Hessians (:func:`planar_minor_hessians`, linear in D) and so the Hessians' rates along a
direction (the same formula applied to ∇D·v). So value, gradient, Hessian and
:meth:`~_JacobianCriterion.hessian_rate` come in closed form, in Python floats, from one
frame Jacobian at q (memoised for q and q ± δ), and ``value_and_gradient_at`` from the
measured state's J with no Pinocchio call. Measured: ≈ 3 µs for h and ∇h from kin.J and
≈ 7 µs for h, ∇h and Hess h at a new q, against ≈ 150 µs per call of the array path
(:func:`..kinematic_derivatives.jacobian_derivatives` and the Gram matrices), which stays
the Panda's path (:meth:`~_JacobianCriterion._general_gradient` …) and the reference the
closed forms are tested against; the singularity_*_ej runs went from ≈ 500 µs to ≈ 30–40 µs
per control step.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin

from ..errors import InvalidParameter
from ..numerics.kinematic_derivatives import LEVI_CIVITA, jacobian_derivatives, planar_minors, planar_signs
from ..numerics.nullspace import manipulability
from .base import Criterion, QMemo, register_criterion


def gram_derivatives(model, q):
    """A = JJᵀ (m, m), dA[k] = ∂_kA (n, m, m), ddA[k, l] = ∂_k∂_lA (n, n, m, m)."""
    d = jacobian_derivatives(model, q)
    J, H, T = d.J, d.H, d.T  # H[:, i, k] = ∂J_i/∂q_k, so H[:, :, k] is ∂J/∂q_k (m, n)
    Hk = np.moveaxis(H, 2, 0)  # (n, m, n): Hk[k] = ∂J/∂q_k
    Tkl = np.moveaxis(T, (2, 3), (0, 1))  # (n, n, m, n): Tkl[k, l] = ∂²J/∂q_k∂q_l
    JHt = Hk @ J.T  # (n, m, m): H_k Jᵀ
    dA = JHt + np.swapaxes(JHt, -1, -2)
    HH = np.einsum("kan,lbn->klab", Hk, Hk)  # H_k H_lᵀ
    TJ = Tkl @ J.T
    ddA = TJ + np.swapaxes(TJ, -1, -2) + HH + np.swapaxes(HH, 0, 1)
    return J @ J.T, dA, ddA


class _LastQ:
    """A one-entry memo of a pure function of q: the extended Jacobian asks for the gradient
    and the Hessian at the same q, and both need the same Jacobian derivatives."""

    def __init__(self, fn):
        self.fn, self.key, self.value = fn, None, None

    def __call__(self, q):
        key = np.asarray(q, dtype=float).tobytes()
        if key != self.key:
            self.key, self.value = key, self.fn(q)
        return self.value


_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


def planar_task_jacobian(model, q) -> np.ndarray:
    """The (x, z) rows of the tool Jacobian at q (2, 3) [m/rad], a view of one Pinocchio
    frame Jacobian (the task of a planar arm, :func:`..kinematic_derivatives.planar_signs`)."""
    J6 = pin.computeFrameJacobian(model.model, model.data, np.asarray(q, dtype=float), model.frame_id, _LWA)
    return J6[0:3:2]


def planar_minor_hessians(D, signs) -> tuple[tuple, tuple, tuple]:
    r"""Hessians in q of the minors (D_01, D_02, D_12) of a planar 3-joint arm
    (:func:`..kinematic_derivatives.planar_minors`), each as its entries (H_11, H_12, H_22)
    [m²/rad⁴]: row and column 0 are zero (joint 0 turns the whole arm, no minor changes).

    From ∂_k D_jl = s_min(j,k) G_max(j,k),l − s_min(l,k) G_j,max(l,k) (planar_minors) and
    ∂_m G_ab = s_min(b,m) D_a,max(b,m) − s_min(a,m) D_max(a,m),b (D antisymmetric):

        Hess D_01 = [[−D_01, μ], [μ, ν]],  Hess D_02 = [[μ, ν], [ν, −D_02]],
        Hess D_12 = [[0, 0], [0, −D_12]],  μ = s_0 s_1 D_12 − D_02,  ν = s_2 (s_0 D_12 − s_1 D_02)."""
    a, b, c = D
    s0, s1, s2 = signs
    mu = s0 * s1 * c - b
    nu = s2 * (s0 * c - s1 * b)
    return (-a, mu, nu), (mu, nu, -b), (0.0, 0.0, -c)


def _hessian_12(h11: float, h12: float, h22: float) -> list:
    """The 3×3 Hessian (nested lists) of a function of q_1, q_2 only."""
    return [[0.0, 0.0, 0.0], [0.0, h11, h12], [0.0, h12, h22]]


class _JacobianCriterion(Criterion):
    """A criterion of J(q). On a planar 3-joint arm value, gradient, Hessian and its rate come
    from J in closed form (module doc; :meth:`_planar`: from kin.J in
    :meth:`value_and_gradient_at`, else from one frame Jacobian at q, memoised); on other
    arms (the Panda) from the array
    path (:meth:`_general_value`, :meth:`_general_gradient`, :meth:`_general_hessian`), which
    is also the reference the planar path is tested against."""

    variable = "q"

    def __init__(self, model=None):
        if model is None:
            raise InvalidParameter(f"criterion {type(self).__name__} needs a robot model (model=RobotModel)")
        self.model = model
        self._signs = planar_signs(model)
        self._is_planar = self._signs is not None
        self._memo = QMemo()  # :meth:`_planar_at`'s tuples

    def value_and_gradient_at(self, kin) -> tuple[float, np.ndarray]:
        """h and ∇h at the state of ``kin`` (a Kinematics), what a gradient projection asks
        once per control step: from the measured kin.J in closed form on a planar arm
        (module doc; no Pinocchio call), else :meth:`value_and_gradient` at kin.q."""
        if not self._is_planar:
            return self.value_and_gradient(kin.q, kin.dq)
        h, grad, _ = self._planar(*planar_minors(kin.J, self._signs), None, kin.J)
        return h, np.array(_differentiable(grad))

    def value_and_gradient(self, q, dq=None) -> tuple[float, np.ndarray]:
        if not self._is_planar:
            return self._general_value(q), self._general_gradient(q)
        h, grad = self._planar_at(q)[:2]
        return h, np.array(_differentiable(grad))

    def value(self, q, dq=None):
        return self._planar_at(q)[0] if self._is_planar else self._general_value(q)

    def gradient(self, q, dq=None):
        if not self._is_planar:
            return self._general_gradient(q)
        return np.array(_differentiable(self._planar_at(q)[1]))

    def hessian(self, q, dq=None):
        if not self._is_planar:
            return self._general_hessian(q)
        return np.array(_differentiable(self._planar_at(q)[2]))

    def hessian_rate(self, q, dq, v):
        """d/ds Hess h(q + s v) at s = 0 (3, 3): on a planar arm in closed form
        (:meth:`_planar_rate`), else the base class's central difference."""
        if not self._is_planar:
            return super().hessian_rate(q, dq, v)
        return np.array(self._planar_rate_at(q, v))

    def float_derivatives(self, q, dq, v):
        """(h, ∇h, Hess h, :meth:`hessian_rate` along v) as a float and lists (read-only: the
        memo's), in closed form on a planar arm, else the base class's conversion."""
        if not self._is_planar:
            return super().float_derivatives(q, dq, v)
        h, grad, hess, _ = self._planar_at(q)
        return h, _differentiable(grad), hess, self._planar_rate_at(q, v)

    def _planar_rate_at(self, q, v) -> list:
        """The planar :meth:`hessian_rate` (3×3 lists): the minors' third derivatives are
        their Hessians' formula applied to ∇D·v (:func:`planar_minor_hessians` is linear in
        D), then the product rule (:meth:`_planar_rate`). ≈ 4–8 µs against ≈ 13 µs for the
        central difference (two frame Jacobians and planar evaluations)."""
        _, grad, hess, (D, dD, HD, J) = self._planar_at(q)
        _differentiable(grad)
        _, v1, v2 = v.tolist() if isinstance(v, np.ndarray) else v
        Dr = [p * v1 + r * v2 for _, p, r in dD]
        dDr = [(0.0, h11 * v1 + h12 * v2, h12 * v1 + h22 * v2) for h11, h12, h22 in HD]
        HDr = planar_minor_hessians(Dr, self._signs)
        return _hessian_12(*self._planar_rate(D, dD, HD, J, grad, hess, Dr, dDr, HDr, v1, v2))

    def _planar_rate(self, D, dD, HD, J, grad, hess, Dr, dDr, HDr, v1, v2):  # pragma: no cover
        """(Ḣ_11, Ḣ_12, Ḣ_22) of Hess h along v from the planar terms at q (:meth:`_planar_at`)
        and the rates Dr, dDr, HDr of D, dD, HD (:meth:`hessian_rate`)."""
        raise NotImplementedError

    def _planar_at(self, q):
        """(h, ∇h, Hess h, (D, dD, HD, J)) at q from one frame Jacobian (lists; the last the
        inputs of :meth:`_planar`, for :meth:`hessian_rate`), memoised on the exact q for
        the last :data:`~.base.MEMO_SIZE` q (value, gradient, Hessian and rate at one q share it)."""
        key = QMemo.key(q)
        hit = self._memo.get(key)
        if hit is not None:
            return hit
        J = planar_task_jacobian(self.model, q)
        D, dD = planar_minors(J, self._signs)
        HD = planar_minor_hessians(D, self._signs)
        return self._memo.put(key, (*self._planar(D, dD, HD, J), (D, dD, HD, J.tolist())))

    def _planar(self, D, dD, HD, J) -> tuple[float, list | None, list | None]:  # pragma: no cover
        """h, ∇h (3-list) and Hess h (3×3 lists, None when HD is None) from the minors D,
        their gradients dD (:func:`..kinematic_derivatives.planar_minors`) and Hessians HD
        (:func:`planar_minor_hessians`) of J (2, 3); ∇h and Hess h are None where h is not
        differentiable (J singular, for w and the trace criterion)."""
        raise NotImplementedError

    def _general_value(self, q):  # pragma: no cover
        raise NotImplementedError

    def _general_gradient(self, q):  # pragma: no cover
        raise NotImplementedError

    def _general_hessian(self, q):  # pragma: no cover
        raise NotImplementedError


def _differentiable(d):
    """``d`` (a derivative from :meth:`_JacobianCriterion._planar`), or LinAlgError where
    it is None (J singular), as inv(JJᵀ) raises in the array path."""
    if d is None:
        raise np.linalg.LinAlgError("Singular matrix")
    return d


def _planar_det(D, dD) -> tuple[float, list]:
    """det JJᵀ = Σ D_jl² (Cauchy–Binet) and its gradient 2 Σ D_jl ∇D_jl, from planar_minors."""
    (a, b, c), (da, db, dc) = D, dD
    return a * a + b * b + c * c, [2.0 * (a * x + b * y + c * z) for x, y, z in zip(da, db, dc)]


def _planar_det_hessian(D, dD, HD) -> tuple[float, float, float]:
    """(∂_1², ∂_1∂_2, ∂_2²) of ½ det JJᵀ = ½ Σ D²: Σ ∇D ∇Dᵀ + D Hess D (row/column 0 zero)."""
    s11 = s12 = s22 = 0.0
    for d, (_, p, r), (h11, h12, h22) in zip(D, dD, HD):
        s11 += p * p + d * h11
        s12 += p * r + d * h12
        s22 += r * r + d * h22
    return s11, s12, s22


def _planar_det_hessian_rate(D, dD, HD, Dr, dDr, HDr) -> tuple[float, float, float]:
    """The rate along v of :func:`_planar_det_hessian`: Σ ∇Ḋ∇Dᵀ + ∇D∇Ḋᵀ + Ḋ Hess D + D Hess Ḋ."""
    s11 = s12 = s22 = 0.0
    for d, (_, p, r), (h11, h12, h22), e, (_, pe, re), (k11, k12, k22) in zip(D, dD, HD, Dr, dDr, HDr):
        s11 += 2.0 * p * pe + e * h11 + d * k11
        s12 += p * re + pe * r + e * h12 + d * k12
        s22 += 2.0 * r * re + e * h22 + d * k22
    return s11, s12, s22


class _GramCriterion(_JacobianCriterion):
    def __init__(self, model=None):
        super().__init__(model)
        self._terms = _LastQ(self._compute_terms)

    def _compute_terms(self, q):
        A, dA, ddA = gram_derivatives(self.model, q)
        Ainv = np.linalg.inv(A)
        X = Ainv @ dA  # (n, m, m): A⁻¹∂_kA
        return A, Ainv, X, ddA


@register_criterion("manipulability")
class Manipulability(_GramCriterion):
    r"""w = √det(JJᵀ) (Yoshikawa 1985): the volume of the velocity ellipsoid, zero exactly at
    the singularities; for the planar arm w² = Mn1² + Mn2² + Mn3² (Cauchy–Binet)."""

    def _general_value(self, q):
        return manipulability(self.model.jacobian(q))

    def _general_gradient(self, q):
        A, _, X, _ = self._terms(q)
        w = np.sqrt(np.linalg.det(A))
        return 0.5 * w * np.trace(X, axis1=1, axis2=2)

    def _general_hessian(self, q):
        A, Ainv, X, ddA = self._terms(q)
        w = np.sqrt(np.linalg.det(A))
        g = np.trace(X, axis1=1, axis2=2)  # ∂_k ln det A
        dg = np.trace(Ainv @ ddA, axis1=2, axis2=3) - np.einsum("lab,kba->kl", X, X)
        return 0.25 * w * np.outer(g, g) + 0.5 * w * dg

    def _planar(self, D, dD, HD, J):
        # w = √det: ∇w = ∇det/(2w), Hess w = Hess(½det)/w − ∇w∇wᵀ/w
        det, ddet = _planar_det(D, dD)
        w = math.sqrt(det)  # = ‖(D_jl)‖, the value's Cauchy–Binet form
        if not w > 0.0:
            return w, None, None
        grad = [0.5 * x / w for x in ddet]
        if HD is None:
            return w, grad, None
        s11, s12, s22 = _planar_det_hessian(D, dD, HD)
        _, g1, g2 = grad
        return w, grad, _hessian_12((s11 - g1 * g1) / w, (s12 - g1 * g2) / w, (s22 - g2 * g2) / w)

    def _planar_rate(self, D, dD, HD, J, grad, hess, Dr, dDr, HDr, v1, v2):
        # Hess w = (S − ∇w∇wᵀ)/w, S = Hess(½det): rate (Ṡ − ġ∇wᵀ − ∇wġᵀ)/w − Hess w ẇ/w, ġ = Hess w v
        w = math.sqrt(D[0] * D[0] + D[1] * D[1] + D[2] * D[2])
        t11, t12, t22 = _planar_det_hessian_rate(D, dD, HD, Dr, dDr, HDr)
        _, g1, g2 = grad
        (_, h11, h12), (_, _, h22) = hess[1], hess[2]
        e1, e2 = h11 * v1 + h12 * v2, h12 * v1 + h22 * v2
        c = (g1 * v1 + g2 * v2) / w
        return ((t11 - 2.0 * e1 * g1) / w - h11 * c, (t12 - e1 * g2 - g1 * e2) / w - h12 * c,
                (t22 - 2.0 * e2 * g2) / w - h22 * c)


def _trace_rate_entry(Ar, A, B, Br, ak, al, bk, bl, gak, gal, gbk, gbl, a, ar, br, ib):
    """One entry (k, l) of the rate of Hess(a/b) = Hess a/b − (∇a∇bᵀ + ∇b∇aᵀ)/b² − a Hess b/b²
    + 2a ∇b∇bᵀ/b³: Ar, A the entry of Hess a's rate and of Hess a, B, Br of Hess b; (ak, al),
    (bk, bl) the entries of ∇a, ∇b, (gak, gal), (gbk, gbl) of their rates; ar = ȧ, br = ḃ, ib = 1/b."""
    ab = ak * bl + bk * al
    bb = bk * bl
    cross = gak * bl + ak * gbl + gbk * al + bk * gal
    return ib * (Ar - ib * (A * br + cross + ar * B + a * Br)
                 + 2.0 * ib * ib * (ab * br + a * B * br + ar * bb + a * (gbk * bl + bk * gbl))
                 - 6.0 * ib * ib * ib * a * bb * br)


@register_criterion("trace_criterion")
class TraceCriterion(_GramCriterion):
    r"""h = 1 / tr((JJᵀ)⁻¹) = 1 / Σ σ_i⁻²: bounded by σ_min² ≥ h ≥ σ_min²/m, so it tracks the
    smallest singular value of J and vanishes at a singularity (the thesis's third criterion)."""

    def _general_value(self, q):
        J = self.model.jacobian(q)
        return float(1.0 / np.trace(np.linalg.inv(J @ J.T)))

    def _trace_terms(self, q):
        A, Ainv, X, ddA = self._terms(q)
        t = np.trace(Ainv)
        XA = X @ Ainv  # A⁻¹∂_kA A⁻¹
        dt = -np.trace(XA, axis1=1, axis2=2)
        XX = np.einsum("lab,kbc->lkac", X, XA)  # A⁻¹∂_lA A⁻¹∂_kA A⁻¹
        ddt = (np.trace(XX, axis1=2, axis2=3) + np.trace(XX, axis1=2, axis2=3).T
               - np.trace(Ainv @ ddA @ Ainv, axis1=2, axis2=3))
        return t, dt, ddt

    def _general_gradient(self, q):
        t, dt, _ = self._trace_terms(q)
        return -dt / t**2

    def _general_hessian(self, q):
        t, dt, ddt = self._trace_terms(q)
        return -ddt / t**2 + 2.0 * np.outer(dt, dt) / t**3

    def _planar(self, D, dD, HD, J):
        # h = 1/tr(A⁻¹) = det A / tr A for 2×2 A; ∂_k tr A = 2 Σ_i J_i·∂_kJ_i = 2 Σ_{i<k} s_i D_ik
        det, ddet = _planar_det(D, dD)
        (x0, x1, x2), (z0, z1, z2) = J.tolist()
        tr = x0 * x0 + z0 * z0 + x1 * x1 + z1 * z1 + x2 * x2 + z2 * z2
        if not det > 0.0:
            return det / tr, None, None
        s0, s1, _ = self._signs
        dtr = (0.0, 2.0 * s0 * D[0], 2.0 * (s0 * D[1] + s1 * D[2]))
        h = det / tr
        grad = [(a * tr - det * b) / (tr * tr) for a, b in zip(ddet, dtr)]
        if HD is None:
            return h, grad, None
        # Hess h = Hess det/tr − (∇det∇trᵀ + ∇tr∇detᵀ)/tr² − det Hess tr/tr² + 2 det ∇tr∇trᵀ/tr³,
        # Hess tr = 2 [[s_0 ∂_1D_01, s_0 ∂_2D_01], [·, s_0 ∂_2D_02 + s_1 ∂_2D_12]] (joints 1, 2)
        s11, s12, s22 = _planar_det_hessian(D, dD, HD)
        t11, t12, t22 = _trace_hessian(s0, s1, dD)
        _, a1, a2 = ddet
        _, b1, b2 = dtr
        t2, t3 = tr * tr, tr * tr * tr

        def entry(s, a, b, c, d, t):  # ∂_k∂_l h: Hess(½det)_kl = s, ∂det (a, c), ∂tr (b, d), Hess tr_kl = t
            return 2.0 * s / tr - (a * d + b * c) / t2 - det * t / t2 + 2.0 * det * b * d / t3

        return h, grad, _hessian_12(entry(s11, a1, b1, a1, b1, t11), entry(s12, a1, b1, a2, b2, t12),
                                    entry(s22, a2, b2, a2, b2, t22))

    def _planar_rate(self, D, dD, HD, J, grad, hess, Dr, dDr, HDr, v1, v2):
        # h = a/b, a = det, b = tr: the rate of each term of the Hessian's formula (:meth:`_planar`)
        s0, s1, _ = self._signs
        (x0, x1, x2), (z0, z1, z2) = J
        b = x0 * x0 + z0 * z0 + x1 * x1 + z1 * z1 + x2 * x2 + z2 * z2
        a, (_, a1, a2) = _planar_det(D, dD)
        b1, b2 = 2.0 * s0 * D[0], 2.0 * (s0 * D[1] + s1 * D[2])
        s11, s12, s22 = _planar_det_hessian(D, dD, HD)
        A = (2.0 * s11, 2.0 * s12, 2.0 * s22)  # Hess a
        B = _trace_hessian(s0, s1, dD)
        Ar = tuple(2.0 * x for x in _planar_det_hessian_rate(D, dD, HD, Dr, dDr, HDr))  # rate of Hess a
        Br = _trace_hessian(s0, s1, dDr)  # its rate: the same formula of the minors' rates (linear)
        ar, br = a1 * v1 + a2 * v2, b1 * v1 + b2 * v2  # ȧ, ḃ
        ga = (A[0] * v1 + A[1] * v2, A[1] * v1 + A[2] * v2)  # ∇ȧ = Hess a v
        gb = (B[0] * v1 + B[1] * v2, B[1] * v1 + B[2] * v2)  # ∇ḃ
        ib = 1.0 / b
        (g1, g2), (e1, e2), c = ga, gb, (a, ar, br, ib)
        return (_trace_rate_entry(Ar[0], A[0], B[0], Br[0], a1, a1, b1, b1, g1, g1, e1, e1, *c),
                _trace_rate_entry(Ar[1], A[1], B[1], Br[1], a1, a2, b1, b2, g1, g2, e1, e2, *c),
                _trace_rate_entry(Ar[2], A[2], B[2], Br[2], a2, a2, b2, b2, g2, g2, e2, e2, *c))


def _trace_hessian(s0: float, s1: float, dD) -> tuple[float, float, float]:
    """Hess tr(J Jᵀ) over joints 1, 2, entries (11, 12, 22), from the minors' gradients ∇D
    (linear in them): 2 [[s_0 ∂_1D_01, s_0 ∂_2D_01], [·, s_0 ∂_2D_02 + s_1 ∂_2D_12]]."""
    (_, p01, r01), (_, _, r02), (_, _, r12) = dD
    return 2.0 * s0 * p01, 2.0 * s0 * r01, 2.0 * (s0 * r02 + s1 * r12)


def _minors_pair(mi, mj, mk, ni, nj, nk, pi, ri, pj, rj, qi, ti, qj, tj, Hk, Hrk):
    """The rate of (m_i m_j) Hess m_k + m_k (∇m_i∇m_jᵀ + ∇m_j∇m_iᵀ), entries (11, 12, 22): m the
    minors, n their rates, (p, r) their gradients (joints 1, 2) and (q, t) the rates of those,
    Hk, Hrk Hess m_k and its rate."""
    o, orate = mi * mj, ni * mj + mi * nj
    return (orate * Hk[0] + o * Hrk[0] + 2.0 * (nk * pi * pj + mk * (qi * pj + pi * qj)),
            orate * Hk[1] + o * Hrk[1] + nk * (pi * rj + pj * ri)
            + mk * (qi * rj + pi * tj + qj * ri + pj * ti),
            orate * Hk[2] + o * Hrk[2] + 2.0 * (nk * ri * rj + mk * (ti * rj + ri * tj)))


@register_criterion("minors_product")
class MinorsProduct(_JacobianCriterion):
    r"""h = Mn1 Mn2 Mn3, the product of the signed 2×2 minors of the 2×3 task Jacobian
    (digest §5, after Chang 1989): Mn = r1 × r2 with r1, r2 the rows of J (so J Mn = 0).

    It vanishes at a singularity (all minors zero) but also wherever any single minor is
    zero, which happens at regular configurations; its sign changes there, so maximising
    it is not the same as keeping J away from rank loss (the thesis found it fails)."""

    def __init__(self, model=None):
        if model is None:
            raise InvalidParameter("criterion MinorsProduct needs a robot model (model=RobotModel)")
        if (model.m, model.nq) != (2, 3):
            raise InvalidParameter(
                f"minors_product needs a 2-row task on 3 joints (the planar arm), got m = {model.m}, "
                f"n = {model.nq}")
        super().__init__(model)
        self._minors = _LastQ(self._compute_minors)

    def _compute_minors(self, q):
        """Mn (3,), ∂Mn/∂q (3, n), ∂²Mn/∂q² (3, n, n), by the product rule on r1 × r2."""
        d = jacobian_derivatives(self.model, q)
        r1, r2 = d.J
        d1, d2 = d.H[0].T, d.H[1].T  # (n, 3): row k is ∂r/∂q_k
        t1, t2 = d.T[0].transpose(1, 2, 0), d.T[1].transpose(1, 2, 0)  # (n, n, 3): ∂²r/∂q_k∂q_l
        E = LEVI_CIVITA
        mn = np.einsum("ijk,j,k->i", E, r1, r2)
        dmn = np.einsum("ijk,aj,k->ia", E, d1, r2) + np.einsum("ijk,j,ak->ia", E, r1, d2)
        d12 = np.einsum("ijk,aj,bk->iab", E, d1, d2)
        ddmn = (np.einsum("ijk,abj,k->iab", E, t1, r2) + np.einsum("ijk,j,abk->iab", E, r1, t2)
                + d12 + d12.transpose(0, 2, 1))
        return mn, dmn, ddmn

    def _general_value(self, q):
        return float(np.prod(np.cross(*self.model.jacobian(q))))

    def _general_gradient(self, q):
        mn, dmn, _ = self._minors(q)
        others = np.array([mn[1] * mn[2], mn[0] * mn[2], mn[0] * mn[1]])  # Π_{j≠i} Mn_j
        return others @ dmn

    def _general_hessian(self, q):
        mn, dmn, ddmn = self._minors(q)
        others = np.array([mn[1] * mn[2], mn[0] * mn[2], mn[0] * mn[1]])
        hess = np.einsum("i,ikl->kl", others, ddmn)
        for i in range(3):
            for j in range(3):
                if i != j:
                    hess += mn[3 - i - j] * np.outer(dmn[i], dmn[j])
        return hess

    def _planar(self, D, dD, HD, J):
        # Mn = r1 × r2 = (D_12, −D_02, D_01); h = m0 m1 m2
        m0, m1, m2 = D[2], -D[1], D[0]
        d0, d1, d2 = dD[2], dD[1], dD[0]  # ∇m1 = −d1
        grad = [m1 * m2 * a - m0 * m2 * b + m0 * m1 * c for a, b, c in zip(d0, d1, d2)]
        if HD is None:
            return m0 * m1 * m2, grad, None
        # Hess h = Σ_i (Π_{j≠i} m_j) Hess m_i + Σ_{i≠j} m_k ∇m_i∇m_jᵀ (k the third index)
        o0, o1, o2 = m1 * m2, m0 * m2, m0 * m1
        (h0, h1, h2) = HD[2], HD[1], HD[0]
        (_, p0, r0), (_, p1, r1), (_, p2, r2) = d0, (0.0, -d1[1], -d1[2]), d2

        def entry(k, a0, a1, a2, b0, b1, b2):  # Hess h entry k from ∂_k m (a) and ∂_l m (b)
            return (o0 * h0[k] - o1 * h1[k] + o2 * h2[k] + m2 * (a0 * b1 + a1 * b0)
                    + m1 * (a0 * b2 + a2 * b0) + m0 * (a1 * b2 + a2 * b1))

        return m0 * m1 * m2, grad, _hessian_12(entry(0, p0, p1, p2, p0, p1, p2),
                                               entry(1, p0, p1, p2, r0, r1, r2),
                                               entry(2, r0, r1, r2, r0, r1, r2))

    def _planar_rate(self, D, dD, HD, J, grad, hess, Dr, dDr, HDr, v1, v2):
        # the product rule on Hess h = Σ_k (m_i m_j) Hess m_k + m_k (∇m_i∇m_jᵀ + ∇m_j∇m_iᵀ), {i, j, k}
        # = {0, 1, 2}; m = (D_12, −D_02, D_01), so m_1's terms change sign
        (_, p2, r2), (_, q1, t1), (_, p0, r0) = dD  # ∇D_01, ∇D_02, ∇D_12: ∇m = (∇D_12, −∇D_02, ∇D_01)
        (_, pe2, re2), (_, qe1, te1), (_, pe0, re0) = dDr
        p1, r1, pe1, re1 = -q1, -t1, -qe1, -te1
        m0, m1, m2 = D[2], -D[1], D[0]
        n0, n1, n2 = Dr[2], -Dr[1], Dr[0]
        H0, Hr0, H2, Hr2 = HD[2], HDr[2], HD[0], HDr[0]
        H1, Hr1 = tuple(-x for x in HD[1]), tuple(-x for x in HDr[1])
        a = _minors_pair(m0, m1, m2, n0, n1, n2, p0, r0, p1, r1, pe0, re0, pe1, re1, H2, Hr2)
        b = _minors_pair(m0, m2, m1, n0, n2, n1, p0, r0, p2, r2, pe0, re0, pe2, re2, H1, Hr1)
        c = _minors_pair(m1, m2, m0, n1, n2, n0, p1, r1, p2, r2, pe1, re1, pe2, re2, H0, Hr0)
        return a[0] + b[0] + c[0], a[1] + b[1] + c[1], a[2] + b[2] + c[2]
