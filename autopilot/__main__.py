"""``trirotor-autopilot``: the autopilot process (its MAVLink HIL link lands with issue 4)."""
from __future__ import annotations

import sys


def main(argv: list[str] | None = None) -> int:
    sys.stderr.write("trirotor-autopilot: not yet: the MAVLink HIL link is issue 4\n")
    return 2


if __name__ == "__main__":
    raise SystemExit(main())
