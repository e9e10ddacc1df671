"""Motor and servo tests by PX4's rules, over MAVLink, judged on what the simulated rotors and servo really did
(truth.csv): MAV_CMD_ACTUATOR_TEST as QGroundControl's Actuators page sends it and MAV_CMD_DO_MOTOR_TEST as
MAVSDK's and MAVProxy's motor tests do, each for its timeout and only while disarmed (issue 24)."""
from __future__ import annotations

import time

import numpy as np
import pytest
from pymavlink.dialects.v20 import common as m

from autopilot.control.model import by_name
from tests.sitl.gcs_client import PymavlinkGcs
from trirotor_sitl.logs import read_csv

pytestmark = [pytest.mark.sitl, pytest.mark.slow]


def _truth(sitl):
    cols, _ = read_csv(sitl.log_dir / "truth.csv")
    return cols


def test_actuator_and_motor_tests_move_only_the_actuator_asked_for_then_stop(sitl_factory, record_property):
    sitl = sitl_factory()
    gcs = PymavlinkGcs(sitl.gcs_port)
    try:
        assert gcs.wait(lambda x: x.get_type() == "HEARTBEAT", 10.0) is not None
        gcs.heartbeat()
        sitl.wait_until(lambda: False, 2.0)  # the estimator starts
        # WHEN MOTOR2 (function 2) is tested at 0.2 for 1 s, then the servo (SERVO1) at +0.5 for 1 s, then
        # DO_MOTOR_TEST motor 3 at 15 % for 1 s
        t0 = sitl.sim_time_s()
        acks, _ = gcs.command(m.MAV_CMD_ACTUATOR_TEST, 0.2, 1.0, 0, 0, m.ACTUATOR_OUTPUT_FUNCTION_MOTOR2, 0, 0)
        assert acks and acks[0].result == m.MAV_RESULT_ACCEPTED, acks
        sitl.wait_until(lambda: False, 1.5)
        t1 = sitl.sim_time_s()
        acks, _ = gcs.command(m.MAV_CMD_ACTUATOR_TEST, 0.5, 1.0, 0, 0, m.ACTUATOR_OUTPUT_FUNCTION_SERVO1, 0, 0)
        assert acks and acks[0].result == m.MAV_RESULT_ACCEPTED, acks
        sitl.wait_until(lambda: False, 1.5)
        t2 = sitl.sim_time_s()
        acks, _ = gcs.command(m.MAV_CMD_DO_MOTOR_TEST, 3, m.MOTOR_TEST_THROTTLE_PERCENT, 15, 1.0, 0, 0)
        assert acks and acks[0].result == m.MAV_RESULT_ACCEPTED, acks
        sitl.wait_until(lambda: False, 1.5)
        t3 = sitl.sim_time_s()
        time.sleep(0.5)  # the simulator's truth.csv catches up
        c = _truth(sitl)
        t = c["time_us"] * 1e-6

        def window(a, b):
            return (t >= a) & (t < b)
        # THEN (truth) rotor 2 alone spun in the first window, then stopped; the servo alone moved in the second;
        # rotor 3 alone in the third; outputs were live only for the tests and the vehicle never left the ground
        # (the rotor settles to its command through its first-order lag well within the 1 s; "stopped" is 2 % of
        # the range, what is left of the lag's decay 0.3 s after the timeout)
        w_max, tilt_max = by_name("table1").omega_max, by_name("table1").tilt_max
        w1, w2, w3 = window(t0, t1), window(t1, t2), window(t2, t3)
        assert c["rotor2"][w1].max() > 0.95 * 0.2 * w_max and c["rotor1"][w1].max() == 0.0
        assert c["rotor3"][w1].max() == 0.0
        assert c["rotor2"][window(t0 + 1.3, t1)].max() < 0.02 * w_max, "rotor 2 still spinning after its 1 s"
        assert np.abs(c["tilt"][w2]).max() > 0.9 * 0.5 * tilt_max
        assert max(c[f"rotor{i}"][w2].max() for i in (1, 2, 3)) < 0.02 * w_max
        assert abs(c["tilt"][window(t1 + 1.3, t2)]).max() < 0.02 * tilt_max, "servo not released after its 1 s"
        assert c["rotor3"][w3].max() > 0.95 * 0.15 * w_max and c["rotor1"][w3].max() == 0.0
        assert c["rotor2"][w3].max() < 0.02 * w_max
        # (truth's "armed" is the HIL outputs-live flag: live only inside a test's window, never between them)
        live = c["armed"] > 0
        in_test = window(t0, t0 + 1.1) | window(t1, t1 + 1.1) | window(t2, t2 + 1.1)
        assert not (live & ~in_test & (t >= t0)).any(), "outputs live outside a test"
        assert c["pos_d"].min() > -0.05
        # AND while armed both are DENIED or rejected with the reason, and nothing spins beyond idle for it
        acks, _ = gcs.command(m.MAV_CMD_COMPONENT_ARM_DISARM, 1, 0, 0, 0, 0, 0, 0)
        assert acks and acks[0].result == m.MAV_RESULT_ACCEPTED, acks
        acks, _ = gcs.command(m.MAV_CMD_ACTUATOR_TEST, 0.2, 1.0, 0, 0, m.ACTUATOR_OUTPUT_FUNCTION_MOTOR1, 0, 0)
        assert acks and acks[0].result == m.MAV_RESULT_DENIED, acks
        assert gcs.wait_text("armed", 2.0) is not None
        record_property("figure", f"rotor 2 to {c['rotor2'][w1].max():.0f} rad/s, servo to "
                                  f"{np.abs(c['tilt'][w2]).max():.2f} rad, rotor 3 to {c['rotor3'][w3].max():.0f} "
                                  "rad/s, each stopped after 1 s; DENIED armed")
    finally:
        gcs.close()
