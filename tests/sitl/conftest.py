"""Fixtures that start the real SITL (both processes through the launcher) on free ports of 127.0.0.1."""
from __future__ import annotations

import random
import signal
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import pytest


@dataclass
class Sitl:
    proc: subprocess.Popen
    log_dir: Path
    hil_port: int
    gcs_port: int
    api_port: int
    started: float  # time.monotonic() at launch

    @property
    def api_url(self) -> str:
        return f"udpin://127.0.0.1:{self.api_port}"

    def stop(self) -> int:
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
        return self.proc.wait(timeout=20)


def start_sitl(tmp_path: Path, *extra: str, speed: float = 1.0) -> Sitl:
    base = random.randrange(20000, 60000, 10)
    hil, gcs, api = base, base + 1, base + 2
    log_dir = tmp_path / "log"
    tmp_path.mkdir(parents=True, exist_ok=True)
    cmd = [sys.executable, "-m", "trirotor_sitl.launcher",
           "--speed-factor", str(speed), "--log-dir", str(log_dir),
           "--port", str(hil), "--gcs-port", str(gcs), "--api-port", str(api), "--seed", "2", "--quiet", *extra]
    proc = subprocess.Popen(cmd)
    return Sitl(proc, log_dir, hil, gcs, api, time.monotonic())


@pytest.fixture
def sitl_factory(tmp_path):
    started: list[Sitl] = []

    def make(*extra: str, speed: float = 1.0) -> Sitl:
        s = start_sitl(tmp_path / f"run{len(started)}", *extra, speed=speed)
        started.append(s)
        return s

    yield make
    for s in started:
        s.stop()
