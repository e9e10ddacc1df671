"""trirotor-report's pure parts: where it finds the truth log, how it reads modes and angles (GIVEN / WHEN / THEN)."""
from __future__ import annotations

import math
import os

import numpy as np
import pytest

from trirotor_sitl.report import NAV_STATE_NAMES, _mode_spans, euler_deg, find_truth


def _touch(p, mtime: float | None = None):
    p.parent.mkdir(parents=True, exist_ok=True)
    p.write_bytes(b"")
    if mtime is not None:
        os.utime(p, (mtime, mtime))
    return p


def test_truth_next_to_the_log_folder_or_above_it_wins(tmp_path):
    # GIVEN the launcher's --log-dir layout: run/log/truth.ulg and run/log/<date>/<time>.ulg
    flight = _touch(tmp_path / "run" / "log" / "2026-12-15" / "05_04_17.ulg")
    truth = _touch(tmp_path / "run" / "log" / "truth.ulg")
    # WHEN the truth is searched for; THEN the nearest parent's truth.ulg is found
    assert find_truth(flight) == truth.resolve()


def test_truth_in_a_sibling_run_folder_closest_in_time_is_found(tmp_path):
    # GIVEN the default layout: logs/log/<date>/x.ulg and run folders logs/<run>/truth.ulg of two runs
    flight = _touch(tmp_path / "logs" / "log" / "2026-12-15" / "x.ulg", 1_000_000.0)
    _touch(tmp_path / "logs" / "run-a" / "truth.ulg", 900_000.0)
    near = _touch(tmp_path / "logs" / "run-b" / "truth.ulg", 1_000_010.0)
    # WHEN searched; THEN the one modified closest to the flight log is chosen
    assert find_truth(flight) == near.resolve()


def test_the_run_folder_the_log_names_wins_over_a_moved_latest_link(tmp_path):
    # GIVEN the default layout with two runs: the flight's own (an earlier one) and a later one that "latest"
    # points at and whose truth was written closer in time to the flight log
    flight = _touch(tmp_path / "logs" / "log" / "2026-12-23" / "15_16_08.ulg", 1_000_000.0)
    own = _touch(tmp_path / "logs" / "2026-12-23" / "15_16_07_i0" / "truth.ulg", 900_000.0)
    later = _touch(tmp_path / "logs" / "2026-12-23" / "15_20_00_i0" / "truth.ulg", 1_000_001.0)
    (tmp_path / "logs" / "latest").symlink_to(later.parent)
    # WHEN searched without and with the run folder the log's run_dir entry names
    # THEN without it the search lands on the later run; with it, on the flight's own truth
    assert find_truth(flight).resolve() == later.resolve()
    assert find_truth(flight, str(own.parent)) == own
    # AND a run folder that has no truth (deleted, moved) falls back to the search
    assert find_truth(flight, str(tmp_path / "gone")) == find_truth(flight)


def test_no_truth_anywhere_is_none(tmp_path):
    # GIVEN a log deep enough that the search (its folder, 3 parents, their sub-folders) stays inside tmp_path
    assert find_truth(_touch(tmp_path / "a" / "b" / "c" / "d" / "x.ulg")) is None


def test_mode_spans_split_on_nav_state_and_arming():
    # GIVEN vehicle_status samples: disarmed HOLD, armed TAKEOFF, armed HOLD, armed LAND, disarmed
    status = {"t": np.array([0.0, 1.0, 3.0, 6.0, 9.0]), "nav_state": np.array([4, 17, 4, 18, 18]),
              "arming_state": np.array([1, 2, 2, 2, 1])}
    spans = _mode_spans(status, 10.0)
    # THEN each change starts a span, and a disarmed span is "Disarmed" whatever its nav_state
    assert [s.name for s in spans] == ["Disarmed", "Takeoff", "Hold", "Land", "Disarmed"]
    assert [(s.start, s.end) for s in spans] == [(0.0, 1.0), (1.0, 3.0), (3.0, 6.0), (6.0, 9.0), (9.0, 10.0)]
    assert NAV_STATE_NAMES[14] == "Offboard"


@pytest.mark.parametrize("roll,pitch,yaw", [(10.0, -20.0, 30.0), (-45.0, 5.0, 170.0), (0.0, 0.0, -90.0)])
def test_euler_angles_from_hamilton_quaternions(roll, pitch, yaw):
    # GIVEN a ZYX rotation built from its angles as a Hamilton quaternion [w, x, y, z]
    r, p, y = (math.radians(a) / 2 for a in (roll, pitch, yaw))
    q = np.array([[math.cos(r) * math.cos(p) * math.cos(y) + math.sin(r) * math.sin(p) * math.sin(y)],
                  [math.sin(r) * math.cos(p) * math.cos(y) - math.cos(r) * math.sin(p) * math.sin(y)],
                  [math.cos(r) * math.sin(p) * math.cos(y) + math.sin(r) * math.cos(p) * math.sin(y)],
                  [math.cos(r) * math.cos(p) * math.sin(y) - math.sin(r) * math.sin(p) * math.cos(y)]])
    # THEN the report reads the same angles back [deg]
    assert euler_deg(q)[:, 0] == pytest.approx([roll, pitch, yaw], abs=1e-9)


def test_a_short_spike_does_not_flatten_the_rate_axis():
    # GIVEN a 10 deg/s rate trace over 2,000 samples with one 1,850 deg/s sample (a touchdown step)
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    from trirotor_sitl.report_plots import _robust_ylim
    y = 10.0 * np.sin(np.linspace(0.0, 20.0, 2000))
    y[1500] = 1850.0
    fig, ax = plt.subplots()
    ax.plot(y)
    # WHEN the axis is scaled robustly
    outside = _robust_ylim(ax, [y])
    lo, hi = ax.get_ylim()
    plt.close(fig)
    # THEN the spike is the one sample off the axes, and the trace fills them (within the 25 % margin)
    assert outside == 1
    assert -15.0 <= lo <= -10.0 and 10.0 <= hi <= 15.0, (lo, hi)
