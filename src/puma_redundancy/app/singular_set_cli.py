r"""Command line: is a configuration of the planar PUMA singular, and of which type?

    python scripts/singularity.py Q1 Q2 Q3 [--rad] [--snap]
    python scripts/singularity.py --list

Prints the signed minors of J, its singular values, the manipulability and the type
(regular, 1, 2 or 3) with the reason (:func:`puma_redundancy.analysis.singular_set.classify`).
Angles are in degrees unless ``--rad``. A configuration typed by hand is never exactly
singular; ``--snap`` classifies the singular configuration nearest it (same q1) instead.
``--list`` prints the four singular families with their type.

Exit codes: 0 done; 2 bad input (one ``error: ...`` line on stderr).
"""

from __future__ import annotations

import argparse
import math
import sys

import numpy as np

from ..errors import InvalidParameter
from ..analysis.singular_set import FAMILIES, classify, manipulability, nearest_singular
from ..robot.model import RobotModel


class _Parser(argparse.ArgumentParser):
    def error(self, message):
        raise InvalidParameter(message)


def _parser():
    p = _Parser(prog="puma-singularity", description="Classify a configuration of the planar PUMA.")
    p.add_argument("q", nargs="*", help="q1 q2 q3 (degrees unless --rad)")
    p.add_argument("--rad", action="store_true", help="the angles are in radians")
    p.add_argument("--snap", action="store_true", help="classify the nearest singular configuration")
    p.add_argument("--list", action="store_true", help="list the singular families and their types")
    return p


def _angles(texts, rad):
    if len(texts) != 3:
        raise InvalidParameter(f"expected 3 joint angles q1 q2 q3, got {len(texts)}; valid: three numbers")
    try:
        q = np.array([float(t) for t in texts])
    except ValueError:
        raise InvalidParameter(f"joint angles must be numbers, got {' '.join(texts)}") from None
    if not np.all(np.isfinite(q)):
        raise InvalidParameter(f"joint angles must be finite, got {' '.join(texts)}")
    return q if rad else np.deg2rad(q)


def report(model, q) -> str:
    """The text printed for configuration ``q`` [rad]."""

    c = classify(model, q)
    family, q_sing = nearest_singular(q)
    lines = [
        f"q          {np.round(np.rad2deg(q), 4).tolist()} deg",
        f"tool       x = {c.x[0]:.4f} m, z = {c.x[1]:.4f} m"
        f" (r = {np.linalg.norm(c.x):.4f} m from the shoulder)",
        "minors     " + ", ".join(f"Mn{i + 1} = {v:.6g}" for i, v in enumerate(c.minors)) + " m²/rad²",
        f"sigma(J)   {', '.join(f'{s:.6g}' for s in c.sigma)} m/rad;"
        f" manipulability {manipulability(model.jacobian(q)):.6g} m²/rad²",
        f"type       {c.kind}: {c.name}",
        f"why        {c.reason}",
    ]
    if not c.singular:
        d = np.rad2deg(np.linalg.norm(q_sing - q))
        lines.append(f"nearest    {family.name} at {np.round(np.rad2deg(q_sing), 4).tolist()} deg "
                     f"({d:.3g} deg away; --snap classifies it)")
    return "\n".join(lines)


def list_families(model) -> str:

    lines = ["family                  q2 [deg]  q3 [deg]  tool radius [m]  in joint ranges  type"]
    for f in FAMILIES:
        c = classify(model, np.array([0.0, f.q2, f.q3]))
        lines.append(f"{f.name:<22}  {math.degrees(f.q2):8.3f}  {math.degrees(f.q3):8.3f}  {f.radius:15.4f}"
                     f"  {'yes' if f.in_joint_ranges else 'no':<15}  {c.kind}")
    return "\n".join(lines)


def main(argv=None) -> int:
    try:
        args = _parser().parse_args(argv)

        model = RobotModel.planar_puma()
        if args.list:
            if args.q:
                raise InvalidParameter("--list takes no joint angles; valid: --list alone, or Q1 Q2 Q3")
            print(list_families(model))
            return 0
        q = _angles(args.q, args.rad)
        if args.snap:
            q = nearest_singular(q)[1]
        print(report(model, q))
        return 0
    except InvalidParameter as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
