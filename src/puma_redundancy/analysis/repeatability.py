r"""The Lie-bracket repeatability test (Shamir & Yomdin 1988; the thesis, ch. VI).

A resolver written as q̇ = G(q) ẋ, G (n, m) with columns g_1..g_m (vector fields on joint
space), is repeatable on every closed tool path in a region iff the distribution spanned
by its columns is involutive there: every Lie bracket

    [g_i, g_j] = (∂g_j/∂q) g_i − (∂g_i/∂q) g_j

lies in span{g_1, ..., g_m} (Frobenius: the joints then move on an m-dimensional integral
manifold, q a function of x). With m = 2 there is one bracket per configuration.

:func:`bracket_residual` evaluates the bracket by central differences of G along g_i
and g_j (:data:`BRACKET_STEP`) and returns the part of it outside span G, relative to
the size of the two terms whose difference makes the bracket: a number of order one
when the test fails, of the order of the finite-difference error (≈ 1e-9) when it holds.
:func:`repeatability_test` applies it at sampled configurations and says "repeatable"
when every residual is below :data:`REPEATABLE_TOL`.

:func:`standard_maps` gives the velocity maps of the project's resolvers: Jᵀ, J⁺, the
weighted inverses W⁻¹Jᵀ(JW⁻¹Jᵀ)⁻¹ (W = M(q), and the constant kinematic weight W = C⁻¹
of the thesis's joint compliance), the extended Jacobian G = J_e⁻¹[I ; 0] (Baillieul),
and the two cyclic resolvers of :mod:`..resolvers.integrable_inverse` (the integrable inverse, and
the z-level improvement's limit map, the tangent map of its manifold Nᵀ∇h1 = 0). The
cyclic maps are tested at configurations projected onto their manifolds, where their
runs live; they pass off them as well, being tangent to the level sets of a function of
q (Nᵀ∇h, or N̂ᵀK(q − q_r) for the integrable inverse). Acceleration-level laws have a free
self-motion velocity; the test concerns their velocity-level map q̇ = G(q) ẋ (for the
z-level scheme, the map its motion converges to).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from ..errors import InvalidParameter
from ..robot.model import RobotModel
from ..numerics.linalg import pinv_full_row_rank
from ..criteria import make_criterion
from ..criteria.compliance_energy import ComplianceEnergy
from ..resolvers.extended_jacobian import optimality, project_onto_optimality
from ..resolvers.integrable_inverse import THESIS_COMPLIANCE, Z_CRITERION, integrable_map

VelocityMap = Callable[[np.ndarray], np.ndarray]

#: Joint-space step [rad] of the central differences of G: truncation ~ s², round-off
#: ~ ε_mach/s, balanced near ε_mach^(1/3) ≈ 6e-6 (≈ 1e-10 relative error on the PUMA).
BRACKET_STEP = 1e-5

#: Relative residual below which a bracket counts as in the span of G. Measured at 20
#: sampled configurations (:func:`report`): the repeatable maps stay below 2e-9 (the
#: finite-difference error), the non-repeatable ones (Jᵀ, J⁺, weighted) range from
#: 1.5e-4 to 0.8. 1e-6 sits 500 times above the first and 150 times below the second.
REPEATABLE_TOL = 1e-6

#: Sampling: the central 80 % of each joint range, σ_min(J) ≥ 0.05 m/rad (away from
#: singular J, where every inverse degrades).
RANGE_FRACTION, SIGMA_MIN = 0.8, 0.05


def directional_derivative(G: VelocityMap, q: np.ndarray, v: np.ndarray, step: float = BRACKET_STEP):
    """(∂G/∂q) v (n, m): central difference of G along the unit vector of v, times |v|."""
    speed = float(np.linalg.norm(v))
    if speed == 0:
        return np.zeros_like(G(q))
    u = v / speed
    return (G(q + step * u) - G(q - step * u)) * (speed / (2 * step))


def span_residual(G: np.ndarray, v: np.ndarray) -> np.ndarray:
    """The part of v outside the column space of G: v − G (GᵀG)⁻¹Gᵀ v."""
    return v - G @ np.linalg.lstsq(G, v, rcond=None)[0]


@dataclass(frozen=True)
class BracketResidual:
    """One bracket [g_i, g_j] at q: the bracket, its part outside span G (``outside``)
    and ``relative`` = |outside| / (|(∂g_j/∂q) g_i| + |(∂g_i/∂q) g_j|)."""

    q: np.ndarray
    pair: tuple[int, int]
    bracket: np.ndarray
    outside: np.ndarray
    relative: float


def bracket_residual(G: VelocityMap, q: np.ndarray, i: int = 0, j: int = 1,
                     step: float = BRACKET_STEP) -> BracketResidual:
    """The Lie bracket [g_i, g_j] of G's columns at q and its residual outside span G."""
    q = np.asarray(q, dtype=float)
    G0 = G(q)
    a = directional_derivative(G, q, G0[:, i], step)[:, j]  # (∂g_j/∂q) g_i
    b = directional_derivative(G, q, G0[:, j], step)[:, i]  # (∂g_i/∂q) g_j
    bracket = a - b
    outside = span_residual(G0, bracket)
    scale = np.linalg.norm(a) + np.linalg.norm(b)
    relative = float(np.linalg.norm(outside) / scale) if scale > 0 else 0.0
    return BracketResidual(q, (i, j), bracket, outside, relative)


@dataclass(frozen=True)
class RepeatabilityReport:
    """The test at sampled configurations: every bracket residual, the largest relative
    one, and the verdict (all below ``tol``)."""

    name: str
    residuals: tuple[BracketResidual, ...]
    tol: float

    @property
    def max_relative(self) -> float:
        return max(r.relative for r in self.residuals)

    @property
    def min_relative(self) -> float:
        return min(r.relative for r in self.residuals)

    @property
    def repeatable(self) -> bool:
        return self.max_relative <= self.tol

    def line(self) -> str:
        verdict = "repeatable" if self.repeatable else "NOT repeatable"
        return (f"{self.name:<38} {verdict:<15} relative bracket residual outside span G: max "
                f"{self.max_relative:.2e}, min {self.min_relative:.2e} ({len(self.residuals)} brackets)")


def repeatability_test(name: str, G: VelocityMap, configurations, tol: float = REPEATABLE_TOL,
                       step: float = BRACKET_STEP) -> RepeatabilityReport:
    """Every bracket of G's columns at each configuration (n ≥ m + 1, m ≥ 2)."""
    configurations = [np.asarray(q, dtype=float) for q in configurations]
    if not configurations:
        raise InvalidParameter("repeatability_test needs at least one configuration")
    m = G(configurations[0]).shape[1]
    if m < 2:
        raise InvalidParameter(f"a Lie bracket needs at least 2 columns of G, got {m}")
    pairs = [(i, j) for i in range(m) for j in range(i + 1, m)]
    return RepeatabilityReport(name, tuple(bracket_residual(G, q, i, j, step)
                                           for q in configurations for i, j in pairs), tol)


def sample_configurations(model, count: int, rng: np.random.Generator) -> list[np.ndarray]:
    """``count`` random configurations (see :data:`RANGE_FRACTION`, :data:`SIGMA_MIN`)."""
    mid, half = (model.q_min + model.q_max) / 2, RANGE_FRACTION * (model.q_max - model.q_min) / 2
    out = []
    for _ in range(1000 * count):
        q = mid + half * rng.uniform(-1, 1, model.nq)
        if np.linalg.svd(model.jacobian(q), compute_uv=False).min() >= SIGMA_MIN:
            out.append(q)
            if len(out) == count:
                return out
    raise InvalidParameter(f"found only {len(out)} of {count} well-conditioned configurations")


def on_manifold(model, criterion, configurations) -> list[np.ndarray]:
    """Each configuration moved onto the manifold Nᵀ∇h = 0 of ``criterion`` at its own
    tool position (Newton, :func:`project_onto_optimality`); those where no point of the
    manifold is found, or J is ill-conditioned there, are left out."""
    out = []
    for q in configurations:
        try:
            p = project_onto_optimality(model, criterion, "minors", q)
        except InvalidParameter:
            continue
        if np.linalg.svd(model.jacobian(p), compute_uv=False).min() >= SIGMA_MIN:
            out.append(p)
    return out


# -- the velocity maps of the project's resolvers ----------------------------------------


def transpose_map(model) -> VelocityMap:
    """G = Jᵀ (the transpose; its gain only scales the brackets)."""
    return lambda q: model.jacobian(q).T


def pinv_map(model) -> VelocityMap:
    """G = J⁺ = Jᵀ(JJᵀ)⁻¹."""
    return lambda q: pinv_full_row_rank(model.jacobian(q))


def weighted_map(model, W: np.ndarray | None = None) -> VelocityMap:
    """G = W⁻¹Jᵀ(JW⁻¹Jᵀ)⁻¹ with a constant weight W, or W = M(q) when ``W`` is None."""

    def G(q):
        J = model.jacobian(q)
        Wq = model.compute(q, np.zeros_like(q)).M if W is None else W
        WJt = np.linalg.solve(Wq, J.T)
        return WJt @ np.linalg.inv(J @ WJt)

    return G


def extended_map(model, criterion, method: str = "minors") -> VelocityMap:
    """G = J_e⁻¹[I ; 0], J_e = [J ; ∂(Nᵀ∇h)/∂q] (Baillieul): tangent to every level set
    of g = Nᵀ∇h, hence integrable wherever J_e is invertible."""

    def G(q):
        J = model.jacobian(q)
        Je = np.vstack([J, optimality(model, criterion, method, q, J)[1]])
        m, n = J.shape
        return np.linalg.solve(Je, np.vstack([np.eye(m), np.zeros((n - m, m))]))

    return G


def standard_maps(model, rest: np.ndarray):
    """name → (velocity map, criterion whose manifold the configurations are projected
    onto, or None) for the project's resolvers; ``rest`` [rad] is the integrable
    inverse's rest posture (the scenarios' start configuration)."""

    K = np.diag(1.0 / np.asarray(THESIS_COMPLIANCE))
    h1 = make_criterion(Z_CRITERION, model)
    position_norm = make_criterion("joint_position_norm", model)
    return {
        "transpose (J^T)": (transpose_map(model), None),
        "pseudo-inverse (J^+)": (pinv_map(model), None),
        "weighted, W = M(q)": (weighted_map(model), None),
        "weighted, W = C^-1 (thesis C)": (weighted_map(model, K), None),
        "extended Jacobian, h = sum q^2": (extended_map(model, position_norm), None),
        "z-level h1 (on its manifold)": (extended_map(model, h1), h1),
        "integrable inverse (on its manifold)": ((lambda q: integrable_map(model, K, rest, q)),
                                                 ComplianceEnergy(THESIS_COMPLIANCE, rest)),
    }


def report(rest: np.ndarray, count: int = 20, seed: int = 6) -> list[RepeatabilityReport]:
    """The test of every standard map at ``count`` sampled configurations of the planar
    PUMA (projected onto the map's manifold where it has one); ``rest`` [rad] is the
    integrable inverse's rest posture (:func:`standard_maps`)."""
    model = RobotModel.planar_puma()
    samples = sample_configurations(model, count, np.random.default_rng(seed))
    out = []
    for name, (G, crit) in standard_maps(model, rest).items():
        qs = samples if crit is None else on_manifold(model, crit, samples)
        out.append(repeatability_test(name, G, qs))
    return out
