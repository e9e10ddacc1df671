"""``trirotor-autopilot`` / ``python -m autopilot``: the autopilot process."""
from __future__ import annotations

from autopilot.app import main

if __name__ == "__main__":
    raise SystemExit(main())
