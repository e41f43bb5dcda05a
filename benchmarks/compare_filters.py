"""Per-joint bank, arm filter and RTS smoother on the seven-stage run of each robot.

    python benchmarks/compare_filters.py [ROBOT ...]      (default: every bundled arm)

Prints, per robot, the table of docs/estimation.md (DE RMS / max, lag while pressing, false
torque in free vibration, mean NIS against its 95 % band, wall time per tick) and the targets
of the whole-arm estimation issue that the arm filter misses; exit code 1 if it misses any.
"""

from __future__ import annotations

import sys

from sea_multilink import SeaRobot, bundled_names, load_config
from sea_multilink.experiments.filter_comparison import compare_filters, format_rows, shortfalls


def main(names: list[str]) -> int:
    missed = []
    arms = [n for n in bundled_names() if len(load_config(n).joints) > 1]  # not the rig
    for name in names or arms:
        rows = compare_filters(SeaRobot.from_yaml(name, calibrated=False))
        print(f"#### {name}, seven-stage, seed 0\n")
        print(format_rows(rows))
        short = shortfalls(rows)
        print("\narm filter against the targets: " + ("all met" if not short else ""))
        for line in short:
            print(f"- {line}")
        print()
        missed += short
    return 1 if missed else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
