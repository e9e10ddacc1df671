"""Campaigns on Dask (GIVEN / WHEN / THEN): 20 two-process lockstep flights on a LocalCluster of two workers, one
worker killed mid-run, every result present exactly once; a resumed campaign flies nothing again; a scheduler
that does not answer is a clear error within 10 s."""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import pytest

from trirotor_sitl.campaign.cli import run_campaign
from trirotor_sitl.campaign.spec import build

pytestmark = [pytest.mark.sitl, pytest.mark.slow]

SPEC = {"name": "kill-test", "mode": "sitl", "seeds": {"first": 1, "count": 5},
        "flight": {"takeoff_alt_m": 1.0, "hover_s": 2.0},
        "grid": {"wind_n_m_s": [0.0, 2.0], "controller": ["ndo_pid", "pid"]}}


def test_twenty_flights_survive_a_killed_worker_and_resume_flies_nothing(tmp_path):
    from dask.distributed import Client, LocalCluster
    camp = build(SPEC)
    assert len(camp.runs) == 20
    cluster = LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None)
    try:
        with Client(cluster) as c:
            pids = list(c.run(os.getpid).values())
        killed = []

        def kill_after_three(row, n):  # called in the campaign's thread as results arrive
            if n == 3 and not killed:
                os.kill(pids[0], signal.SIGKILL)  # the worker dies with a flight in progress; the nanny restarts it
                killed.append(pids[0])

        # WHEN the campaign runs on that cluster and one worker is SIGKILLed after the third result
        rows = run_campaign(camp, tmp_path, scheduler=cluster.scheduler_address, progress=False,
                            on_result=kill_after_three)
    finally:
        cluster.close()
    # THEN every run has exactly one result, and they are flights that took off, hovered and landed
    assert killed
    ids = [r["run_id"] for r in rows]
    assert sorted(ids) == sorted(r.run_id for r in camp.runs) and len(set(ids)) == 20
    assert sum(r["ok"] == "True" for r in rows) >= 19, [(r["status"], r.get("error")) for r in rows]
    assert all(float(r["alt_rms_m"]) < 0.1 for r in rows if r["ok"] == "True")
    # AND a second start on the same folder resumes: nothing to fly, the file unchanged
    before = (tmp_path / "results.csv").read_text()
    again = run_campaign(camp, tmp_path, progress=False)
    assert len(again) == 20 and (tmp_path / "results.csv").read_text() == before
    # AND no flight was left running by the killed worker
    time.sleep(1.0)
    left = subprocess.run(["pgrep", "-f", str(tmp_path / "runs")], capture_output=True, text=True).stdout.split()
    assert left == [], left


def test_a_scheduler_that_does_not_answer_is_a_clear_error_within_ten_seconds(tmp_path):
    # GIVEN a port nobody listens on; WHEN the campaign is pointed at it
    spec = tmp_path / "spec.json"
    spec.write_text('{"name": "x", "seeds": [1]}')
    t0 = time.monotonic()
    p = subprocess.run([sys.executable, "-m", "trirotor_sitl.campaign.cli", str(spec), "--scheduler",
                        "tcp://127.0.0.1:9", "--out", str(tmp_path / "o")], capture_output=True, text=True,
                       timeout=60)
    # THEN it stops with the scheduler named, within the 10 s connect timeout (plus start-up)
    assert p.returncode != 0 and "did not answer within 10 s" in p.stderr, p.stderr[-1000:]
    assert time.monotonic() - t0 < 20.0


def test_a_bad_spec_is_refused_before_anything_starts(tmp_path):
    spec = tmp_path / "spec.json"
    spec.write_text('{"name": "x", "seeds": {"first": 0, "count": -3}}')
    p = subprocess.run([sys.executable, "-m", "trirotor_sitl.campaign.cli", str(spec), "--out", str(tmp_path / "o")],
                       capture_output=True, text=True, timeout=60)
    assert p.returncode == 2 and "seeds.count" in p.stderr and not (tmp_path / "o").exists()


def test_against_a_git_revision_prints_both_throughputs_side_by_side(tmp_path):
    # GIVEN a two-run in-process campaign and HEAD as the other version (checked out in a temporary worktree)
    spec = tmp_path / "spec.json"
    spec.write_text('{"name": "sbs", "mode": "inprocess", "seeds": [1, 2], '
                    '"flight": {"takeoff_alt_m": 1.0, "hover_s": 1.0}}')
    before = subprocess.run(["git", "worktree", "list"], capture_output=True, text=True).stdout
    # WHEN it runs with --against HEAD
    p = subprocess.run([sys.executable, "-m", "trirotor_sitl.campaign.cli", str(spec), "--out", str(tmp_path / "o"),
                        "--workers", "1", "--against", "HEAD", "--against-runs", "2"],
                       capture_output=True, text=True, timeout=600)
    # THEN both versions flew both runs, each printed with its real-time factor and flights per core-hour
    assert p.returncode == 0, p.stderr[-2000:]
    import json
    sbs = json.loads((tmp_path / "o" / "side_by_side.json").read_text())
    assert sbs["other_code"] == "HEAD" and len(sbs["runs"]) == 2
    for k in ("this", "other"):
        assert len(sbs[k]["rtf"]) == 2 and all(x > 1.0 for x in sbs[k]["rtf"]), sbs
        assert sbs[k]["flights_per_core_hour"] == pytest.approx(60.0 * sbs[k]["rtf_median"])
    assert "side by side" in p.stdout and "this code" in p.stdout and "ratio this / other" in p.stdout
    # AND the temporary worktree is gone again
    assert subprocess.run(["git", "worktree", "list"], capture_output=True, text=True).stdout == before


def test_against_something_that_is_not_a_version_is_refused_before_anything_flies(tmp_path):
    spec = tmp_path / "spec.json"
    spec.write_text('{"name": "x", "mode": "inprocess", "seeds": [1]}')
    p = subprocess.run([sys.executable, "-m", "trirotor_sitl.campaign.cli", str(spec), "--out", str(tmp_path / "o"),
                        "--against", "no-such-revision-xyz"], capture_output=True, text=True, timeout=60)
    assert p.returncode == 2 and "neither a folder nor a git revision" in p.stderr
    assert not (tmp_path / "o" / "results.csv").exists()


def test_a_mission_file_campaign_in_both_modes_flies_the_plan(tmp_path):
    from pathlib import Path
    from trirotor_sitl.campaign.cli import summarize
    example = Path(__file__).resolve().parents[2] / "examples" / "plans" / "square_20m.plan"
    for mode in ("sitl", "inprocess"):
        # GIVEN the 20 m square mission (0.5 s at each corner) with a 3 m/s wind, two seeds
        camp = build({"name": f"square-{mode}", "mode": mode, "seeds": [1, 2], "fixed": {"wind_n_m_s": 3.0},
                      "flight": {"mission": str(example)}})
        # WHEN the campaign runs
        rows = run_campaign(camp, tmp_path / mode, workers=2, progress=False)
        # THEN every run passed every corner, landed and disarmed, within a GPS-aided estimator's error of the legs
        assert len(rows) == 2
        for r in rows:
            assert r["ok"] == "True", (mode, r["status"], r.get("error"))
            assert float(r["xt_rms_m"]) < 0.5 and float(r["xt_max_m"]) < 1.5, (mode, r["xt_rms_m"], r["xt_max_m"])
            assert 30.0 < float(r["mission_s"]) < 70.0
            # AND the flight ended 1 s after the disarm (--end-after-landed), not at the estimated duration
            assert float(r["mission_s"]) < float(r["sim_s"]) < camp.runs[0].flight["duration_s"] - 10.0, r["sim_s"]
        assert "cross-track RMS median" in summarize(camp, rows)
