"""The CSV flight log (GIVEN / WHEN / THEN): one row per call, every column of the header, read back by the
project's reader; a reopened file is appended to."""
from __future__ import annotations

from autopilot.logger.csvlog import COLUMNS, FlightLog
from trirotor_sitl.inprocess import InProcessSitl
from trirotor_sitl.logs import read_csv


def test_rows_have_every_column_and_a_reopened_log_appends(tmp_path):
    # GIVEN a flying in-process vehicle's snapshot and last actuator command
    sitl = InProcessSitl(seed=1)
    assert sitl.run_until(lambda s: s.vehicle.snapshot().estimate is not None and s.last is not None, 10.0)
    snap, act = sitl.vehicle.snapshot(), sitl.last.actuators
    # WHEN two rows and an event are written, the file closed, reopened and one more row written
    path = tmp_path / "flight.csv"
    log = FlightLog(path)
    log.write(snap, act)
    log.event(123, "hello")
    log.write(snap, act)
    log.close()
    log = FlightLog(path)
    log.write(snap, act)
    log.close()
    # THEN the header is there once, three rows with every column parse back, and the event is kept
    text = path.read_text()
    assert text.count("time_us,") == 1
    rows = [ln for ln in text.splitlines() if ln and not ln.startswith(("#", "time_us"))]
    assert len(rows) == 3 and all(len(r.split(",")) == len(COLUMNS.split(",")) for r in rows)
    data, events = read_csv(path)
    assert len(data["time_us"]) == 3 and events == [(123, "hello")]
    assert data["pos_d"][0] == float(f"{snap.estimate.pos_ned[2]:.6g}")
