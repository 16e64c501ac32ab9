"""Chapter II scenarios: every generalised inverse of the thesis's chapter II on the nominal circle."""

from __future__ import annotations

from .core import Scenario, register_scenario

# Chapter II (thesis ch. II): every generalised inverse on the nominal circle, default
# parameters. Tracking within 0.1 mm is the phenomenon of an exact inverse (the thesis
# measured ≈ 1.8 mm with its own model errors); the transpose is not an inverse of J.
_TRACKS = ("max_err_mm", "<=", 0.1)  # the foundation issue's acceptance: ≤ 0.1 mm
_CHAPTER2 = {
    "pinv": ("Moore–Penrose pseudo-inverse on the nominal circle (thesis table II, row 1)",
             "J⁺ = Jᵀ(JJᵀ)⁻¹, the minimum-norm joint acceleration; no self-motion. The baseline "
             "every later method is compared with.", _TRACKS),
    "pinv_self_motion": ("Pseudo-inverse plus self-motion damping h = Σq̇² (table II, row 2)",
                         "J⁺ with the gradient projection α(I − J⁺J)∇h, h = Σq̇ᵢ², α = −2: the internal "
                         "motion is damped; the tool path is unchanged.", _TRACKS),
    "svd": ("Truncated-SVD inverse on the nominal circle (table II, row 3)",
            "J⁺ = VΣ⁺Uᵀ with singular values below 1e-3 m/rad dropped; equals the pseudo-inverse "
            "away from singularities, as on this circle.", _TRACKS),
    "svd_self_motion": ("Truncated-SVD inverse plus self-motion damping (table II, row 3)",
                        "As svd, plus the gradient projection of h = Σq̇ᵢ² with α = −2.", _TRACKS),
    "transpose": ("Jacobian transpose on the nominal circle (table II, row 4)",
                  "J# = Jᵀ: no inversion, but JJᵀ ≠ I, so the commanded task acceleration is only "
                  "approximated and the tracking error grows (the thesis: 3.7 mm against 1.8 mm).",
                  ("max_err_mm", ">", 1.0)),
    "transpose_self_motion": ("Jacobian transpose plus self-motion damping (table II, row 5)",
                              "As transpose, plus the gradient projection of h = Σq̇ᵢ² with α = −2.",
                              ("max_err_mm", ">", 1.0)),
    "weighted": ("Inertia-weighted inverse W = M(q) on the nominal circle (table II, row 6)",
                 "J_W = M⁻¹Jᵀ(JM⁻¹Jᵀ)⁻¹, the dynamically consistent inverse that minimises q̈ᵀMq̈ "
                 "(Khatib 1987).", _TRACKS),
    "weighted_self_motion": ("Inertia-weighted inverse plus self-motion damping",
                             "As weighted, plus the gradient projection of h = Σq̇ᵢ² with α = −2.", _TRACKS),
    "extended_jacobian_split": ("Extended Jacobian, null space by column split (table II, row 7)",
                                "Baillieul's extended Jacobian with h = Σqᵢ² and N = [−J_a⁻¹J_b; I]: "
                                "a square 3×3 Jacobian, the arm behaves as a non-redundant one.", _TRACKS),
    "extended_jacobian_minors": ("Extended Jacobian, null space by signed minors (table II, row 7)",
                                 "Baillieul's extended Jacobian with h = Σqᵢ² and N from the signed 2×2 "
                                 "minors of J.", _TRACKS),
}
_THESIS_ROWS = {
    "pinv": "pseudo-inverse", "pinv_self_motion": "pseudo-inverse + self-motion", "svd": "SVD",
    "svd_self_motion": "SVD + self-motion", "transpose": "transpose", "transpose_self_motion": "transpose + self-motion",
    "weighted": "weighted inverse (W = A)", "weighted_self_motion": None,
    "extended_jacobian_split": "extended Jacobian, N formula 1", "extended_jacobian_minors": "extended Jacobian, N formula 2",
}
for _name_, (_summary, _doc, _key) in _CHAPTER2.items():
    _row = _THESIS_ROWS[_name_]
    register_scenario(Scenario(
        _name_, _summary, _doc + " Nominal circle (trajectory defaults): 0.15 m radius centred at "
        "(0.6681, -0.2323) m, 4 s, one revolution, from the seed [-30, 165, -5] deg.", {"resolver": _name_}, _key,
        thesis_row=None if _row is None else ("2.1", _row)))
