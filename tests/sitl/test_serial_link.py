"""The HIL link over a serial line: two pseudo-terminals joined by a byte relay, as the autopilot will later meet
hardware (HITL over USB serial). Real processes; the bytes pass through tty devices, parsed as a stream."""
from __future__ import annotations

import os
import select
import subprocess
import sys
import threading
import time
import tty

import pytest

from trirotor_sitl.logs import read_csv

pytestmark = [pytest.mark.sitl, pytest.mark.slow]


def _pty() -> tuple[int, str]:
    master, slave = os.openpty()
    tty.setraw(slave)
    name = os.ttyname(slave)
    return master, name, slave


def _relay(a: int, b: int, stop: threading.Event, counts: dict) -> None:
    while not stop.is_set():
        r, _, _ = select.select([a, b], [], [], 0.1)
        for fd in r:
            try:
                data = os.read(fd, 65536)
            except OSError:
                continue
            os.write(b if fd == a else a, data)
            counts[fd] = counts.get(fd, 0) + len(data)


def test_hil_link_flies_over_a_serial_line(tmp_path):
    # GIVEN two pseudo-terminals joined by a relay: the simulator on one, the autopilot on the other
    ma, name_a, sa = _pty()
    mb, name_b, sb = _pty()
    stop, counts = threading.Event(), {}
    th = threading.Thread(target=_relay, args=(ma, mb, stop, counts), daemon=True)
    th.start()
    # no ground links: PX4's default ports (14550, 14540) are another test's under -n 2 (MAVSDK's examples hold
    # 14540), whose client commands whatever vehicle answers there (it once sent this one home: RTL in the hover)
    ap = subprocess.Popen([sys.executable, "-m", "autopilot", "--sim", f"serial:{name_b}:921600", "--auto-takeoff", "1.0",
                           "--gcs", "none", "--log-dir", str(tmp_path)],
                          stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        time.sleep(0.5)
        # WHEN the simulator runs 12 simulated seconds in lockstep over the serial line
        sim = subprocess.run([sys.executable, "-m", "simulator", "--connect", f"serial:{name_a}:921600",
                              "--speed-factor", "0", "--duration", "12", "--log-dir", str(tmp_path),
                              "--stats-file", str(tmp_path / "sim.json")], timeout=180,
                             stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        assert sim.returncode == 0
    finally:
        ap.terminate()
        ap.wait(timeout=10)
        stop.set()
        th.join(timeout=2)
        for fd in (ma, mb, sa, sb):
            os.close(fd)
    import json
    stats = json.loads((tmp_path / "sim.json").read_text())
    truth, events = read_csv(tmp_path / "truth.csv")
    # THEN every lockstep exchange was answered, bytes crossed both ways, and the vehicle took off to ~1 m
    assert stats["lost"] == 0 and stats["actuator_msgs"] >= stats["steps"] - 1
    assert all(v > 10_000 for v in counts.values()) and len(counts) == 2
    assert abs(-truth["pos_d"][-50:].mean() - 1.0) < 0.1
