"""Your own run in ten lines: a circle of your choice, a resolver object, a cylinder beside
the arm (the plain self-motion does not avoid it: it passes about 20 mm from it).

    python examples/own_run.py
"""

import puma_redundancy as pr

circle = pr.TrapezoidalCircle(center=(0.65, -0.25), radius=0.1, period=3.0, accel_time=0.75)
resolver = pr.make_resolver("pinv_self_motion", alpha=-4.0)  # damps the self-motion harder
result = pr.simulate(resolver, circle, obstacle=pr.Obstacle(center=(0.35, -0.1), radius=0.05))
m = result.metrics
print(f"status {result.record.status}: max tracking error {m['max_err_mm']:.4f} mm (MuJoCo's tool site), "
      f"min clearance {m['min_clearance_mm']:.1f} mm, saturated steps {m['tau_saturated_steps']}")
