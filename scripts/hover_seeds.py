#!/usr/bin/env python3
"""The two-process hover test's figures over many seeds (the test itself flies one seed).

Runs ``trirotor-sitl`` in lockstep as fast as possible with ``--auto-takeoff 1.0`` per seed and prints, per seed,
the true altitude error mean and spread, the horizontal drift and hold radius, and the attitude-estimate error,
against the test's limits (0.03 m, 0.03 m, 0.3 m, 0.3 m, 1°); ``--json`` makes the last line a JSON object.

    python scripts/hover_seeds.py [--seeds 1-10] [--json]
"""
from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path

from trirotor_sitl.logs import hover_metrics

LIMITS = {"alt_mean_err_m": 0.03, "alt_std_m": 0.03, "drift_m": 0.3, "hold_radius_m": 0.3}


def seeds_from(text: str) -> list[int]:
    out: list[int] = []
    for part in text.split(","):
        lo, _, hi = part.partition("-")
        out += list(range(int(lo), int(hi or lo) + 1))
    return out


def fly(seed: int, extra: list[str]) -> dict:
    with tempfile.TemporaryDirectory() as d:
        cmd = [sys.executable, "-m", "trirotor_sitl.launcher", "--speed-factor", "0", "--duration", "26",
               "--auto-takeoff", "1.0", "--log-dir", d, "--auto-ports", "--seed",
               str(seed), "--quiet", *extra]
        subprocess.run(cmd, check=True, timeout=300, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        return hover_metrics(Path(d))


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--seeds", default="1-10", help="e.g. 1-10 or 1,4,9")
    p.add_argument("--json", action="store_true")
    p.add_argument("extra", nargs="*", help="more trirotor-sitl arguments (after --)")
    a = p.parse_args()
    rows = {}
    print(f"{'seed':>4}{'alt mean [m]':>14}{'alt std [m]':>13}{'drift [m]':>11}{'radius [m]':>12}"
          f"{'att RMS r/p/y [deg]':>22}  within limits")
    for s in seeds_from(a.seeds):
        m = rows[s] = fly(s, a.extra)
        ok = all(abs(m[k]) <= v for k, v in LIMITS.items()) and max(m["att_rms_deg"]) <= 1.0
        att = "/".join(f"{x:.2f}" for x in m["att_rms_deg"])
        print(f"{s:>4}{m['alt_mean_err_m']:>+14.3f}{m['alt_std_m']:>13.3f}{m['drift_m']:>11.3f}"
              f"{m['hold_radius_m']:>12.3f}{att:>22}  {'yes' if ok else 'NO'}", flush=True)
    worst = {k: max(abs(r[k]) for r in rows.values()) for k in LIMITS}
    print("worst: " + ", ".join(f"{k} {v:.3f} (limit {LIMITS[k]})" for k, v in worst.items()))
    if a.json:
        print(json.dumps({"seeds": rows, "worst": worst}))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
