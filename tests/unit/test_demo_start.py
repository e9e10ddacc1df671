"""The demo flies only the SITL it started: it waits for its launcher's ports file, and gives up when the
launcher exits first (e.g. another SITL holds the default ports), instead of flying whatever answers on 14540."""
from __future__ import annotations

import json
import subprocess
import sys

from ground.demo import _wait_until_up


def test_a_launcher_that_exits_first_means_nothing_is_flown(tmp_path):
    # GIVEN a "launcher" that exits at once without writing its ports file
    p = subprocess.Popen([sys.executable, "-c", "raise SystemExit(2)"])
    # WHEN the demo waits for it THEN it gets no URL (well before its timeout)
    assert _wait_until_up(p, tmp_path / "ports.json", timeout_s=30.0) is None
    assert p.returncode == 2


def test_the_url_comes_from_the_ports_file(tmp_path):
    # GIVEN a launcher that writes its ports file and keeps running
    ports = tmp_path / "ports.json"
    p = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(30)"])
    try:
        ports.write_text(json.dumps({"vehicles": [{"api_url": "udpin://127.0.0.1:14541"}]}))
        # THEN the demo connects where the launcher says its vehicle listens
        assert _wait_until_up(p, ports, timeout_s=10.0) == "udpin://127.0.0.1:14541"
    finally:
        p.kill()
        p.wait()
