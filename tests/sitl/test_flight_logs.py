"""Flight logs a PX4 user opens with pyulog, from real flights of the real processes (GIVEN / WHEN / THEN): the
autopilot's ULog with PX4's topics, the simulator's ground-truth ULog, agreement between the two, and a log that
survives kill -9."""
from __future__ import annotations

import asyncio
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from pyulog import ULog

from ground.takeoff_hover_land import fly

pytestmark = [pytest.mark.sitl, pytest.mark.slow]

PX4_TOPICS = {"sensor_combined", "vehicle_attitude", "vehicle_local_position", "vehicle_global_position",
              "vehicle_attitude_setpoint", "vehicle_local_position_setpoint", "vehicle_rates_setpoint",
              "actuator_outputs", "vehicle_status", "vehicle_land_detected", "battery_status", "estimator_status"}
OWN_TOPICS = {"ndo_disturbance", "allocation", "tilt_servo", "mission_progress"}
TRUTH_TOPICS = {"vehicle_attitude_groundtruth", "vehicle_local_position_groundtruth",
                "vehicle_global_position_groundtruth", "disturbance_groundtruth"}


def _topic(u: ULog, name: str):
    return next(d for d in u.data_list if d.name == name)


def _children(pid: int) -> list[int]:
    try:
        return [int(x) for x in Path(f"/proc/{pid}/task/{pid}/children").read_text().split()]
    except OSError:
        return []


def test_a_takeoff_hover_land_writes_ulogs_that_pyulog_reads_and_truth_agrees(sitl_factory):
    # GIVEN the SITL WHEN MAVSDK takes off to 1 m, hovers 5 s and lands (one arming: one flight log)
    sitl = sitl_factory("--speed-factor", "2")
    s = asyncio.run(fly(sitl.api_url, alt=1.0, hover_s=5.0, timeout_s=60.0))
    assert all(v == "SUCCESS" for v in s.actions.values())
    sitl.stop()
    data = sitl.log_dir.parent
    flights = sorted((data / "log").glob("*/*.ulg"))
    # THEN there is exactly one flight log, PX4-named (log/YYYY-MM-DD/HH_MM_SS.ulg), and pyulog reads it
    assert len(flights) == 1, flights
    u = ULog(str(flights[0]))
    names = {d.name for d in u.data_list}
    assert PX4_TOPICS | OWN_TOPICS <= names, sorted(PX4_TOPICS | OWN_TOPICS - names)
    # AND system info, every parameter, and the events as logged messages are in it
    assert u.msg_info_dict["sys_name"].startswith("trirotor") and "MPC_XY_CRUISE" in u.initial_parameters
    assert u.initial_parameters["MAV_TYPE"] == 15
    texts = [m.message for m in u.logged_messages]
    assert any("takeoff" in t for t in texts) and any("landed" in t for t in texts), texts
    # AND vehicle_status shows the mode changes (PX4 nav_state: 17 TAKEOFF, 4 LOITER, 18 LAND)
    nav = set(_topic(u, "vehicle_status").data["nav_state"].tolist())
    assert {17, 4, 18} <= nav, nav
    # AND the estimate agrees with the simulator's truth log: z within 0.1 m over the flight
    t = ULog(str(sitl.log_dir / "truth.ulg"))
    assert TRUTH_TOPICS <= {d.name for d in t.data_list}
    est, tru = _topic(u, "vehicle_local_position").data, _topic(t, "vehicle_local_position_groundtruth").data
    z_true = np.interp(est["timestamp"], tru["timestamp"], tru["z"])
    span_s = (est["timestamp"][-1] - est["timestamp"][0]) * 1e-6  # vehicle_local_position: 10 Hz, as PX4
    assert span_s > 8.0 and len(est["z"]) >= 9.0 * span_s, (span_s, len(est["z"]))
    assert np.abs(est["z"] - z_true).max() <= 0.1, np.abs(est["z"] - z_true).max()
    # AND the attitude estimate agrees with the true one within 2° (quaternion angle)
    qa = np.stack([_topic(u, "vehicle_attitude").data[f"q[{k}]"] for k in range(4)], 1)
    tq = _topic(t, "vehicle_attitude_groundtruth").data
    qt = np.stack([np.interp(_topic(u, "vehicle_attitude").data["timestamp"], tq["timestamp"], tq[f"q[{k}]"])
                   for k in range(4)], 1)
    qt /= np.linalg.norm(qt, axis=1, keepdims=True)
    angle = 2 * np.degrees(np.arccos(np.clip(np.abs((qa * qt).sum(1)), 0.0, 1.0)))
    assert np.percentile(angle, 99) <= 2.0, np.percentile(angle, 99)
    # AND pymavlink's mavlogdump.py reads the telemetry log of the ground links (what MAVProxy and QGC replay)
    dump = subprocess.run([sys.executable, str(Path(sys.executable).parent / "mavlogdump.py"), "--types",
                           "HEARTBEAT,COMMAND_LONG,COMMAND_ACK", str(sitl.log_dir / "mav.tlog")],
                          capture_output=True, text=True, timeout=120)
    assert dump.returncode == 0, dump.stderr[-500:]
    kinds = {ln.split("{")[0].split()[-1] for ln in dump.stdout.splitlines() if "{" in ln}
    assert {"HEARTBEAT", "COMMAND_LONG", "COMMAND_ACK"} <= kinds, kinds
    # AND trirotor-report turns the flight log into a self-contained HTML page and its plots, with the truth found
    # next to it, and its summary reads the flight: the 1 m takeoff (truth) and the three modes flown
    from trirotor_sitl import report
    out = sitl.log_dir.parent / "report"
    assert report.main([str(flights[0]), "--out", str(out)]) == 0
    page = (out / "report.html").read_text()
    assert "http://" not in page and "https://" not in page and page.count("data:image/png;base64,") == 9
    fd = report.load(flights[0])
    assert fd.truth_path == sitl.log_dir / "truth.ulg"
    s = report.summary(fd)
    top = float(s["Max altitude"].split("m (truth)")[0].split(", ")[-1])
    assert abs(top - 1.0) <= 0.15, s["Max altitude"]
    assert {"Takeoff", "Hold", "Land"} <= {m.name for m in fd.modes}, fd.modes


def test_a_log_cut_by_kill_9_still_parses(sitl_factory):
    # GIVEN a vehicle that took off (its flight log open)
    sitl = sitl_factory("--auto-takeoff", "2.0")
    data = sitl.log_dir.parent
    deadline = time.monotonic() + 30.0
    while time.monotonic() < deadline and not list((data / "log").glob("*/*.ulg")):
        time.sleep(0.2)
    time.sleep(6.0)
    # WHEN the autopilot process is killed with SIGKILL (no chance to close anything)
    pids = [p for p in _children(sitl.proc.pid)]
    ap = [p for p in pids if b"autopilot" in Path(f"/proc/{p}/cmdline").read_bytes()]
    assert ap, pids
    os.kill(ap[0], signal.SIGKILL)
    sitl.stop()
    # THEN pyulog reads the file up to its last complete message: seconds of attitude data, in order
    f = sorted((data / "log").glob("*/*.ulg"))[-1]
    u = ULog(str(f))
    ts = _topic(u, "vehicle_attitude").data["timestamp"]
    assert (ts[-1] - ts[0]) / 1e6 > 3.0 and np.all(np.diff(ts) > 0)
