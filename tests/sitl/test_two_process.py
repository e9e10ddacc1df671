"""Two real processes over real UDP on 127.0.0.1: the autopilot flies on noisy sensors, judged against truth."""
from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from trirotor_sitl.logs import hover_metrics, read_csv

pytestmark = [pytest.mark.sitl, pytest.mark.slow]


def _run_sitl(tmp_path: Path, duration_s: float, extra: list[str] = ()) -> Path:
    cmd = [sys.executable, "-m", "trirotor_sitl.launcher",
           "--speed-factor", "0", "--duration", str(duration_s),
           "--auto-takeoff", "1.0", "--log-dir", str(tmp_path), "--auto-ports", "--seed", "4", "--quiet",
           *extra]
    r = subprocess.run(cmd, timeout=240)
    assert r.returncode == 0, f"trirotor-sitl exited with {r.returncode}"
    return tmp_path


def test_takeoff_and_hover_on_noisy_sensors_against_truth(tmp_path):
    # GIVEN both processes, sensor noise on, light wind (launcher defaults), lockstep as fast as possible
    logs = _run_sitl(tmp_path, 26.0)
    # WHEN the autopilot has taken off to 1 m and hovers for 10 s (from 2 s after "takeoff complete")
    m = hover_metrics(logs, settle_s=2.0, window_s=10.0, alt_m=1.0)
    # THEN the true altitude error is small in mean and spread
    assert abs(m["alt_mean_err_m"]) <= 0.03, m
    assert m["alt_std_m"] <= 0.03, m
    # AND the true horizontal drift over the window (mean position of its last second against its first) and the
    # hold radius (largest distance from the window's mean position) stay below 0.3 m
    assert m["drift_m"] <= 0.3, m
    assert m["hold_radius_m"] <= 0.3, m
    # AND the attitude estimate matches truth within 1° RMS per axis
    assert max(m["att_rms_deg"]) <= 1.0, m


def test_simulator_reset_bit_restarts_the_estimator_and_disarms(tmp_path):
    import signal
    import time
    # GIVEN both processes flying (auto takeoff), started directly
    ready = tmp_path / "ready.json"  # the autopilot binds a free port and says which
    ap = subprocess.Popen([sys.executable, "-m", "autopilot", "--sim", "udpin:127.0.0.1:0", "--gcs", "none",
                           "--auto-takeoff", "1.0", "--log-dir", str(tmp_path), "--ready-file", str(ready)],
                          stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 20.0
    while not ready.exists() and time.monotonic() < deadline:
        time.sleep(0.02)
    port = json.loads(ready.read_text())["hil_port"]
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
