"""The RC radio in the two-process SITL (issue 24), as a person with a transmitter uses it: a transmitter sending
ArduPilot SITL's RC frames to the simulator's radio port at 50 Hz (wall clock), the receiver's RC_CHANNELS
reaching the autopilot and, from it, the ground station; arm by switch, climb on the throttle, the kill switch
mid-hover judged on the simulator's truth, and a garbage datagram on the radio port counted and dropped."""
from __future__ import annotations

import json
import socket
import struct
import threading
import time

import pytest

from autopilot.control.model import by_name
from tests.sitl.gcs_client import PymavlinkGcs
from trirotor_sitl.logs import read_csv

pytestmark = [pytest.mark.sitl, pytest.mark.slow]

KILL_CH, ARM_CH = 5, 6
PARAMS = {"RC_MAP_ROLL": 1, "RC_MAP_PITCH": 2, "RC_MAP_THROTTLE": 3, "RC_MAP_YAW": 4, "RC_MAP_KILL_SW": KILL_CH,
          "RC_MAP_ARM_SW": ARM_CH, "RC_MAP_FLTMODE": 7, "COM_FLTMODE1": 2, "RC3_TRIM": 1000, "COM_RC_IN_MODE": 0}


class Transmitter:
    """A person's radio: 16 pulses [µs] sent at 50 Hz until stopped."""

    def __init__(self, port: int) -> None:
        self.pulses = [1500, 1500, 1000, 1500] + [1000] * 12
        self.port = port
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def _run(self) -> None:
        while not self._stop.is_set():
            self.sock.sendto(struct.pack("<16H", *self.pulses), ("127.0.0.1", self.port))
            time.sleep(0.02)

    def stop(self) -> None:
        self._stop.set()
        self._thread.join(1.0)
        self.sock.close()


def free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_arm_by_switch_climb_on_the_throttle_and_kill_mid_hover(sitl_factory, record_property):
    port = free_udp_port()
    sitl = sitl_factory("--rc-port", str(port), *(a for k, v in PARAMS.items() for a in ("--param", f"{k}={v}")))
    tx = Transmitter(port)
    gcs = PymavlinkGcs(sitl.gcs_port)
    try:
        assert gcs.wait(lambda x: x.get_type() == "HEARTBEAT", 10.0) is not None
        gcs.heartbeat()
        # GIVEN the receiver's channels on the ground station's link, as the transmitter sends them
        rc = gcs.wait(lambda x: x.get_type() == "RC_CHANNELS", 5.0)
        assert rc is not None and rc.chancount == 16 and (rc.chan1_raw, rc.chan3_raw) == (1500, 1000), rc
        # WHEN the pilot flips the arm switch (and, refused while the vehicle is not ready, off and on again)
        armed = None
        for _ in range(15):
            tx.pulses[ARM_CH - 1] = 2000
            armed = gcs.wait(lambda x: x.get_type() == "HEARTBEAT" and x.base_mode & 128, 1.5)
            if armed is not None:
                break
            tx.pulses[ARM_CH - 1] = 1000
            time.sleep(0.5)
        # THEN it arms, in Position mode (the mode switch's slot 1), and it climbs on the throttle stick
        assert armed is not None, gcs.texts[-5:]
        assert armed.custom_mode == 3 << 16, hex(armed.custom_mode)  # PX4's main mode 3: POSCTL
        tx.pulses[2] = 1800
        up = gcs.wait(lambda x: x.get_type() == "GLOBAL_POSITION_INT" and x.relative_alt > 3000, 15.0)
        assert up is not None
        tx.pulses[2] = 1500
        sitl.wait_sim(2.0)
        # WHEN the kill switch is flipped mid-hover
        t_kill = sitl.sim_time_s()
        tx.pulses[KILL_CH - 1] = 2000
        assert gcs.wait_text("Kill-switch engaged", 3.0) is not None
        # THEN (the garbage below aside) it disarms COM_KILL_DISARM = 5 s later
        tx.sock.sendto(b"\x01\x02\x03", ("127.0.0.1", port))  # a malformed transmitter datagram
        assert sitl.wait_until(lambda: False, 1.0) is False
        disarmed = gcs.wait(lambda x: x.get_type() == "HEARTBEAT" and not x.base_mode & 128, 10.0)
        assert disarmed is not None
        t_disarmed = sitl.sim_time_s()
        time.sleep(0.5)  # truth.csv catches up
        cols, _ = read_csv(sitl.log_dir / "truth.csv")
        t = cols["time_us"] * 1e-6
        w_max = by_name("table1").omega_max
        before = (t > t_kill - 1.0) & (t < t_kill)
        assert cols["rotor1"][before].min() > 0.3 * w_max  # hovering on its rotors before
        # AND (truth) the rotors spin down from the switch on: below 5 % of full speed 0.5 s after it, and the
        # vehicle comes down
        after = t > t_kill + 0.5
        spin = max(cols[f"rotor{i}"][after].max() for i in (1, 2, 3))
        assert spin < 0.05 * w_max, spin
        assert cols["pos_d"][t > t_disarmed - 0.5].max() > -0.1  # on the ground
        assert t_disarmed - t_kill < 5.0 + 1.0
    finally:
        tx.stop()
        gcs.close()
        sitl.stop()
    # AND the malformed datagram was counted and dropped, the good frames all went through
    stats = json.loads((sitl.log_dir / "sim_stats.json").read_text())
    assert stats["rc_bad_transmitter_frames"] == 1 and stats["rc_frames"] > 1000, stats
    record_property("figure", f"armed by switch, {spin / w_max:.3f} of full rotor speed 0.5 s after the kill "
                              f"switch, disarmed {t_disarmed - t_kill:.1f} s after it")
