"""``trirotor-autopilot`` / ``python -m autopilot``: the autopilot process."""
from __future__ import annotations

from autopilot.app.cli import main

if __name__ == "__main__":
    raise SystemExit(main())
