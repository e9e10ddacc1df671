"""Two real processes over real UDP on 127.0.0.1: the autopilot flies on noisy sensors, judged against truth."""
from __future__ import annotations

import random
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from tests.sitl.logs import euler, read_csv, wrap

pytestmark = [pytest.mark.sitl, pytest.mark.slow]


def _run_sitl(tmp_path: Path, duration_s: float, extra: list[str] = ()) -> Path:
    port = random.randint(20000, 40000)
    cmd = [sys.executable, "-m", "ground.sitl", "--speed-factor", "0", "--duration", str(duration_s),
           "--auto-takeoff", "1.0", "--log-dir", str(tmp_path), "--port", str(port), "--seed", "4", "--quiet",
           *extra]
    r = subprocess.run(cmd, timeout=240)
    assert r.returncode == 0, f"trirotor-sitl exited with {r.returncode}"
    return tmp_path


def test_takeoff_and_hover_on_noisy_sensors_against_truth(tmp_path):
    # GIVEN both processes, sensor noise on, light wind (launcher defaults), lockstep as fast as possible
    logs = _run_sitl(tmp_path, 26.0)
    truth, _ = read_csv(logs / "truth.csv")
    est, events = read_csv(logs / "flight.csv")
    done = [t for t, text in events if text.startswith("takeoff complete")]
    # WHEN the autopilot has taken off to 1 m and hovers for 10 s
    assert done, f"no takeoff completed; events: {events}"
    t0 = done[0] + 2_000_000
    t1 = t0 + 10_000_000
    assert truth["time_us"][-1] >= t1, "run too short for a 10 s hover window"
    w = (truth["time_us"] >= t0) & (truth["time_us"] <= t1)
    h = -truth["pos_d"][w]
    # THEN the true altitude error is small in mean and spread
    assert abs(h.mean() - 1.0) <= 0.03, h.mean()
    assert h.std() <= 0.03, h.std()
    # AND the true horizontal drift over the window (mean position of its last second against its first) and the
    # hold radius (largest distance from the window's mean position) stay below 0.3 m
    xy = np.stack([truth["pos_n"][w], truth["pos_e"][w]], axis=1)
    tt = truth["time_us"][w]
    drift = np.linalg.norm(xy[tt > t1 - 1_000_000].mean(axis=0) - xy[tt < t0 + 1_000_000].mean(axis=0))
    assert drift <= 0.3, drift
    assert np.linalg.norm(xy - xy.mean(axis=0), axis=1).max() <= 0.3
    # AND the attitude estimate matches truth within 1° RMS per axis (estimate interpolated on truth times)
    te = est["time_us"]
    er, ep, ey = euler(est["q_w"], est["q_x"], est["q_y"], est["q_z"])
    tr, tp, ty = euler(truth["q_w"][w], truth["q_x"][w], truth["q_y"][w], truth["q_z"][w])
    tt = truth["time_us"][w]
    for e_axis, t_axis in ((er, tr), (ep, tp), (ey, ty)):
        diff = wrap(np.interp(tt, te, np.unwrap(e_axis)) - t_axis)
        assert np.sqrt((diff ** 2).mean()) <= np.radians(1.0), np.degrees(np.sqrt((diff ** 2).mean()))


def test_simulator_reset_bit_restarts_the_estimator_and_disarms(tmp_path):
    import signal
    import time
    # GIVEN both processes flying (auto takeoff), started directly
    port = random.randint(20000, 40000)
    ap = subprocess.Popen([sys.executable, "-m", "autopilot", "--sim", f"udpin:127.0.0.1:{port}", "--gcs", "none",
                           "--auto-takeoff", "1.0", "--log-dir", str(tmp_path)],
                          stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    sim = subprocess.Popen([sys.executable, "-m", "simulator", "--connect", f"udpout:127.0.0.1:{port}",
                            "--speed-factor", "4", "--log-dir", str(tmp_path)],
                           stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        time.sleep(3.0)  # ≈ 12 s simulated: airborne
        # WHEN the simulator resets (SIGUSR1)
        sim.send_signal(signal.SIGUSR1)
        time.sleep(1.0)
    finally:
        sim.terminate()
        sim.wait(timeout=10)
        ap.terminate()
        ap.wait(timeout=10)
    _, events = read_csv(tmp_path / "flight.csv")
    texts = [t for _, t in events]
    # THEN the autopilot saw the reset bit, restarted its estimator and disarmed (it had been airborne)
    assert "airborne" in texts, texts
    assert any(t.startswith("simulator reset") for t in texts), texts
    flight, _ = read_csv(tmp_path / "flight.csv")
    t_reset = next(t for t, text in events if text.startswith("simulator reset"))
    assert (flight["armed"][flight["time_us"] > t_reset + 100_000] == 0).all()
