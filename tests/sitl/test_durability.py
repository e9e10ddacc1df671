"""A crash or kill -9 of either process never loses the flight log, and lossy links are survived."""
from __future__ import annotations

import os
import json
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from trirotor_sitl.logs import read_csv

pytestmark = [pytest.mark.sitl, pytest.mark.slow]


def test_kill_9_keeps_everything_but_the_last_second(tmp_path):
    # GIVEN both processes flying in real time, logging
    ready = tmp_path / "ready.json"  # the autopilot binds a free port and says which
    ap = subprocess.Popen([sys.executable, "-m", "autopilot", "--sim", "udpin:127.0.0.1:0", "--gcs", "none",
                           "--auto-takeoff", "1.0", "--log-dir", str(tmp_path), "--ready-file", str(ready)],
                          stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 20.0
    while not ready.exists() and time.monotonic() < deadline:
        time.sleep(0.02)
    port = json.loads(ready.read_text())["hil_port"]
    sim = subprocess.Popen([sys.executable, "-m", "simulator", "--connect", f"udpout:127.0.0.1:{port}",
                            "--log-dir", str(tmp_path)], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    time.sleep(8.0)
    # WHEN both are killed with SIGKILL (no handler runs, nothing is flushed at exit)
    for p in (sim, ap):
        os.kill(p.pid, signal.SIGKILL)
    for p in (sim, ap):
        p.wait(timeout=5)
    # THEN both logs parse, and each reaches to within 1 s of the kill (sim time ≈ wall time at speed 1)
    truth, _ = read_csv(tmp_path / "truth.csv")
    flight, events = read_csv(tmp_path / "flight.csv")
    assert len(truth["time_us"]) > 300 and len(flight["time_us"]) > 300
    assert truth["time_us"][-1] - flight["time_us"][-1] < 1_000_000
    assert truth["time_us"][-1] >= 6_500_000  # the simulator ran ~8 s; at most ~1 s is lost at the kill
    assert any("takeoff" in t for _, t in events)
    assert np.isfinite(truth["pos_d"]).all()


def test_hover_with_10_percent_hil_datagram_loss_in_real_time(tmp_path):
    # GIVEN the free-running real-time link (no lockstep) losing 10 % of HIL datagrams in both directions
    cmd = [sys.executable, "-m", "trirotor_sitl.launcher",
           "--no-lockstep", "--hil-loss", "0.1", "--duration", "22",
           "--auto-takeoff", "1.0", "--log-dir", str(tmp_path), "--auto-ports",
           "--seed", "5", "--quiet"]
    # WHEN it takes off and hovers
    assert subprocess.run(cmd, timeout=120).returncode == 0
    truth, _ = read_csv(tmp_path / "truth.csv")
    _, events = read_csv(tmp_path / "flight.csv")
    done = next(t for t, text in events if "takeoff complete" in text)
    w = (truth["time_us"] > done + 2e6) & (truth["time_us"] < done + 12e6)
    # THEN it still hovers within 0.1 m of 1 m
    assert w.sum() > 400
    assert np.abs(-truth["pos_d"][w] - 1.0).max() <= 0.1
