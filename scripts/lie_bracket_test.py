#!/usr/bin/env python
"""Print the Lie-bracket repeatability test (Shamir & Yomdin) of every standard velocity
map of the planar PUMA at sampled configurations (``puma_redundancy.analysis.repeatability``)."""

import argparse
import sys
from pathlib import Path

try:
    import puma_redundancy  # noqa: F401
except ImportError:  # run from a checkout without installing
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "src"))

import numpy as np

from puma_redundancy.analysis.repeatability import REPEATABLE_TOL, report
from puma_redundancy.app.scenarios import resolve_params

if __name__ == "__main__":
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--count", type=int, default=20, help="configurations sampled (default 20)")
    p.add_argument("--seed", type=int, default=6, help="random seed (default 6)")
    args = p.parse_args()
    if args.count < 1:
        print(f"error: --count must be a positive integer, got {args.count}", file=sys.stderr)
        sys.exit(2)
    print(f"repeatable: every bracket's relative residual outside span G <= {REPEATABLE_TOL:g}")
    rest = np.deg2rad(resolve_params("drift_pinv")["initial"]["q0_deg"])  # the cyclicity runs' start
    for r in report(rest, args.count, args.seed):
        print(r.line())
