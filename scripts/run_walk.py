#!/usr/bin/env python
"""Walk the WABIAN-2R-like biped with hydraulic hip-pitch joints.

A thin wrapper over ``hydrobiped walk`` (same code, same options):

    python scripts/run_walk.py --steps 20 --controller proposed --record walk.rrd
    python scripts/run_walk.py --hips servo --json
    python scripts/run_walk.py --help
"""
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from hydrobiped.cli import main  # noqa: E402

if __name__ == "__main__":
    sys.exit(main(["walk", *sys.argv[1:]]))
