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

**Planar fast path** (:meth:`value_and_gradient`, what the gradient projections call once
per control step): on a planar 3-joint arm every criterion is a function of the minors D_jl of J
alone (det A = Σ D_jl², tr A = Σ |J_i|²), and their derivatives follow from J itself
(:func:`..kinematic_derivatives.planar_minors`), so h and ∇h come from the measured
state's J in Python floats, with no Pinocchio call: ≈ 3 µs instead of ≈ 150 µs (value()
and gradient() through :func:`..kinematic_derivatives.jacobian_derivatives`).
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import InvalidParameter
from ..kinematic_derivatives import LEVI_CIVITA, jacobian_derivatives, planar_axis_signs, planar_minors
from .base import Criterion, register_criterion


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


class _JacobianCriterion(Criterion):
    """A criterion of J(q); ``value_and_gradient`` takes the measured state's J."""

    variable = "q"

    def __init__(self, model=None):
        if model is None:
            raise InvalidParameter(f"criterion {type(self).__name__} needs a robot model (model=RobotModel)")
        self.model = model
        self._signs = planar_axis_signs(model)

    def value_and_gradient(self, kin) -> tuple[float, np.ndarray]:
        """h and ∇h at the state of ``kin`` (a Kinematics): from kin.J in closed form on a
        planar arm (module doc), else :meth:`value` and :meth:`gradient` at kin.q."""
        if self._signs is None or self.model.nq != 3:
            return self.value(kin.q, kin.dq), self.gradient(kin.q, kin.dq)
        h, grad = self._planar(kin.J, *planar_minors(kin.J, self._signs))
        return h, np.array(grad)

    def _planar(self, J, D, dD) -> tuple[float, list]:  # pragma: no cover
        """h and ∇h (list) from the minors D and their derivatives dD (planar_minors)."""
        raise NotImplementedError


def _planar_det(D, dD) -> tuple[float, list]:
    """det JJᵀ = Σ D_jl² (Cauchy–Binet) and its gradient 2 Σ D_jl ∇D_jl, from planar_minors."""
    (a, b, c), (da, db, dc) = D, dD
    return a * a + b * b + c * c, [2.0 * (a * x + b * y + c * z) for x, y, z in zip(da, db, dc)]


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

    def value(self, q, dq):
        from ..singularity import manipulability

        return manipulability(self.model.jacobian(q))

    def gradient(self, q, dq):
        A, _, X, _ = self._terms(q)
        w = np.sqrt(np.linalg.det(A))
        return 0.5 * w * np.trace(X, axis1=1, axis2=2)

    def hessian(self, q, dq):
        A, Ainv, X, ddA = self._terms(q)
        w = np.sqrt(np.linalg.det(A))
        g = np.trace(X, axis1=1, axis2=2)  # ∂_k ln det A
        dg = np.trace(Ainv @ ddA, axis1=2, axis2=3) - np.einsum("lab,kba->kl", X, X)
        return 0.25 * w * np.outer(g, g) + 0.5 * w * dg

    def _planar(self, J, D, dD):
        det, ddet = _planar_det(D, dD)
        w = math.sqrt(det)  # = ‖(D_jl)‖, the value's Cauchy–Binet form
        if not w > 0.0:
            raise np.linalg.LinAlgError("Singular matrix")  # as inv(JJᵀ) in the array path
        return w, [0.5 * x / w for x in ddet]


@register_criterion("trace_criterion")
class TraceCriterion(_GramCriterion):
    r"""h = 1 / tr((JJᵀ)⁻¹) = 1 / Σ σ_i⁻²: bounded by σ_min² ≥ h ≥ σ_min²/m, so it tracks the
    smallest singular value of J and vanishes at a singularity (the thesis's third criterion)."""

    def value(self, q, dq):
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

    def gradient(self, q, dq):
        t, dt, _ = self._trace_terms(q)
        return -dt / t**2

    def hessian(self, q, dq):
        t, dt, ddt = self._trace_terms(q)
        return -ddt / t**2 + 2.0 * np.outer(dt, dt) / t**3

    def _planar(self, J, D, dD):
        # h = 1/tr(A⁻¹) = det A / tr A for 2×2 A; ∂_k tr A = 2 Σ_i J_i·∂_kJ_i = 2 Σ_{i<k} s_i D_ik
        det, ddet = _planar_det(D, dD)
        if not det > 0.0:
            raise np.linalg.LinAlgError("Singular matrix")  # as inv(JJᵀ) in the array path
        (x0, x1, x2), (z0, z1, z2) = J.tolist()
        s0, s1, _ = self._signs
        tr = x0 * x0 + z0 * z0 + x1 * x1 + z1 * z1 + x2 * x2 + z2 * z2
        dtr = (0.0, 2.0 * s0 * D[0], 2.0 * (s0 * D[1] + s1 * D[2]))
        return det / tr, [(a * tr - det * b) / (tr * tr) for a, b in zip(ddet, dtr)]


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

    def value(self, q, dq):
        return float(np.prod(np.cross(*self.model.jacobian(q))))

    def gradient(self, q, dq):
        mn, dmn, _ = self._minors(q)
        others = np.array([mn[1] * mn[2], mn[0] * mn[2], mn[0] * mn[1]])  # Π_{j≠i} Mn_j
        return others @ dmn

    def hessian(self, q, dq):
        mn, dmn, ddmn = self._minors(q)
        others = np.array([mn[1] * mn[2], mn[0] * mn[2], mn[0] * mn[1]])
        hess = np.einsum("i,ikl->kl", others, ddmn)
        for i in range(3):
            for j in range(3):
                if i != j:
                    hess += mn[3 - i - j] * np.outer(dmn[i], dmn[j])
        return hess

    def _planar(self, J, D, dD):
        # Mn = r1 × r2 = (D_12, −D_02, D_01)
        m0, m1, m2 = D[2], -D[1], D[0]
        d0, d1, d2 = dD[2], dD[1], dD[0]
        return m0 * m1 * m2, [m1 * m2 * a - m0 * m2 * b + m0 * m1 * c for a, b, c in zip(d0, d1, d2)]
