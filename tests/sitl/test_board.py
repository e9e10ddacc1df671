"""The PilotPi board's drivers in a SITL flight (docs/hardware.md §3): a sensor failed in the simulator reaches the
autopilot as the chip presents it (no answer on the bus), is counted by its driver, refuses arming by name, and the
driver takes the chip back when it answers again."""
from __future__ import annotations

import json
import time

import pytest
from pymavlink.dialects.v20 import common as m

from tests.sitl.gcs_client import PymavlinkGcs

pytestmark = [pytest.mark.sitl, pytest.mark.slow]


def _listen_until(run, gcs: PymavlinkGcs, sim_s: float) -> None:
    """Read everything the vehicle sends (a ground station keeps up) and say hello once a second, until sim_s."""
    beat = 0.0
    while run.sim_time_s() < sim_s:
        gcs.recv(0.1)
        if gcs.vehicle is not None and time.monotonic() - beat >= 1.0:
            gcs.heartbeat()
            beat = time.monotonic()
        assert run.proc.poll() is None, run.output_tail()


def _arm_refusal(gcs: PymavlinkGcs) -> tuple[list, str | None]:
    gcs.texts.clear()
    acks, _ = gcs.command(m.MAV_CMD_COMPONENT_ARM_DISARM, 1, 0, timeout_s=2.0)
    return acks, gcs.wait_text("Arming denied", timeout_s=2.0)


def test_a_barometer_that_stops_answering_refuses_arming_by_name_and_comes_back(sitl_factory):
    # GIVEN the board's drivers against the chip models, the barometer failed ("off") from 12 s to 20 s of sim time
    run = sitl_factory("--board", "pilotpi", "--fault", "baro:off@12", "--fault", "baro:ok@20", speed=2.0)
    gcs = PymavlinkGcs(run.gcs_port)
    try:
        _listen_until(run, gcs, 15.0)
        # WHEN the ground station asks to arm while the chip is silent, and again once it answers
        during = _arm_refusal(gcs)
        _listen_until(run, gcs, 26.0)
        after = _arm_refusal(gcs)
    finally:
        run.stop()
        gcs.close()
    stats = json.loads((run.log_dir / "autopilot_stats.json").read_text())
    # THEN arming was refused naming the chip and the bus's answer; once it answers again the driver re-initialised
    # it and the refusal no longer names it
    acks, text = during
    assert acks and acks[0].result == m.MAV_RESULT_TEMPORARILY_REJECTED
    assert text is not None and "baro ms5611: no answer" in text, text
    assert after[1] is None or "ms5611" not in after[1], after
    errors = stats["board"]["errors"]["baro"]
    assert errors.get("bus", 0) > 10 and errors.get("reinit", 0) >= 1, errors


def test_a_failure_injected_over_mavlink_reaches_the_chip_through_the_bus(sitl_factory):
    # GIVEN the board's drivers and failure injection enabled (PX4's SYS_FAILURE_EN)
    run = sitl_factory("--board", "pilotpi", "--param", "SYS_FAILURE_EN=1", speed=2.0)
    gcs = PymavlinkGcs(run.gcs_port)
    try:
        _listen_until(run, gcs, 10.0)
        # WHEN a ground station injects "magnetometer off" (MAV_CMD_INJECT_FAILURE, forwarded over the simulated
        # bus to the simulator) and then asks to arm
        acks, _ = gcs.command(m.MAV_CMD_INJECT_FAILURE, m.FAILURE_UNIT_SENSOR_MAG, m.FAILURE_TYPE_OFF, 0,
                              timeout_s=3.0)
        said = gcs.wait_text("failure injected", timeout_s=3.0)
        _listen_until(run, gcs, 13.0)
        refusal = _arm_refusal(gcs)
    finally:
        run.stop()
        gcs.close()
    # THEN the injection was accepted and said, and the magnetometer's driver now finds no chip on the bus
    assert [a.result for a in acks][-1:] == [m.MAV_RESULT_ACCEPTED], [a.result for a in acks]
    assert said is not None and "unit 2 type 1" in said, said
    assert refusal[1] is not None and "mag ist8310: no answer" in refusal[1], refusal


def test_on_the_linux_buses_a_board_without_its_chips_names_each_and_keeps_its_loop(tmp_path):
    # GIVEN the autopilot on the board itself (--sim none: spidev, i2c-dev, ttys), on a machine without the
    # PilotPi's chips, with a ground station
    import signal
    import subprocess
    import sys

    import autopilot.boards
    from pathlib import Path
    from trirotor_sitl.launcher import free_udp_port

    board = Path(autopilot.boards.__file__).parent / "pilotpi.json"
    port = free_udp_port()
    gcs = PymavlinkGcs(port)
    ap = subprocess.Popen([sys.executable, "-m", "autopilot", "--board", str(board), "--sim", "none",
                           "--gcs", f"udpout:127.0.0.1:{port}", "--log-dir", str(tmp_path),
                           "--stats-file", str(tmp_path / "stats.json")],
                          stdout=subprocess.DEVNULL, stderr=(tmp_path / "ap.log").open("w"))
    try:
        end = time.monotonic() + 20.0
        while gcs.vehicle is None and time.monotonic() < end:
            gcs.recv(0.1)
        t_start = time.monotonic()
        while time.monotonic() - t_start < 4.0:  # 4 s of its loop
            gcs.recv(0.1)
            gcs.heartbeat()
        # WHEN it is asked to arm
        acks, text = _arm_refusal(gcs)
        alive = ap.poll() is None
    finally:
        ap.send_signal(signal.SIGTERM)
        ap.wait(timeout=20)
        gcs.close()
    stats = json.loads((tmp_path / "stats.json").read_text())
    # THEN it never crashed, refused arming naming every missing chip and the output guard's, and its loop ran on
    # the clock at the board file's 250 Hz meanwhile
    assert alive and ap.returncode == 0
    assert acks and acks[0].result == m.MAV_RESULT_TEMPORARILY_REJECTED
    for chip in ("imu icm42688p", "baro ms5611", "mag ist8310", "battery ads1115", "pwm pca9685 (output guard)"):
        assert text is not None and chip in text, (chip, text)
    assert "cannot open /dev/spidev0.0" in text
    assert stats["timing_count"] >= 0.9 * 250 * 4.0, stats["timing_count"]
    assert stats["counts"].get("skipped_cycles", 0) <= 0.01 * stats["timing_count"], stats["counts"]
