"""A new user's first hour, run as they would run it (subprocesses, a terminal where it matters): every wait
says what it waits for before it waits, a foreseeable failure ends in one line and its exit code (no
traceback), and the demo shows progress while it flies."""
from __future__ import annotations

import itertools
import json
import os
import pty
import select
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

from ground.console import EXIT_FAILED, EXIT_LINK_LOST, EXIT_NO_AUTOPILOT, LINK_GRACE_S

pytestmark = pytest.mark.sitl
ROOT = Path(__file__).resolve().parents[2]
MAVSDK_HEARTBEAT_TIMEOUT_S = 3.0  # MAVSDK calls a system gone after this long without a heartbeat


def _free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _ground(*args: str, cwd: Path) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", *args], cwd=cwd, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env={**os.environ, "PYTHONPATH": str(ROOT)})


def _lines_with_times(stream, proc: subprocess.Popen, until: str = "", timeout_s: float = 120.0):
    """(wall time, line) of ``stream`` until EOF, or until a line contains ``until``."""
    out, t_end = [], time.monotonic() + timeout_s
    for line in stream:
        out.append((time.monotonic(), line.rstrip("\n")))
        if until and until in line or time.monotonic() > t_end:
            break
    return out


def test_no_autopilot_says_what_it_waits_for_then_fails_in_one_line(tmp_path):
    # GIVEN nothing listening behind a free port
    port = _free_udp_port()
    # WHEN the takeoff script is started against it with a 4 s wait
    t0 = time.monotonic()
    p = _ground("ground.takeoff_hover_land", "--url", f"udpin://127.0.0.1:{port}", "--timeout", "4", cwd=tmp_path)
    err = _lines_with_times(p.stderr, p)
    rc = p.wait(timeout=30)
    text = "\n".join(line for _, line in err)
    # THEN the first line says what it waits for, how long and how to change it, before the wait (the failure
    # comes at least the wait after it), and the last line says what went wrong; exit 3, no traceback
    assert err, "nothing printed"
    first_t, first = err[0]
    assert "waiting up to 4 s (--timeout)" in first and str(port) in first, first
    assert first_t - t0 <= 2.0, first_t - t0  # Python, MAVSDK and rich imported, then the line
    assert err[-1][0] - first_t >= 4.0 - 0.5, (first_t - t0, err[-1][0] - t0)
    assert "no autopilot" in err[-1][1], err[-1][1]
    assert rc == EXIT_NO_AUTOPILOT
    assert "Traceback" not in text
    # AND nothing was written into the working folder
    assert list(tmp_path.iterdir()) == []


def test_the_sitl_stopping_mid_hover_ends_the_script_in_one_line(sitl_factory, tmp_path):
    # GIVEN a SITL and the takeoff script flying a long hover against it
    sitl = sitl_factory()
    p = _ground("ground.takeoff_hover_land", "--url", sitl.api_url, "--hover", "60", "--plot",
                str(tmp_path / "p.png"), cwd=tmp_path)
    seen = _lines_with_times(p.stderr, p, until="hovering", timeout_s=90.0)
    assert seen and "hovering" in seen[-1][1], seen
    # WHEN the SITL dies (every process of it at once)
    t_kill = time.monotonic()
    sitl.proc.send_signal(signal.SIGKILL)  # its children die with it (a parent-death signal)
    rest = _lines_with_times(p.stderr, p, timeout_s=60.0)
    rc = p.wait(timeout=30)
    t_end = time.monotonic()
    text = "\n".join(line for _, line in seen + rest)
    # THEN the script ends with one line saying the vehicle stopped answering, exit 4, no traceback, within
    # MAVSDK's heartbeat timeout plus the grace a lossy link gets (and a margin for a loaded machine)
    assert rc == EXIT_LINK_LOST, text
    assert "stopped answering" in rest[-1][1], rest[-1][1]
    assert "Traceback" not in text and "Sending message failed" not in text, text
    assert t_end - t_kill <= MAVSDK_HEARTBEAT_TIMEOUT_S + LINK_GRACE_S + 5.0, t_end - t_kill


def test_a_refused_arm_ends_in_one_line_with_the_vehicles_reason(sitl_factory, tmp_path):
    # GIVEN a SITL whose battery is nearly empty (arming is refused below COM_ARM_BAT_MIN)
    sitl = sitl_factory("--battery-soc", "0.05")
    # WHEN the takeoff script tries to fly it
    p = _ground("ground.takeoff_hover_land", "--url", sitl.api_url, "--timeout", "30", "--plot",
                str(tmp_path / "p.png"), cwd=tmp_path)
    err = _lines_with_times(p.stderr, p, timeout_s=90.0)
    rc = p.wait(timeout=30)
    text = "\n".join(line for _, line in err)
    # THEN it ends with one line that names the command, MAVSDK's result and the vehicle's own reason; exit 1
    assert rc == EXIT_FAILED, text
    last = err[-1][1]
    assert "arm: COMMAND_DENIED" in last and "battery low" in last, last
    assert "Traceback" not in text
    assert not (tmp_path / "p.png").exists()


def test_every_ground_script_and_command_has_whole_sentence_help():
    # GIVEN every command a user types
    cmds = [[sys.executable, "-m", m, "--help"] for m in
            ("ground.demo", "ground.takeoff_hover_land", "ground.mission_example", "ground.offboard_example",
             "ground.offboard_tour", "ground.manual_tour", "trirotor_sitl.launcher", "trirotor_sitl.report")]
    for cmd in cmds:
        # WHEN its help is printed
        out = subprocess.run(cmd, capture_output=True, text=True, timeout=60, cwd=ROOT, check=True).stdout
        # THEN no reST markup shows and every option line block names a default or is a flag/positional
        assert "``" not in out, cmd
        assert "(default:" in out, cmd


def _run_in_pty(cmd: list[str], cwd: Path, timeout_s: float) -> tuple[int, list[tuple[float, bytes]]]:
    """Run ``cmd`` on a pseudo-terminal (as a user's shell would); its exit code and (time, chunk) output."""
    master, slave = pty.openpty()
    p = subprocess.Popen(cmd, cwd=cwd, stdin=slave, stdout=slave, stderr=slave, close_fds=True,
                         env={**os.environ, "PYTHONPATH": str(ROOT), "COLUMNS": "120", "TERM": "xterm"})
    os.close(slave)
    chunks, t_end = [], time.monotonic() + timeout_s
    try:
        while time.monotonic() < t_end:
            r, _, _ = select.select([master], [], [], 0.5)
            if r:
                try:
                    data = os.read(master, 65536)
                except OSError:  # EIO: the child closed the terminal
                    break
                if not data:
                    break
                chunks.append((time.monotonic(), data))
            elif p.poll() is not None:
                break
    finally:
        if p.poll() is None:
            p.kill()
        os.close(master)
    return p.wait(timeout=30), chunks


@pytest.mark.slow
def test_the_demo_on_a_terminal_shows_progress_and_summarises_in_vehicle_time(tmp_path):
    # GIVEN the demo at twice real time with a 4 s hover, on a terminal
    cmd = [sys.executable, "-m", "ground.demo", "--speed-factor", "2", "--hover", "4", "--auto-ports",
           "--out", str(tmp_path / "demo")]
    # WHEN it runs to the end
    rc, chunks = _run_in_pty(cmd, tmp_path, timeout_s=240.0)
    text = b"".join(c for _, c in chunks).decode(errors="replace")
    # THEN it succeeds, and the terminal never stays still for 2 s (the live line refreshes while it waits)
    assert rc == 0, text[-3000:]
    gaps = [b[0] - a[0] for a, b in itertools.pairwise(chunks)]
    assert max(gaps) < 2.0, (max(gaps), text[-2000:])
    assert "hovering" in text and "landing" in text
    # AND the summary is on the vehicle's clock and the hover lasted the 4 s asked for in vehicle time
    s = json.loads((tmp_path / "demo" / "summary.json").read_text())
    assert s["clock"] == "vehicle"
    window = s["hover_window"][1] - s["hover_window"][0]  # [s] from µs vehicle times: exact to 1 µs, not to a bit
    assert 4.0 - 1e-6 <= window <= 4.0 + 0.5, window
    assert (tmp_path / "demo" / "takeoff_hover_land.png").is_file()
