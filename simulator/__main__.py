"""``trirotor-sim`` / ``python -m simulator``: the simulator process."""
from __future__ import annotations

from simulator.app.cli import main

if __name__ == "__main__":
    raise SystemExit(main())
