"""Campaign throughput side by side with another version of the code (``trirotor-campaign --against``).

The first few runs of the campaign are flown again, one at a time, alternately by this code and by the other
version, in ABBA order (the host's speed drifts between runs, so interleaving hits both alike). Each flight runs
in its own child process, so neither version has a warm start; its real-time factor is simulated seconds over
wall seconds, launch included, as in the campaign's own throughput line.
"""
from __future__ import annotations

import dataclasses
import json
import math
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

from trirotor_sitl.campaign.spec import Campaign, Run
from trirotor_sitl.checkout import env_for

MISSION_S = 60.0  # [s] the mission length that flights per core-hour are counted for


def flights_per_core_hour(rtf: float, mission_s: float = MISSION_S) -> float:
    """Flights of ``mission_s`` [s] one core flies in an hour at the real-time factor ``rtf`` (one flight per core
    at a time: in lockstep both processes share their core)."""
    return 3600.0 * rtf / mission_s

_FLY = """
import json, sys, tempfile
from pathlib import Path
import autopilot, simulator
from trirotor_sitl.campaign.spec import Run
from trirotor_sitl.campaign.flights import run_one
with tempfile.TemporaryDirectory() as d:
    row = run_one(Run(**json.loads(sys.argv[1])), root=d)
row["code"] = [str(Path(m.__file__).resolve().parents[1]) for m in (autopilot, simulator)]
print(json.dumps(row, default=str))
"""


def fly(run: Run, tree: Path | None, timeout_s: float = 900.0) -> dict:
    """Fly ``run`` with the code in ``tree`` (None: this code) in a child process; its result row."""
    p = subprocess.run([sys.executable, "-c", _FLY, json.dumps(dataclasses.asdict(run))], capture_output=True,
                       text=True, env=env_for(tree), cwd=tempfile.gettempdir(), timeout=timeout_s)
    lines = p.stdout.strip().splitlines()
    if p.returncode != 0 or not lines:
        who = "this code" if tree is None else str(tree)
        raise RuntimeError(f"{who} could not fly {run.run_id} (exit {p.returncode}): "
                           f"{(p.stderr.strip() or p.stdout.strip())[-400:]}")
    row = json.loads(lines[-1])
    if tree is not None and any(Path(c) != tree.resolve() for c in row.get("code", ["?"])):
        raise RuntimeError(f"the flight meant for {tree} ran the code in {row.get('code')}: is that version "
                           f"installed in a way that hides PYTHONPATH?")
    return row


def _rtf(row: dict) -> float:
    try:
        w, s = float(row.get("wall_s")), float(row.get("sim_s"))
    except (TypeError, ValueError):
        return math.nan
    return s / w if w > 0 and row.get("status") != "error" else math.nan


def side_by_side(camp: Campaign, other: Path, runs: int = 3) -> dict:
    """The first ``runs`` runs of ``camp`` flown alternately by this code and by ``other``: per version the
    real-time factors, their median and the flights of 60 s per core-hour that median gives."""
    chosen = camp.runs[:max(1, runs)]
    rtf: dict[str, list[float]] = {"this": [], "other": []}
    for i, run in enumerate(chosen):  # ABBA order: neither version always flies first
        for k in (("this", "other") if i % 2 == 0 else ("other", "this")):
            rtf[k].append(_rtf(fly(run, None if k == "this" else other)))
    out: dict = {"runs": [r.run_id for r in chosen], "mode": camp.mode, "other_code": str(other)}
    for k, v in rtf.items():
        good = [x for x in v if math.isfinite(x)]
        med = statistics.median(good) if good else math.nan
        out[k] = {"rtf": v, "rtf_median": med, "flights_per_core_hour": flights_per_core_hour(med)}
    a, b = out["this"]["rtf_median"], out["other"]["rtf_median"]
    out["ratio"] = a / b if b and math.isfinite(a) and math.isfinite(b) else math.nan
    return out


def format_side_by_side(r: dict) -> str:
    lines = [f"  side by side ({r['mode']}; runs {', '.join(r['runs'])} flown again, alternately, one at a time):"]
    for k, name in (("this", "this code"), ("other", r["other_code"])):
        d = r[k]
        lines.append(f"    {name:<38} {d['rtf_median']:6.1f}x real time (runs "
                     f"{', '.join(f'{x:.1f}' for x in d['rtf'])}), {d['flights_per_core_hour']:.0f} flights of "
                     f"60 s per core-hour")
    lines.append(f"    ratio this / other: {r['ratio']:.2f}")
    return "\n".join(lines)
