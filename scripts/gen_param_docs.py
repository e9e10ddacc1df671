#!/usr/bin/env python3
"""Write docs/parameters.md from the parameter declarations (autopilot/vehicle/parameters.py)."""
from __future__ import annotations

from pathlib import Path

from autopilot.vehicle.parameters import all_params, markdown

DOC_PATH = Path(__file__).resolve().parents[1] / "docs" / "parameters.md"

if __name__ == "__main__":
    DOC_PATH.write_text(markdown())
    print(f"wrote {DOC_PATH} ({len(all_params())} parameters)")
