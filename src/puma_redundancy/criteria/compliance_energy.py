r"""The spring energy of a joint compliance (Mussa-Ivaldi & Hogan 1991; the thesis, ch. VI).

Joint springs of compliance C [rad/(N m)] (stiffness K = C⁻¹ [N m/rad]) relaxed at the
rest posture q_r [rad] store

    E(q) = ½ (q − q_r)ᵀ K (q − q_r)   [J],   ∇E = K (q − q_r) [N m],   Hess E = K,

and the minimum of E on a self-motion fibre is the quasi-static equilibrium the integrable
inverse keeps the arm at. Not registered: its rest posture belongs to a run (the integrable
inverse builds it at reset), not to a scenario's choice of criterion.
"""

from __future__ import annotations

import numpy as np

from .criterion import Criterion, Derivatives


class ComplianceEnergy(Criterion):
    """E = ½ (q − q_r)ᵀ K (q − q_r) [J], K = diag(1/C) (module doc).

    Args:
        compliance: the diagonal of C [rad/(N m)], one entry per joint, all > 0.
        rest: the rest posture q_r [rad].
    """

    variable = "q"

    def __init__(self, compliance, rest):
        self.K = np.diag(1.0 / np.asarray(compliance, dtype=float))
        self.K.flags.writeable = False
        self.rest = np.array(rest, dtype=float)
        self._rate = np.zeros_like(self.K)  # the Hessian is constant
        self._rate.flags.writeable = False

    def evaluate(self, q, dq, order=1, along=None):
        d = np.asarray(q, dtype=float) - self.rest
        torque = self.K @ d
        if order < 2:
            return Derivatives(0.5 * float(d @ torque), torque)
        return Derivatives(0.5 * float(d @ torque), torque, self.K, None if along is None else self._rate)
