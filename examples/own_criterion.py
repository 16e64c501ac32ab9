"""Your own criterion: a posture cost h(q) = ½ Σ w_i (q_i − r_i)², checked against finite
differences the way the project checks its own, then used by gradient projection.

    python examples/own_criterion.py
"""

import numpy as np

import puma_redundancy as pr


class WeightedPosture(pr.Criterion):
    """h = ½ Σ w_i (q_i − r_i)² [rad²]: pulls joint i to r_i with weight w_i."""

    def __init__(self, rest, weights):
        self.rest, self.weights = np.asarray(rest, dtype=float), np.asarray(weights, dtype=float)

    def evaluate(self, q, dq, order=1, along=None):
        e = q - self.rest
        hessian = np.diag(self.weights) if order >= 2 else None
        rate = np.zeros_like(hessian) if along is not None else None  # a quadratic: constant Hessian
        return pr.Derivatives(0.5 * float(self.weights @ e**2), self.weights * e, hessian, rate)


robot = pr.RobotModel.planar_puma()
posture = WeightedPosture(rest=np.deg2rad([-30.0, 165.0, -5.0]), weights=[1.0, 1.0, 4.0])
report = pr.check_criterion(posture, robot)
print("derivatives:", "ok" if report.ok else report.failures,
      {k: f"{v:.1e}" for k, v in report.errors.items()})

# ... and the same object drives gradient projection on the plant: the wrist is held near -5°
resolver = pr.make_resolver("gradient_projection", criterion=posture, alpha=-2.0)
result, plain = pr.simulate(resolver), pr.simulate("pinv")
drift = [abs(r.record.q[:, 2] - posture.rest[2]).max() for r in (result, plain)]
print(f"gradient projection: {result.record.status}, max tracking error {result.metrics['max_err_mm']:.4f} mm, "
      f"max |q3 - rest| {drift[0]:.3f} rad (pseudo-inverse: {drift[1]:.3f} rad)")
