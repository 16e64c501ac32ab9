"""The thesis's result tables (chapters II–VI), as data for the thesis-vs-ours report.

Each table maps a row label to the thesis's figures: max tracking errors ``e_x``,
``e_z`` [mm], max torques ``tau`` [N m] (signed as printed; ``"sat."`` where the thesis
only says the torque saturated), and the extra column of tables 5.1 (minimum
robot–obstacle distance [mm]) and 6.1 (max drift between cycle starts, printed units,
likely 1e-3 rad). A scenario names the row it reproduces with ``thesis_row``.
"""

from __future__ import annotations

SAT = "sat."

TABLES: dict[str, dict] = {
    "2.1": {
        "title": "Chapter II: circle tracking with generalised inverses (thesis ch. II)",
        "rows": {
            "pseudo-inverse": {"e_x": 1.84, "e_z": 1.71, "tau": [-72, -46.56, -1.45]},
            "pseudo-inverse + self-motion": {"e_x": 1.83, "e_z": 1.71, "tau": [-71.59, -46.70, -1.31]},
            "SVD": {"e_x": 1.84, "e_z": 1.71, "tau": [-72, -46.56, -1.45]},
            "SVD + self-motion": {"e_x": 1.83, "e_z": 1.71, "tau": [-71.59, -46.70, -1.31]},
            "transpose": {"e_x": 3.68, "e_z": 3.21, "tau": [-76.90, -20.94, -0.53]},
            "transpose + self-motion": {"e_x": 3.75, "e_z": 3.27, "tau": [-79.93, -20.92, -0.53]},
            "weighted inverse (W = A)": {"e_x": 1.86, "e_z": 1.70, "tau": [-73.15, -47.68, -0.24]},
            "extended Jacobian, N formula 1": {"e_x": 0.92, "e_z": 0.30, "tau": [-74.61, -49, 1.17]},
            "extended Jacobian, N formula 2": {"e_x": 0.92, "e_z": 0.30, "tau": [-74.61, -49, 1.17]},
        },
    },
    "3.1": {
        "title": "Chapter III: joint limits and torque limits (thesis ch. III)",
        "rows": {
            "quadratic programming": {"e_x": 1.9, "e_z": 1.7, "tau": [23.75, 16.71, 1.73]},
            "h1, gradient projection": {"e_x": 1.9, "e_z": 1.7, "tau": [23.06, 15.18, 0.22]},
            "h1, extended Jacobian": {"e_x": 1.9, "e_z": 1.7, "tau": [18.81, 15.71, 0.68]},
            "h2, gradient projection": {"e_x": 1.8, "e_z": 1.7, "tau": [18.64, 15.83, 0.63]},
            "h2, extended Jacobian": {"e_x": 1.9, "e_z": 1.7, "tau": [-73.66, -48.12, -0.51]},
            "h3, gradient projection": {"e_x": 1.8, "e_z": 1.7, "tau": [18.40, 16.53, 0.54]},
            "h3, extended Jacobian": {"e_x": 1.87, "e_z": 1.70, "tau": [-73.48, -47.99, 0.22]},
            "dynamic alpha": {"e_x": 1.9, "e_z": 1.7, "tau": [22.05, 17.12, 1.83]},
            "torque optimisation, self-motion": {"e_x": 1.8, "e_z": 1.7, "tau": [143.60, 66.79, 0.95]},
            "torque optimisation, weighted": {"e_x": 1.8, "e_z": 1.7, "tau": [61.97, 75.07, 12.64]},
        },
    },
    "4.1": {
        "title": "Chapter IV: singularity avoidance (thesis ch. IV)",
        "rows": {
            "manipulability, gradient projection": {"e_x": 0.97, "e_z": 1.05, "tau": [-82.10, -34.73, -9.22]},
            "manipulability, extended Jacobian": {"e_x": 7.42, "e_z": 14.60, "tau": [SAT, SAT, SAT]},
            "minors, gradient projection": {"e_x": 11.73, "e_z": 19.76, "tau": [SAT, SAT, SAT]},
            "minors, extended Jacobian": {"e_x": 9.54, "e_z": 663.24, "tau": [SAT, SAT, SAT]},
            "trace, gradient projection": {"e_x": 0.95, "e_z": 1.13, "tau": [-124.61, -35.08, 9.25]},
            "trace, extended Jacobian": {"e_x": 49.46, "e_z": 47.02, "tau": [SAT, SAT, SAT]},
        },
    },
    "5.1": {
        "title": "Chapter V: obstacle avoidance (thesis ch. V); extra column: min robot-obstacle distance [mm]",
        "rows": {
            "Euclidean, gradient projection": {"e_x": 2.53, "e_z": 0.57, "tau": [SAT, SAT, SAT], "min_dist_mm": 89.68},
            "Euclidean, extended Jacobian": {"e_x": 142.53, "e_z": 53.41, "tau": [SAT, SAT, SAT],
                                             "min_dist_mm": 132.74},
            "pseudo-distance, gradient projection": {"e_x": 0.92, "e_z": 0.30, "tau": [-72.55, -46.39, -1.64],
                                                     "min_dist_mm": 104.86},
            "pseudo-distance, extended Jacobian": {"e_x": 0.92, "e_z": 0.30, "tau": [-83.09, -58.39, 9.97],
                                                   "min_dist_mm": 136.18},
            "task priority, joints as critical points": {"e_x": 0.92, "e_z": 0.30, "tau": [-72, -46.56, -1.4],
                                                         "min_dist_mm": 135.93},
            "task priority, critical point on links": {"e_x": 0.92, "e_z": 0.30, "tau": [-72, -46.56, -1.45],
                                                       "min_dist_mm": None},
        },
    },
    "6.1": {
        "title": "Chapter VI: max drift between cycle starts (thesis ch. VI; printed units, likely 1e-3 rad)",
        "rows": {
            "no improvement": {"drift": [7.37, 8.29, -153.47]},
            "improvement at z": {"drift": [-0.062, -0.12, 1.53]},
            "improvement at J#": {"drift": [0.94, 9.66, -100.22]},
        },
    },
}


def thesis_row(table: str, row: str) -> dict:
    """The thesis's figures for ``row`` of ``table``; KeyError names the valid rows."""
    try:
        return TABLES[table]["rows"][row]
    except KeyError:
        valid = list(TABLES[table]["rows"]) if table in TABLES else list(TABLES)
        raise KeyError(f"no thesis row {table!r}/{row!r}; valid: {', '.join(valid)}") from None
