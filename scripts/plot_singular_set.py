#!/usr/bin/env python
r"""Figure of the planar PUMA's singular set (the thesis, chapter IV).

Left: joint space. The manipulability √det(JJᵀ) does not depend on q1 (the joint axes
are parallel), so it is drawn over (q2, q3); the singular set is the four points where
it vanishes, each a line along q1 in 3-D joint space, labelled with its type
(:func:`puma_redundancy.analysis.singular_set.classify`). The box is the joint ranges of q2, q3.
Right: the x-z plane. Each singular family's tool points, swept over q1, make a circle
around the shoulder: solid for q1 inside its range, dotted outside; the scenario circle
of ``singularity_pinv`` is drawn on top. With ``--runs`` the joint and tool paths of the
pseudo-inverse and of the manipulability gradient projection on that circle are added
(two 4 s runs on the plant, a few seconds).

    python scripts/plot_singular_set.py [--out FILE] [--runs]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

try:
    import puma_redundancy  # noqa: F401
except ImportError:
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "src"))

from puma_redundancy.robot import puma560 as P
from puma_redundancy.robot.model import RobotModel
from puma_redundancy.analysis.singular_set import FAMILIES, classify, manipulability, singular_set

#: Grid of the manipulability map [deg] (q2, q3): a little more than a turn each, so that
#: every singular point shows once whole, at 2° resolution (the map is smooth).
GRID_Q2 = np.arange(-100.0, 301.0, 2.0)
GRID_Q3 = np.arange(-200.0, 301.0, 2.0)
RUNS = (("singularity_pinv", "pinv", "tab:red"), ("singularity_manipulability_gp", "gradient projection of w",
                                                  "tab:green"))


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--out", type=Path, default=Path("out") / "singular_set.png", help="PNG file to write")
    p.add_argument("--runs", action="store_true", help="add the pinv and gradient-projection runs")
    args = p.parse_args(argv)

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    model = RobotModel.planar_puma()
    W = np.array([[manipulability(model.jacobian(np.deg2rad([0.0, a, b]))) for a in GRID_Q2]
                  for b in GRID_Q3])
    fig, (ax_q, ax_x) = plt.subplots(1, 2, figsize=(13, 7.5))
    cs = ax_q.contourf(GRID_Q2, GRID_Q3, W, levels=20, cmap="viridis")
    fig.colorbar(cs, ax=ax_q, label="manipulability √det(JJᵀ) [m²/rad²]")
    lo, hi = np.rad2deg(P.Q_MIN), np.rad2deg(P.Q_MAX)
    ax_q.add_patch(plt.Rectangle((lo[1], lo[2]), hi[1] - lo[1], hi[2] - lo[2], fill=False, ec="white",
                                 ls="--",
                                 label="joint ranges"))
    styles = {1: ("x", "tab:red"), 2: ("s", "tab:orange"), 3: ("o", "white")}
    q1_range = np.linspace(P.Q_MIN[0], P.Q_MAX[0], 200)
    q1_all = np.linspace(-np.pi, np.pi, 361)
    for f in FAMILIES:
        c = classify(model, np.array([0.0, f.q2, f.q3]))
        marker, color = styles[c.kind]
        for dq2 in (0.0, -360.0):  # the folded elbow also appears at q2 − 360°
            for dq3 in (0.0, -360.0):
                a, b = np.rad2deg(f.q2) + dq2, np.rad2deg(f.q3) + dq3
                if GRID_Q2[0] <= a <= GRID_Q2[-1] and GRID_Q3[0] <= b <= GRID_Q3[-1]:
                    ax_q.plot(a, b, marker, color=color, ms=10, mew=2)
                    ax_q.annotate(f"{f.name}\ntype {c.kind}", (a, b), (6, 6), textcoords="offset points",
                                  color="white", fontsize=8)
        for q1s, ls in ((q1_all, ":"), (q1_range, "-")):
            pts = np.array([model.tool_position(q) for q in singular_set(q1s)[f.name]])
            ax_x.plot(pts[:, 0], pts[:, 1], ls, color=color if c.kind != 3 else "tab:blue",
                      label=f"{f.name} (r = {f.radius:.4f} m, type {c.kind})" if ls == "-" else None)
    ax_q.set(xlabel="q2 [deg]", ylabel="q3 [deg]", xlim=(GRID_Q2[0], GRID_Q2[-1]),
             ylim=(GRID_Q3[0], GRID_Q3[-1]),
             title="singular set in joint space (a line along q1 at each point)")
    from puma_redundancy.app.scenarios import get_scenario

    sp = get_scenario("singularity_pinv").params
    th = np.linspace(0, 2 * np.pi, 200)
    cx, cz = sp["trajectory.center"]
    R = sp["trajectory.radius"]
    ax_x.plot(cx + R * np.cos(th), cz + R * np.sin(th), "k--", lw=1, label="singularity_pinv circle")
    if args.runs:
        from puma_redundancy.app.scenarios import run_scenario

        for name, label, color in RUNS:
            rec = run_scenario(name).record
            qd = np.rad2deg(rec.q)
            ax_q.plot(qd[:, 1], qd[:, 2], color=color, lw=1.5, label=f"{label} (q2, q3; clipped)")
            ax_x.plot(rec.x[:, 0], rec.x[:, 1], color=color, lw=1, label=f"{label}: tool (plant)")
    ax_x.plot(0, 0, "ks", ms=6)
    ax_x.set(xlabel="x [m]", ylabel="z [m]", aspect="equal",
             title="images of the singular set in the x-z plane")
    for ax in (ax_q, ax_x):  # below the axes, so that no singular point is hidden
        ax.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.1), ncol=2)
    fig.tight_layout()
    args.out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(args.out, dpi=120)
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
