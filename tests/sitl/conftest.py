"""The project's SITL tests start the real processes through the plugin users get (trirotor_sitl/pytest_plugin.py):
free ports, a folder per run, simulated time, logs attached to a failing test, no process left behind."""
from __future__ import annotations

from pathlib import Path

import pytest

from trirotor_sitl.pytest_plugin import SitlRun, launch

SEED = 2  # the seed these tests were written against (noise, gusts)


def start_sitl(tmp_path: Path, *extra: str, speed: float = 1.0) -> SitlRun:
    """A SITL in ``tmp_path`` outside a fixture (a test that restarts one on the same folder); stop it yourself."""
    return launch(tmp_path, *extra, speed=speed, seed=SEED)


@pytest.fixture
def sitl_factory(trirotor_sitl):
    """``sitl_factory(*launcher_args, speed=1.0)``: the plugin's factory with this suite's seed."""
    def make(*extra: str, speed: float = 1.0, count: int = 1) -> SitlRun:
        return trirotor_sitl(*extra, speed=speed, seed=SEED, count=count)
    return make
