"""Regenerate docs/results.md (the thesis's tables beside ours) and its figures."""

import argparse
import sys
from pathlib import Path

try:
    import puma_redundancy  # noqa: F401
except ImportError:  # run from a checkout without installing
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "src"))

from puma_redundancy.app.report import make_report

if __name__ == "__main__":
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--out", type=Path, default=Path("docs"), help="output folder (default docs)")
    p.add_argument("--workers", type=int, default=None, help="worker processes (default: CPU count)")
    args = p.parse_args()
    print(f"wrote {make_report(args.out, args.workers)}")
