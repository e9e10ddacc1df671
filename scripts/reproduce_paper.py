#!/usr/bin/env python3
"""Reproduce the seed paper's §4 results with the in-process closed loop (front end of
:mod:`trirotor_sitl.paper.reproduce`, which documents the scenarios and the outputs).

    python scripts/reproduce_paper.py --out DIR [--quick] [--jobs N] [-v]
"""
from __future__ import annotations

import sys

from trirotor_sitl.paper.reproduce import main

if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
