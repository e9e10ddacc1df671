"""``trirotor-sitl``: start the simulator and the autopilot as two processes (the two-process link lands later)."""
from __future__ import annotations

import sys


def main(argv: list[str] | None = None) -> int:
    sys.stderr.write("trirotor-sitl: not yet: the two-process SITL link is issue 4; "
                     "run scripts/reproduce_paper.py for the in-process closed loop\n")
    return 2


if __name__ == "__main__":
    raise SystemExit(main())
