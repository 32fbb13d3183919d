#!/usr/bin/env python3
"""Replay bagnold's regime judgement on a run's thermo.csv with other [steady] settings, without
rerunning it. A thin wrapper: the judgement is `bagnold judge` (src/analysis/FlowRegime.cpp, the
same code a run uses; the criterion is in docs/regimes.md), so the two cannot drift apart.

    scripts/rejudge.py RUN_DIR [--window W] [--blocks B] [--significance Z] [--tolerance T]
                       [--stopped-ke E] [--unstable-windows N] [--liftoff-rise R] [--grains N] [--timeline]

The bagnold executable: $BAGNOLD, else build/bagnold of this checkout, else `bagnold` on PATH."""
import os
import shutil
import sys


def main():
    if len(sys.argv) < 2 or sys.argv[1] in ("-h", "--help"):
        print(__doc__)
        return 0 if len(sys.argv) >= 2 else 2
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    exe = os.environ.get("BAGNOLD") or os.path.join(root, "build", "bagnold")
    if not os.access(exe, os.X_OK):
        exe = shutil.which("bagnold")
    if not exe:
        sys.stderr.write("rejudge.py: no bagnold executable (set BAGNOLD, or build it with scripts/setup.sh)\n")
        return 2
    os.execv(exe, [exe, "judge"] + sys.argv[1:])


if __name__ == "__main__":
    sys.exit(main())
