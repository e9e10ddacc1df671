"""MAVSDK-Python's own examples (tests/ecosystem/mavsdk_python_examples/, vendored unmodified from
mavlink/MAVSDK-Python at 4fab80e with its BSD licence) run as written against trirotor-sitl, and judged on the
simulator's truth.

They are written for the classic gRPC MAVSDK-Python (``mavsdk<4``: ``from mavsdk import System``, which the native
``mavsdk`` 4 this project uses refuses), so they run in a virtualenv of their own with ``mavsdk<4`` from PyPI, made
once per session. They connect to ``udpin://0.0.0.0:14540`` and keep wall-clock time (``asyncio.sleep``), so the
SITL runs in real time with its MAVSDK link on 14540, as PX4 SITL's instance 0. An example that never ends by itself
(goto) is stopped with Ctrl-C (SIGINT) once the truth shows it did its job, as a person would.

Those ports (14540, and mavsdk_server's gRPC 50051) are the machine's, so the examples take turns: each holds an
exclusive lock on a file in the temp folder while it runs, whatever pytest-xdist worker it runs on (two at once
connected to each other's vehicle and server). Each example runs in a session of its own and is stopped with its
whole process group, so that its mavsdk_server never outlives it and holds 50051 for the next.
"""
from __future__ import annotations

import fcntl
import json
import math
import os
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from trirotor_sitl.logs import read_csv

pytestmark = [pytest.mark.sitl, pytest.mark.slow]
EXAMPLES = Path(__file__).resolve().parents[1] / "ecosystem" / "mavsdk_python_examples"
HOME_LAT, HOME_LON = 47.397742, 8.545594  # the SITL's default home (PX4's)


def ne_of(lat: float, lon: float) -> tuple[float, float]:
    """[m] north/east of the default home of a WGS84 point: the inverse of ground.common.offset_to_lat_lon's flat
    earth on the WGS84 radii of curvature (well under a centimetre here)."""
    a, e2 = 6378137.0, 6.69437999014e-3
    s = math.sin(math.radians(HOME_LAT))
    den = math.sqrt(1.0 - e2 * s * s)
    return (math.radians(lat - HOME_LAT) * a * (1.0 - e2) / den ** 3,
            math.radians(lon - HOME_LON) * a / den * math.cos(math.radians(HOME_LAT)))


@pytest.fixture(autouse=True)
def machine_ports():
    """One example at a time on this machine: they all need 14540 and 50051 (see the module docstring)."""
    with open(Path(tempfile.gettempdir()) / "trirotor-sitl-mavsdk-examples.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(lock, fcntl.LOCK_UN)


@pytest.fixture(scope="session")
def grpc_python(tmp_path_factory) -> Path:
    """A virtualenv with the classic MAVSDK-Python (mavsdk<4, its mavsdk_server included) from PyPI."""
    venv = tmp_path_factory.mktemp("mavsdk3") / "venv"
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True)
    py = venv / "bin" / "python"
    r = subprocess.run([str(py), "-m", "pip", "install", "-q", "mavsdk<4"], capture_output=True, text=True, check=False)
    assert r.returncode == 0, f"pip install mavsdk<4 failed:\n{r.stdout}\n{r.stderr}"
    return py


class Example:
    """One example against a fresh real-time SITL whose MAVSDK link is on 14540."""

    def __init__(self, sitl_factory, python: Path, name: str, *extra: str, speed: float = 1.0) -> None:
        self.sitl = sitl_factory("--api-port", "14540", *extra, speed=speed)
        assert self.sitl.api_url.endswith(":14540"), self.sitl.api_url
        self.proc = subprocess.Popen([str(python), str(EXAMPLES / f"{name}.py")], cwd=EXAMPLES,
                                     stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                                     start_new_session=True)  # its mavsdk_server in its group: stopped with it
        self.output = ""

    def wait(self, timeout_s: float) -> int:
        """The example's exit code once it ends by itself (fails after timeout_s of wall time)."""
        try:
            self.output, _ = self.proc.communicate(timeout=timeout_s)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.output = self.proc.communicate()[0]
            pytest.fail(f"the example did not end within {timeout_s:g} s; its output:\n{self.output[-3000:]}")
        return self.proc.returncode

    def interrupt(self) -> None:
        """Ctrl-C, as a person stops an example that runs until then."""
        self.proc.send_signal(signal.SIGINT)
        try:
            self.output = self.proc.communicate(timeout=10)[0]
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.output = self.proc.communicate()[0]

    def truth(self):
        cols, _ = read_csv(self.sitl.log_dir / "truth.csv")
        return cols

    def flight(self):
        cols, _ = read_csv(self.sitl.log_dir / "flight.csv")
        return cols

    def wait_truth(self, pred, timeout_s: float, what: str):
        """Poll truth.csv (every second) until ``pred(cols)`` holds; fails after timeout_s of wall time."""
        end = time.monotonic() + timeout_s
        while True:
            try:
                cols = self.truth()
            except FileNotFoundError:  # the simulator has not written its first row yet
                cols = {"time_us": []}
            if len(cols["time_us"]) and pred(cols):
                return cols
            assert time.monotonic() < end, f"{what}: not within {timeout_s:g} s; output:\n{self.output[-2000:]}"
            time.sleep(1.0)

    def _kill_group(self) -> None:
        """SIGKILL the example's whole process group (its mavsdk_server too), if any of it is left."""
        try:
            os.killpg(self.proc.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass

    def stop(self) -> None:
        if self.proc.poll() is None:
            self.proc.kill()
            self.proc.communicate()
        self._kill_group()
        self.sitl.stop()


def landed_disarmed(cols) -> bool:
    return cols["armed"][-1] == 0 and cols["time_us"][-1] > 20e6


def test_takeoff_and_land(sitl_factory, grpc_python, record_property):
    ex = Example(sitl_factory, grpc_python, "takeoff_and_land")
    try:
        # WHEN the example arms, takes off, waits 10 s and lands THEN it ends without an error
        assert ex.wait(120.0) == 0, ex.output[-3000:]
        assert "-- Landing" in ex.output
        # AND the vehicle climbed to MIS_TAKEOFF_ALT (2.5 m) and is back on the ground disarmed near home (truth)
        cols = ex.wait_truth(landed_disarmed, 60.0, "landed and disarmed after the example")
        h = -cols["pos_d"]
        assert 2.3 <= h.max() <= 3.2, h.max()
        assert math.hypot(cols["pos_n"][-1], cols["pos_e"][-1]) < 1.0 and h[-1] < 0.2
        off = math.hypot(cols["pos_n"][-1], cols["pos_e"][-1])
        record_property("figure", f"climbed to {h.max():.2f} m, landed {off:.2f} m from home")
    finally:
        ex.stop()


def test_goto(sitl_factory, grpc_python, record_property):
    ex = Example(sitl_factory, grpc_python, "goto")
    target = ne_of(47.397606, 8.543060)  # the example's goto_location, 20 m above home
    try:
        # WHEN the example takes off and sends goto_location 1 s later THEN (truth) the vehicle gets there at 20 m
        cols = ex.wait_truth(lambda c: math.hypot(c["pos_n"][-1] - target[0], c["pos_e"][-1] - target[1]) < 2.0
                             and abs(-c["pos_d"][-1] - 20.0) < 1.0, 150.0, "at the goto target")
        ex.interrupt()
        assert "Staying connected" in ex.output
        d = math.hypot(cols["pos_n"][-1] - target[0], cols["pos_e"][-1] - target[1])
        record_property("figure", f"reached the target {math.hypot(*target):.0f} m away: {d:.2f} m from it at "
                                  f"{-cols['pos_d'][-1]:.1f} m")
    finally:
        ex.stop()


def test_do_orbit(sitl_factory, grpc_python, record_property):
    ex = Example(sitl_factory, grpc_python, "do_orbit")
    centre = ne_of(47.398036222362471, 8.5450146439425509)
    try:
        # WHEN the example orbits 10 m about its centre at 2 m/s for 60 s, then returns THEN it ends cleanly
        assert ex.wait(150.0) == 0, ex.output[-3000:]
        cols = ex.wait_truth(landed_disarmed, 150.0, "returned, landed and disarmed")
        # AND (truth) during the last 20 s of the orbit (before the return) the vehicle was 10 ± 1 m from the centre
        t = cols["time_us"]
        r = np.hypot(cols["pos_n"] - centre[0], cols["pos_e"] - centre[1])
        f = ex.flight()
        t_rtl = f["time_us"][np.flatnonzero(f["mode"] == "rtl")[0]]
        w = (t > t_rtl - 20e6) & (t <= t_rtl)
        assert np.abs(r[w] - 10.0).max() <= 1.0, np.abs(r[w] - 10.0).max()
        assert math.hypot(cols["pos_n"][-1], cols["pos_e"][-1]) < 1.5
        record_property("figure", f"orbit radius 10 m ± {np.abs(r[w] - 10.0).max():.2f} m (last 20 s), "
                                  "returned and landed")
    finally:
        ex.stop()


def test_offboard_position_ned(sitl_factory, grpc_python, record_property):
    ex = Example(sitl_factory, grpc_python, "offboard_position_ned")
    try:
        # WHEN the example flies its offboard position setpoints THEN it ends cleanly
        assert ex.wait(150.0) == 0, ex.output[-3000:]
        assert "-- Stopping offboard" in ex.output
        cols = ex.truth()
        # AND (truth) it reached (5, 10) m at 5 m up, within 0.5 m
        d = np.hypot(cols["pos_n"] - 5.0, cols["pos_e"] - 10.0) + np.abs(cols["pos_d"] + 5.0)
        assert d.min() < 0.5, d.min()
        record_property("figure", f"(5, 10, −5) m reached within {d.min():.2f} m")
    finally:
        ex.stop()


def test_failure_injection(sitl_factory, grpc_python, record_property):
    ex = Example(sitl_factory, grpc_python, "failure_injection")
    try:
        # WHEN the example climbs toward 20 m and turns the GPS off THEN it ends cleanly
        assert ex.wait(120.0) == 0, ex.output[-3000:]
        assert "-- Injecting GPS failure" in ex.output
        # AND (truth) the vehicle lands without GPS and disarms, not far from where it was
        cols = ex.wait_truth(landed_disarmed, 120.0, "landed and disarmed after the GPS loss")
        d = math.hypot(cols["pos_n"][-1], cols["pos_e"][-1])
        assert d < 10.0, d
        record_property("figure", f"GPS off at {(-cols['pos_d']).max():.0f} m: landed {d:.1f} m from home")
    finally:
        ex.stop()


def test_geofence(sitl_factory, grpc_python, record_property):
    ex = Example(sitl_factory, grpc_python, "geofence")
    try:
        # WHEN the example uploads its polygon and the "no circle" placeholder THEN it ends cleanly (accepted)
        assert ex.wait(60.0) == 0, ex.output[-3000:]
        assert "Geofence uploaded!" in ex.output, ex.output[-2000:]
        record_property("figure", "polygon + zero-radius placeholder accepted")
    finally:
        ex.stop()


def test_firmware_version(sitl_factory, grpc_python, record_property):
    ex = Example(sitl_factory, grpc_python, "firmware_version")
    try:
        assert ex.wait(60.0) == 0, ex.output[-3000:]
        assert "flight_sw_major" in ex.output, ex.output[-2000:]
        record_property("figure", "version read")
    finally:
        ex.stop()


def test_follow_me_example(sitl_factory, grpc_python, record_property):
    ex = Example(sitl_factory, grpc_python, "follow_me_example")
    first = ne_of(47.398039859999997, 8.5455725400000002)  # the example's first fake target location
    try:
        # WHEN the example takes off, starts follow-me and streams its three fake locations (480 m AMSL, with
        # FLW_TGT_ALT_M 2: below home's 488 m), stops follow-me and lands THEN it ends cleanly
        assert ex.wait(150.0) == 0, ex.output[-3000:]
        assert "-- Stopping Follow Me Mode" in ex.output and "-- Landing" in ex.output
        cols = ex.wait_truth(landed_disarmed, 120.0, "landed and disarmed after the example")
        f = ex.flight()
        follow_t = f["time_us"][f["mode"] == "follow"]
        assert len(follow_t), "never in follow-me"
        t = cols["time_us"]
        w = (t >= follow_t[0]) & (t <= follow_t[-1])
        # AND (truth) in follow-me the vehicle flew toward the target (its first location is 33 m north), and,
        # though the target reported itself 8 m below home, never came lower than 0.5 m (the 1 m floor)
        start = np.array([cols["pos_n"][w][0], cols["pos_e"][w][0]])
        toward = np.hypot(*(np.array(first) - start)) - np.hypot(cols["pos_n"][w] - first[0],
                                                                 cols["pos_e"][w] - first[1]).min()
        low = (-cols["pos_d"][w]).min()
        assert toward > 2.0, toward  # of the 6 s the example streams its target (the hold's wander: 0.3 m)
        assert low > 0.5, low
        # AND (truth) the tilt stays clear of FD_FAIL_ANGLE (60°): the reference is held to MPC_TILTMAX_AIR (45°,
        # trim included), the attitude loop overshoots a 45° swing of its direction by ~6°; 5° of margin left.
        # With the limit about trim the reference reached 52° and the vehicle 57°
        tilt = np.degrees(np.arccos(np.clip(1.0 - 2.0 * (cols["q_x"][w] ** 2 + cols["q_y"][w] ** 2), -1.0, 1.0)))
        assert tilt.max() < 55.0, tilt.max()
        record_property("figure", f"followed: {toward:.1f} m toward the target, lowest {low:.2f} m (floor 1 m), "
                                  f"tilt at most {tilt.max():.1f}° (FD_FAIL_ANGLE 60°); landed")
    finally:
        ex.stop()


def _longest_hold_s(t_us, err, tol: float) -> float:
    """[s] the longest run of samples (times t_us) with ``err`` below ``tol``."""
    best, start = 0.0, None
    for t, e in zip(t_us, err):
        if e < tol:
            start = t if start is None else start
            best = max(best, (t - start) * 1e-6)
        else:
            start = None
    return best


def test_offboard_velocity_ned(sitl_factory, grpc_python, record_property):
    ex = Example(sitl_factory, grpc_python, "offboard_velocity_ned")
    legs = {"up": (0.0, 0.0, -2.0), "north": (2.0, 0.0, 0.0), "south": (-2.0, 0.0, 0.0), "west": (0.0, -2.0, 0.0),
            "east": (0.0, 2.0, 0.0), "down": (0.0, 0.0, 1.0)}  # the example's setpoints, 4 s each
    try:
        # WHEN the example flies its velocity setpoints and stops offboard THEN it ends cleanly
        assert ex.wait(120.0) == 0, ex.output[-3000:]
        assert "-- Stopping offboard" in ex.output
        cols = ex.truth()
        f = ex.flight()
        off_t = f["time_us"][f["mode"] == "offboard"]
        t = cols["time_us"]
        w = (t >= off_t[0]) & (t <= off_t[-1])
        v = np.stack([cols["vel_n"][w], cols["vel_e"][w], cols["vel_d"][w]], axis=1)
        # AND (truth) each leg's velocity was reached: within 0.3 m/s of its setpoint. How long it is held is
        # reported, not asserted: a leg that turns the heading 180° (south, west) spends most of its 4 s in the yaw
        # turn, and the tail tilt's side force pushes the lateral velocity off by up to 1.5 m/s meanwhile (a known
        # defect of this airframe's control, docs/conformance.md's figure)
        holds = {}
        for name, want in legs.items():
            err = np.linalg.norm(v - np.array(want), axis=1)
            assert err.min() < 0.3, (name, err.min())
            holds[name] = _longest_hold_s(t[w], err, 0.3)
        peak = np.hypot(v[:, 0], v[:, 1]).max()
        shortest = min(holds, key=holds.get)
        record_property("figure", f"every leg reached within 0.3 m/s; held {min(holds.values()):.1f}–"
                                  f"{max(holds.values()):.1f} s of 4 s (shortest: {shortest}); transient peak "
                                  f"{peak:.2f} m/s in the 180° yaw turns (asked 2 m/s)")
    finally:
        ex.stop()


class BenchHolder(threading.Thread):
    """A person with the vehicle in hand, props off, following the "[cal]" messages as QGroundControl shows them:
    a pending side is held still (the one it is on, if pending), and for the magnetometer a detected side is turned
    about the vertical; after each calibration the vehicle is put back level. It moves the simulator's bench over
    its UDP port (simulator/app/bench_link.py) and reads STATUSTEXT on the ground-station link."""

    def __init__(self, gcs_port: int, bench_port: int) -> None:
        super().__init__(daemon=True)
        from tests.sitl.gcs_client import PymavlinkGcs
        self.gcs = PymavlinkGcs(gcs_port)
        self.bench = ("127.0.0.1", bench_port)
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.kind = ""
        self.side = "down"
        self.stop = threading.Event()
        self.seen: list[str] = []

    def send(self, cmd: dict) -> None:
        self.sock.sendto(json.dumps(cmd).encode(), self.bench)

    def on_text(self, t: str) -> None:
        from autopilot.commander.calibration import SIDE_AXIS
        self.seen.append(t)
        if t.startswith("[cal] calibration started: 2 "):
            self.kind = t.rsplit(" ", 1)[1]
        elif t.startswith("[cal] pending:"):
            pending = t.split(":", 1)[1].split()
            if self.side not in pending:
                self.side = pending[0]
            self.send({"side": self.side})
        elif t.endswith("side interrupted: hold it again"):
            self.send({"side": self.side})
        elif t.endswith(" orientation detected") and self.kind == "mag":
            rate = [0.0, 0.0, 0.0]
            rate[SIDE_AXIS[t.split()[1]][0]] = 90.0
            self.send({"spin_deg_s": rate})
        elif t.startswith(("[cal] calibration done", "[cal] calibration failed", "[cal] calibration cancelled")):
            self.side = "down"
            self.send({"side": "down"})

    def run(self) -> None:
        while not self.stop.is_set():
            if self.gcs.vehicle is not None and not self.seen:
                self.gcs.heartbeat()
            n = len(self.gcs.texts)
            self.gcs.recv(0.05)
            for t in self.gcs.texts[n:]:
                self.on_text(t)

    def close(self) -> None:
        self.stop.set()
        self.join(2.0)
        self.gcs.close()
        self.sock.close()


def test_calibration(sitl_factory, grpc_python, record_property):
    # GIVEN a board with sensor errors and a fresh data folder (uncalibrated: arming refused), held by a person
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        bench_port = s.getsockname()[1]
    # (the example has no waits of its own, only MAVSDK's generous timeouts: the SITL runs at twice real time)
    ex = Example(sitl_factory, grpc_python, "calibration", "--sensor-errors", "--bench-port", str(bench_port),
                 speed=2.0)
    holder = BenchHolder(ex.sitl.gcs_port, bench_port)
    holder.start()
    try:
        # WHEN the example calibrates the gyro, the accelerometer, the magnetometer and the level horizon
        # THEN it ends by itself, every calibration finished
        assert ex.wait(240.0) == 0, ex.output[-3000:]
        for what in ("Gyroscope", "Accelerometer", "Magnetometer", "Board level"):
            assert f"-- {what} calibration finished" in ex.output, ex.output[-3000:]
        assert "calibration done: mag" in " ".join(holder.seen) and not any("failed" in t for t in holder.seen)
        # AND the data folder holds the calibration, whose residuals against the injected errors are within
        # docs/calibration.md's bounds; arming is then allowed
        from simulator.sensors.errors import SensorErrors
        err = SensorErrors.draw(np.random.default_rng([2, 0xCA1]))  # the suite's seed (tests/sitl/conftest.py)
        time.sleep(1.0)  # the parameter file is written by a thread
        saved = json.loads((ex.sitl.log_dir.parent / "params.json").read_text())
        acc = max(abs(saved[f"CAL_ACC0_{a}OFF"] - err.accel_offset[i]) for i, a in enumerate("XYZ"))
        hard = max(abs(saved[f"CAL_MAG0_{a}OFF"] - err.mag_hard_iron[i]) for i, a in enumerate("XYZ"))
        assert acc < 0.1 and hard < 0.01, (acc, hard)
        holder.send({"release": True})
        arm = None
        for _ in range(20):
            acks, _ = holder.gcs.command(400, 1, 0, 0, 0, 0, 0, 0)  # MAV_CMD_COMPONENT_ARM_DISARM
            arm = acks[0].result if acks else None
            if arm == 0:
                break
            time.sleep(1.0)
        assert arm == 0, holder.gcs.texts[-5:]
        record_property("figure", f"4 calibrations; accel offsets within {acc:.3f} m/s2, hard iron within "
                                  f"{hard:.4f} G of the injected; armed after")
    finally:
        holder.close()
        ex.stop()
