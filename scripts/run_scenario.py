#!/usr/bin/env python
"""Run a named scenario without installing the package: a thin shim over
``puma_redundancy.app.cli`` (see ``python scripts/run_scenario.py --help``)."""

import sys
from pathlib import Path

try:
    import puma_redundancy  # noqa: F401
except ImportError:
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "src"))

from puma_redundancy.app.cli import main

if __name__ == "__main__":
    sys.exit(main())
