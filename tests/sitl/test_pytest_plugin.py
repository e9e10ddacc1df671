"""The pytest plugin as a user meets it (GIVEN / WHEN / THEN): a separate test suite (examples/pytest_suite) that
only installs the package, run with pytest-xdist on two workers, each test starting its own SITL on free ports."""
from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = [pytest.mark.sitl, pytest.mark.slow]

SUITE = Path(__file__).resolve().parents[2] / "examples" / "pytest_suite"


def test_a_user_suite_runs_in_parallel_under_xdist(tmp_path):
    # GIVEN the sample suite (two MAVSDK flights); WHEN it runs with `pytest -n 2` at 2x, outside this repo's
    # conftest files (its own rootdir)
    p = subprocess.run([sys.executable, "-m", "pytest", "-n", "2", "-q", "-p", "no:cacheprovider", "--sitl-speed", "2",
                        "--basetemp", str(tmp_path / "t"), "--rootdir", str(SUITE), str(SUITE)],
                       capture_output=True, text=True, timeout=600, cwd=tmp_path)
    # THEN both tests pass, and they ran in two different worker processes at the same time
    assert p.returncode == 0, p.stdout[-3000:] + p.stderr[-2000:]
    assert "2 passed" in p.stdout, p.stdout[-2000:]
    files = {f.resolve() for f in (tmp_path / "t").glob("*/*/run0/worker.json")}  # pytest's "current" links
    workers = [json.loads(f.read_text()) for f in files]
    assert len(workers) == 2 and workers[0]["pid"] != workers[1]["pid"], workers
    (a0, a1), (b0, b1) = workers[0]["wall"], workers[1]["wall"]
    assert max(a0, b0) < min(a1, b1), workers  # the two flights overlapped in time
    # AND no SITL process was left behind (the plugin's end-of-session check would have failed the run)
    assert "left running" not in p.stdout
