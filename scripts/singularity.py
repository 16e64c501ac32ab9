#!/usr/bin/env python
"""Classify a configuration of the planar PUMA (regular, singular type 1, 2 or 3): a thin
shim over ``puma_redundancy.app.singular_set_cli`` (see ``python scripts/singularity.py --help``)."""

import sys
from pathlib import Path

try:
    import puma_redundancy  # noqa: F401
except ImportError:
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "src"))

from puma_redundancy.app.singular_set_cli import main

if __name__ == "__main__":
    sys.exit(main())
