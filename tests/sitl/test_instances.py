"""Several vehicles at once, as PX4 SITL instances (GIVEN / WHEN / THEN): `trirotor-sitl --count 2` gives two
vehicles with their own ports, system ids and logs, flown at the same time by MAVSDK; a second launcher on a
running instance is refused without touching the first one's logs."""
from __future__ import annotations

import asyncio
import subprocess
import sys

import numpy as np
import pytest

from ground.takeoff_hover_land import fly
from trirotor_sitl.logs import read_csv

pytestmark = [pytest.mark.sitl, pytest.mark.slow]


def test_two_vehicles_flown_by_mavsdk_at_once(sitl_factory):
    # GIVEN two vehicles from one launcher
    run = sitl_factory(count=2, speed=1.0)
    a, b = run.vehicles
    assert (a.sysid, b.sysid) == (1, 2) and a.api_url != b.api_url and a.log_dir != b.log_dir
    # WHEN two MAVSDK scripts fly them at the same time, to 1.0 m and 1.5 m

    async def both():
        return await asyncio.gather(fly(a.api_url, alt=1.0, hover_s=3.0, timeout_s=60.0),
                                    fly(b.api_url, alt=1.5, hover_s=3.0, timeout_s=60.0))
    sa, sb = asyncio.run(both())
    run.stop()
    # THEN both flights succeed, each vehicle's truth log shows its own altitude, and each landed
    assert all(v == "SUCCESS" for v in (*sa.actions.values(), *sb.actions.values())), (sa.actions, sb.actions)
    for v, alt in ((a, 1.0), (b, 1.5)):
        truth, _ = read_csv(v.log_dir / "truth.csv")
        top = float(np.max(-truth["pos_d"]))
        assert abs(top - alt) <= 0.15, (v.instance, top)
        assert -truth["pos_d"][-1] <= 0.1 and truth["armed"][-1] == 0
    # AND their flight logs are their own (one per vehicle, in its data folder)
    assert len(list(a.data_dir.glob("log/*/*.ulg"))) == 1 and len(list(b.data_dir.glob("log/*/*.ulg"))) == 1


def test_a_second_launcher_on_a_running_instance_is_refused(sitl_factory, tmp_path):
    # GIVEN a running vehicle, instance 0 of its logs root
    run = sitl_factory("--auto-takeoff", "1.0")
    assert run.wait_until(lambda: (run.log_dir / "flight.csv").stat().st_size > 20_000, 30.0)
    before = (run.log_dir / "flight.csv").stat().st_size
    # WHEN a second launcher is started on the same data folder (the same --log-dir)
    p = subprocess.run([sys.executable, "-m", "trirotor_sitl.launcher", "--log-dir", str(run.log_dir), "--quiet"],
                       capture_output=True, text=True, timeout=30)
    # THEN it refuses with a clear error and starts nothing, and the running vehicle's log keeps growing
    assert p.returncode == 2 and "already running" in p.stderr, p.stderr
    run.wait_sim(1.0)
    assert (run.log_dir / "flight.csv").stat().st_size > before
    assert run.proc.poll() is None
