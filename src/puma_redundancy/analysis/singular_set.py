r"""Chapter IV analysis: where the planar PUMA is singular and whether self-motion avoids it.

**The singular set** (the thesis, ch. IV). J (2×3) loses rank where its three signed 2×2 minors
Mn_i vanish together. The joint axes are parallel, so J_i is the joint-to-tool vector
p − o_i turned by 90°, and rank J < 2 exactly when the shoulder, elbow, wrist centre and
tool are collinear. With the forearm offset β = atan2(d4, a3) ≈ 87.31°, that is

    q2 ∈ {β, β + π}  (elbow straight / folded),   q3 ∈ {π/2 − β, 3π/2 − β}  (wrist straight / folded),

for any q1: four lines in joint space, whose tool points lie on the circles
r = |a2 ± l2 ± L| around the shoulder (l2 = √(a3² + d4²)): 1.064 m (full extension),
0.664 m (folded wrist), 0.2005 and 0.1995 m (folded elbow). Only the full extension is
inside the joint ranges (q2 ∈ [−45°, 225°] and q3 ∈ [−100°, 100°] exclude β + π and
3π/2 − β). The tool never reaches the base axis at a singular configuration
(min r = 0.1995 m), so this arm has no type-2 singularity.

**Classification** at a singular q* with rank J = m − 1 (corank 1). Let u be the unit left
null vector of J (the task direction lost) and K an orthonormal basis of ker J
(n − m + 1 columns). To second order the fibre x⁻¹(x(q*)) near q* is, with q = q* + Kξ,

    ½ ξᵀ Q ξ = 0,    Q = Kᵀ (Σ_j u_j ∂²x_j/∂q²) K      (the normal form of the self-motion map).

The thesis's rule (normal-form approach): q* is not avoidable when the index of Q (its
number of negative eigenvalues) is 0 or n − m + 1, i.e. when Q is definite: ξ = 0 is the
only solution, no self-motion leaves q* (**type 1**; the full extension). When Q is
indefinite and non-degenerate, the fibre crosses itself at q* along the isotropic
directions of Q, and along them the minors grow linearly: self-motion reaches regular
configurations (**type 3**, avoidable; the folded wrist).

The thesis's second test (after Shamir 1990) looks at the minors field N = (Mn1, Mn2, Mn3),
whose integral curves are the self-motions, near its zero q*: for n = m + 1,
∇N = [a]× S with a the common direction of J's rows, so its eigenvalues are 0 and
±σ_max √(−det Q): a real pair (a saddle: trajectories leave q*) exactly when Q is
indefinite, an imaginary pair (a centre: q* isolated) when it is definite. Both tests are
computed and must agree.

Where Q is degenerate (det Q ≈ 0) the second-order terms do not decide; the fibre is then
followed numerically from q* along ker Q (:func:`follow_self_motion`): if the
manipulability stays zero along it the self-motion keeps the arm singular (**type 2**, e.g.
a planar 3R arm with l1 = l2 + l3 folded onto its base axis), otherwise it is type 3.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..numerics.nullspace import manipulability, signed_minors  # noqa: F401  (part of this module's API)
from ..robot import puma560 as P
from ..numerics.kinematic_derivatives import jacobian_derivatives
from ..numerics.nullspace import null_space_minors_derivative
from ..robot.model import RobotModel

#: Forearm offset angle β = atan2(d4, a3) [rad] (≈ 87.31°): the elbow angle q2 that puts
#: the wrist centre on the upper arm's line.
BETA = math.atan2(P.D4, P.A3)
#: Length of the forearm from the elbow axis to the wrist centre [m].
FOREARM = math.hypot(P.A3, P.D4)

#: σ_min(J) [m/rad] below which J is treated as rank-deficient: the issue's 1e-9, about
#: 1e7 times the round-off of J (‖J‖ ≈ 1 m/rad) and far below any σ_min a controller meets.
RANK_TOL = 1e-9
#: |det Q| below DEGENERATE_TOL ‖Q‖² counts as degenerate (second order does not decide).
#: Q is computed from J, ∂²x/∂q² to ~1e-15; at a q* that is singular only to RANK_TOL
#: the isotropic structure is perturbed by ~1e-9 relative, so 1e-6 separates the cases.
DEGENERATE_TOL = 1e-6
#: Self-motion followed to decide a degenerate case: arc length [rad] and step [rad];
#: 0.5 rad is a large self-motion for a 3-joint arm, 5 mrad keeps the predictor's error
#: (second order in the step) far below the corrector's reach.
FOLLOW_ARC = 0.5
FOLLOW_STEP = 0.005
#: Manipulability [m²/rad²] a followed self-motion must reach to count as leaving the
#: singular set: 1e-6 is a million times RANK_TOL·‖J‖ and ~1e-5 of the arm's typical 0.1.
AVOIDED_W = 1e-6
#: Tool displacement [m] beyond which a corrected point is not on the fibre.
FIBRE_TOL = 1e-10

TYPE_NAMES = {
    0: "regular",
    1: "type 1, unavoidable: no self-motion leaves it",
    2: "type 2, unavoidable: self-motion exists but stays singular",
    3: "type 3, avoidable: self-motion reaches regular configurations",
}


# --------------------------------------------------------------------------------------
# The singular set of the planar PUMA
# --------------------------------------------------------------------------------------


@dataclass(frozen=True)
class SingularFamily:
    """One line of the singular set: q2, q3 fixed [rad], q1 free; the tool on the circle of
    radius ``radius`` [m] around the shoulder."""

    name: str
    q2: float
    q3: float
    radius: float
    in_joint_ranges: bool


def _family(name, elbow_folded, wrist_folded):
    q2 = BETA + (math.pi if elbow_folded else 0.0)
    q3 = math.pi / 2 - BETA + (math.pi if wrist_folded else 0.0)
    se = -1.0 if elbow_folded else 1.0
    sw = -1.0 if wrist_folded else 1.0
    radius = abs(P.A2 + se * FOREARM + se * sw * P.TOOL_LENGTH)
    inside = P.Q_MIN[1] <= q2 <= P.Q_MAX[1] and P.Q_MIN[2] <= q3 <= P.Q_MAX[2]
    return SingularFamily(name, q2, q3, radius, inside)


#: The four singular families of the planar PUMA (module doc).
FAMILIES = (
    _family("full_extension", False, False),
    _family("folded_wrist", False, True),
    _family("folded_elbow", True, False),
    _family("folded_elbow_and_wrist", True, True),
)


def singular_set(q1) -> dict[str, np.ndarray]:
    """The singular configurations with shoulder angle(s) ``q1`` [rad]: family name →
    (len(q1), 3) array of configurations [rad] where all three minors of J vanish."""
    q1 = np.atleast_1d(np.asarray(q1, dtype=float))
    return {f.name: np.column_stack([q1, np.full_like(q1, f.q2), np.full_like(q1, f.q3)]) for f in FAMILIES}


def nearest_singular(q) -> tuple[SingularFamily, np.ndarray]:
    """The singular configuration with the same q1 nearest ``q`` [rad] (angles compared
    modulo 2π), and its family."""
    q = np.asarray(q, dtype=float)

    def wrap(a):
        return (a + math.pi) % (2 * math.pi) - math.pi

    best = min(FAMILIES, key=lambda f: math.hypot(wrap(q[1] - f.q2), wrap(q[2] - f.q3)))
    return best, np.array([q[0], q[1] - wrap(q[1] - best.q2), q[2] - wrap(q[2] - best.q3)])


# --------------------------------------------------------------------------------------
# Measures of J
# --------------------------------------------------------------------------------------


def along_configurations(model, q_rows: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Manipulability (N,) and |signed minors| (N, n) at each row of ``q_rows`` (N, n);
    NaN where a row is not finite (e.g. after a run diverged), and for the minors where
    the task is not 1-redundant (n ≠ m + 1: the signed minors are the null vector's)."""
    q_rows = np.asarray(q_rows, dtype=float)
    w = np.full(len(q_rows), np.nan)
    mn = np.full(q_rows.shape, np.nan)
    one_redundant = model.nq == model.m + 1
    for k, q in enumerate(q_rows):
        if np.all(np.isfinite(q)):
            J = model.jacobian(q)
            if one_redundant:
                mn[k] = np.abs(signed_minors(J))
            w[k] = manipulability(J)
    return w, mn


# --------------------------------------------------------------------------------------
# Classification
# --------------------------------------------------------------------------------------


@dataclass(frozen=True)
class NormalForm:
    """Second-order self-motion map at a corank-1 point: u (m,) the lost task direction,
    K (n, n − m + 1) a basis of ker J, Q = Kᵀ(Σ u_j ∂²x_j/∂q²)K [m/rad²]."""

    u: np.ndarray
    K: np.ndarray
    Q: np.ndarray

    @property
    def index(self) -> int:
        """Number of negative eigenvalues of Q (the thesis's index)."""
        return int(np.sum(np.linalg.eigvalsh(self.Q) < 0))

    @property
    def degenerate(self) -> bool:
        return abs(np.linalg.det(self.Q)) <= DEGENERATE_TOL * max(np.sum(self.Q**2), 1e-300)

    def isotropic_directions(self) -> list[np.ndarray]:
        """Joint-space directions Kξ with ξᵀQξ = 0 (2×2 Q, indefinite): the tangents of the
        fibre's branches through q*."""
        lam, R = np.linalg.eigh(self.Q)
        if lam[0] >= 0 or lam[-1] <= 0 or len(lam) != 2:
            return []
        a, b = math.sqrt(lam[1]), math.sqrt(-lam[0])
        return [self.K @ (R @ np.array([a, s * b])) / math.hypot(a, b) for s in (1.0, -1.0)]


def normal_form(model, q) -> NormalForm:
    """The normal form of the self-motion map at ``q`` (treats the smallest singular value
    of J as zero; meaningful at a singular q)."""
    q = np.asarray(q, dtype=float)
    J = model.jacobian(q)
    m, n = J.shape
    U, _, Vt = np.linalg.svd(J)
    u = U[:, m - 1]
    K = Vt[m - 1:].T
    S = np.einsum("j,jik->ik", u, jacobian_derivatives(model, q, order=1).H)  # Σ u_j ∂²x_j/∂q_i∂q_k
    S = 0.5 * (S + S.T)
    return NormalForm(u, K, K.T @ S @ K)


def minors_field_eigenvalues(model, q) -> np.ndarray:
    """Eigenvalues of ∇N at ``q``, N the signed-minors null vector field (n = m + 1)."""

    q = np.asarray(q, dtype=float)
    dN = null_space_minors_derivative(model.jacobian(q), jacobian_derivatives(model, q, order=1).H)[:, 0, :]
    return np.linalg.eigvals(dN)


def _kernel(J: np.ndarray) -> np.ndarray:
    """Basis (n, k) of the numerical null space: right singular vectors beyond rank m, plus
    those whose singular value is below RANK_TOL."""
    _, s, Vt = np.linalg.svd(J)
    rank = int(np.sum(s > RANK_TOL))
    return Vt[rank:].T


def _correct(model, q, x_target, iters=20, tol=1e-13):
    """Gauss–Newton back onto x(q) = x_target with minimum-norm steps, singular values
    below RANK_TOL dropped."""
    for _ in range(iters):
        e = x_target - model.task_coordinates(q)
        if np.linalg.norm(e) < tol:
            break
        q = q + np.linalg.pinv(model.jacobian(q), rcond=RANK_TOL) @ e
    return q


def follow_self_motion(model, q_start, direction, arc: float = FOLLOW_ARC, step: float = FOLLOW_STEP):
    """Configurations along the self-motion through ``q_start`` [rad], leaving it along
    ``direction`` (projected onto ker J): predictor steps of ``step`` [rad] along the
    kernel direction nearest the previous one, Gauss–Newton corrector back to the start's
    tool point. Stops where the corrector cannot return within FIBRE_TOL (the fibre ends).
    Returns (k, n) configurations, the first being ``q_start``."""
    q = np.array(q_start, dtype=float)
    x_target = model.task_coordinates(q)
    d = np.asarray(direction, dtype=float)
    path = [q.copy()]
    for _ in range(int(round(arc / step))):
        K = _kernel(model.jacobian(q))
        d_new = K @ (K.T @ d)
        d = d_new / np.linalg.norm(d_new) if np.linalg.norm(d_new) > 1e-12 else K[:, 0]
        q_new = _correct(model, q + step * d, x_target)
        if np.linalg.norm(model.task_coordinates(q_new) - x_target) > FIBRE_TOL:
            break  # the corrector found no point of the fibre there: it does not continue
        q = q_new
        path.append(q.copy())
    return np.array(path)


@dataclass(frozen=True)
class Classification:
    """What :func:`classify` found at q.

    Attributes:
        q: configuration [rad]; x: tool point [m]; minors: signed minors [m²/rad²];
        sigma: singular values of J [m/rad]; kind: 0 regular, 1, 2 or 3 (module doc);
        det_Q, index: the normal form's determinant and index (None if regular);
        eigenvalues: of ∇N (None if regular); followed_w: max manipulability reached by
        the followed self-motion (degenerate cases only); reason: one paragraph.
    """

    q: np.ndarray
    x: np.ndarray
    minors: np.ndarray
    sigma: np.ndarray
    kind: int
    reason: str
    det_Q: float | None = None
    index: int | None = None
    eigenvalues: np.ndarray | None = field(default=None)
    followed_w: float | None = None

    @property
    def singular(self) -> bool:
        return self.kind != 0

    @property
    def avoidable(self) -> bool:
        return self.kind == 3

    @property
    def name(self) -> str:
        return TYPE_NAMES[self.kind]


def _eig_text(ev):
    return ", ".join(f"{z.real:+.4g}{z.imag:+.4g}i" for z in ev)


def classify(model, q) -> Classification:
    """Regular, or singular of type 1, 2 or 3, at ``q`` [rad] (module doc)."""
    q = np.asarray(q, dtype=float)
    J = model.jacobian(q)
    m, n = J.shape
    sigma = np.linalg.svd(J, compute_uv=False)
    minors = signed_minors(J) if n == m + 1 else np.array([])
    x = model.task_coordinates(q)
    common = dict(q=q, x=x, minors=minors, sigma=sigma)
    if sigma[-1] > RANK_TOL:
        why = f"σ_min(J) = {sigma[-1]:.3g} m/rad > {RANK_TOL:g}: J has full rank {m}, the task can move in every "
        return Classification(kind=0, reason=why + "direction", **common)
    if m > 1 and sigma[-2] <= RANK_TOL:
        corank = int(np.sum(sigma <= RANK_TOL))
        raise NotImplementedError(f"corank {corank} singularity: only corank 1 is classified")
    nf = normal_form(model, q)
    det_q = float(np.linalg.det(nf.Q))
    ev = minors_field_eigenvalues(model, q) if n == m + 1 else None
    ev_text = f"; eigenvalues of ∇N: {_eig_text(ev)}" if ev is not None else ""
    head = (f"σ_min(J) = {sigma[-1]:.3g} m/rad ≤ {RANK_TOL:g} (all minors ≈ 0): singular. Normal form "
            f"Q = Kᵀ(uᵀ∂²x/∂q²)K has det {det_q:.4g} (m/rad²)² and index {nf.index}{ev_text}. ")
    extra = dict(det_Q=det_q, index=nf.index, eigenvalues=ev)
    if not nf.degenerate:
        if nf.index in (0, len(nf.Q)):
            why = ("Q is definite (index 0 or n − m + 1; ∇N has an imaginary pair: a centre), so ξᵀQξ = 0 "
                   "only at ξ = 0: q is isolated in its fibre and no self-motion leaves it.")
            return Classification(kind=1, reason=head + why, **common, **extra)
        why = ("Q is indefinite (∇N has a real pair ±λ: a saddle), so the fibre crosses itself at q along "
               "the isotropic directions of Q, and along them the minors grow linearly: self-motion "
               "reaches regular configurations.")
        return Classification(kind=3, reason=head + why, **common, **extra)
    # degenerate: follow the fibre along ker Q both ways and look at the manipulability
    lam, R = np.linalg.eigh(nf.Q)
    d = nf.K @ R[:, int(np.argmin(np.abs(lam)))]
    best = 0.0
    moved = 0.0
    for s in (1.0, -1.0):
        path = follow_self_motion(model, q, s * d)
        best = max(best, float(np.max([manipulability(model.jacobian(p)) for p in path])))
        moved = max(moved, float(np.max(np.linalg.norm(path - q, axis=1))))
    follow = (f"Q is degenerate, second order does not decide; the self-motion followed along ker Q for "
              f"{FOLLOW_ARC:g} rad each way moves q by up to {moved:.3g} rad and reaches a manipulability "
              f"of {best:.3g} m²/rad²")
    extra["followed_w"] = best
    if best > AVOIDED_W:
        why = follow + f" > {AVOIDED_W:g}: avoidable."
        return Classification(kind=3, reason=head + why, **common, **extra)
    if moved < 10 * FOLLOW_STEP:
        return Classification(kind=1, reason=head + follow + ": the fibre does not extend, no self-motion.",
                              **common, **extra)
    return Classification(kind=2, reason=head + follow + f" ≤ {AVOIDED_W:g}: the self-motion stays singular.",
                          **common, **extra)


def run_singularity_metrics(q_rows: np.ndarray, model: RobotModel | None = None) -> dict:
    """Metrics of a run's joint positions (N, n) on ``model`` (the run's robot): the smallest
    manipulability √det(JJᵀ) [m²/rad² for the planar task] and, per
    signed m × m minor, the smallest |Mn_i| over the run. A singularity needs all minors
    zero at once: the manipulability (‖Mn‖) is the indicator, the single minors show how
    close each column subset came to dependent. None when there is no finite row or no
    model of the run's joints."""

    q_rows = np.asarray(q_rows, dtype=float)
    if model is None or q_rows.ndim != 2 or q_rows.shape[1] != model.nq or \
            not np.any(np.all(np.isfinite(q_rows), axis=1)):
        return {"min_manipulability_m2": None, "min_abs_minor_m2": None}
    w, mn = along_configurations(model, q_rows)
    minors = np.nanmin(mn, axis=0).tolist() if np.isfinite(mn).any() else None
    return {"min_manipulability_m2": float(np.nanmin(w)), "min_abs_minor_m2": minors}


# --------------------------------------------------------------------------------------
# The thesis's worked example (ch. IV)
# --------------------------------------------------------------------------------------

#: The point of the thesis's worked singular example: q0 = (0.5, π/2 + atan(a3/d4),
#: −atan(a3/d4)) with its a3 = −0.0203 m, d4 = 0.4331 m [rad].
THESIS_EXAMPLE_Q0 = (0.5, math.pi / 2 + math.atan(P.THESIS_A3 / P.THESIS_D4), -math.atan(P.THESIS_A3 / P.THESIS_D4))
#: The Hessian Π(q0) the thesis prints for that point (its normal-form test) [m/rad²].
THESIS_PRINTED_PI = ((-1.6971, -0.8449), (-0.7438, -0.7375))


@dataclass(frozen=True)
class WorkedExample:
    """The thesis's worked example recomputed on a model (:func:`worked_example`).

    Attributes:
        q0: the thesis's point [rad]; sigma: singular values of J there [m/rad].
        chi: −∂x/∂q1 [m/rad] (the thesis's χ = 0.4054); p11: (∂z/∂q1)² / (∂x/∂q1) [m/rad]
            (its −1.6856); y: ∂²z/∂q1∂q̄ (2,) and theta: ∂²z/∂q̄² (2, 2) [m/rad²] (its
            [0.1984, 0.0270] and Θ), q̄ = (q2, q3); scaled_x: (∂z/∂q1 / ∂x/∂q1) ∂²x/∂q̄²
            (its [[−0.9129, −0.1008], [−0.1008, −0.1008]]).
        reduced_hessian: the Hessian [m/rad²] of q̄ ↦ z(q1(q̄), q̄) with q1(q̄) keeping x at
            x(q0) (the implicit-function reduction the thesis's test computes; symmetric).
        singular_q: the exactly singular configuration nearest q0 with the same q1 (the
            stretched arm: q2 = atan2(d4, a3), q3 = π/2 − q2) and classification: its
            :func:`classify` (normal form and ∇N).
    """

    q0: np.ndarray
    sigma: np.ndarray
    chi: float
    p11: float
    y: np.ndarray
    theta: np.ndarray
    scaled_x: np.ndarray
    reduced_hessian: np.ndarray
    singular_q: np.ndarray
    classification: Classification


def worked_example(model, a3: float = P.THESIS_A3, d4: float = P.THESIS_D4) -> WorkedExample:
    """The thesis's worked singular example (ch. IV) on ``model`` (a planar PUMA whose
    task is (x, z); its forearm offset ``a3`` and length ``d4`` [m] place the exactly
    singular stretched arm). Derivatives from the model's Jacobian and kinematic Hessian."""
    q0 = np.array(THESIS_EXAMPLE_Q0)
    J = model.jacobian(q0)
    H = jacobian_derivatives(model, q0, order=1).H  # (m, n, n): ∂²x_j/∂q_i∂q_k
    xq1, zq1 = J[0, 0], J[1, 0]
    # reduction: q1(q̄) keeps x fixed, ∂q1/∂q̄ = −x_q̄ / x_q1; g(q̄) = z(q1(q̄), q̄)
    phi = -J[0, 1:] / xq1
    Hx, Hz = H[0], H[1]

    def second(Hf):  # d²f(q1(q̄), q̄)/dq̄² without the φ_q̄q̄ term
        return (Hf[1:, 1:] + np.outer(Hf[1:, 0], phi) + np.outer(phi, Hf[0, 1:]) + Hf[0, 0] * np.outer(phi, phi))

    phi2 = -second(Hx) / xq1  # ∂²q1/∂q̄² from d²x/dq̄² = 0
    reduced = second(Hz) + zq1 * phi2
    beta = math.atan2(d4, a3)
    q_star = np.array([q0[0], beta, math.pi / 2 - beta])
    return WorkedExample(q0=q0, sigma=np.linalg.svd(J, compute_uv=False), chi=float(-xq1),
                         p11=float(zq1**2 / xq1), y=Hz[0, 1:].copy(), theta=Hz[1:, 1:].copy(),
                         scaled_x=(zq1 / xq1) * Hx[1:, 1:], reduced_hessian=0.5 * (reduced + reduced.T),
                         singular_q=q_star, classification=classify(model, q_star))
