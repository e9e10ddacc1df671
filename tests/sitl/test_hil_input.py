"""The autopilot's HIL input over a real UDP socket: garbage costs at most its own datagram, invalid or foreign
messages are dropped and counted, a repeated timestamp is answered from the cache (GIVEN / WHEN / THEN)."""
from __future__ import annotations

import math
import random
import socket

import pytest
from pymavlink.dialects.v20 import common as mavlink2

from autopilot.app.process import Autopilot

from autopilot.app.cli import build_parser

pytestmark = pytest.mark.sitl


def _sensor(t_us: int, zacc: float = -9.8, sys_id: int = 1, comp: int = 200) -> bytes:
    m = mavlink2.MAVLink_hil_sensor_message(t_us, 0.0, 0.0, zacc, 0.0, 0.0, 0.0, 0.2, 0.0, 0.4, 955.0, 0.0, 480.0, 15.0,
                                            0b1101111111111, 0)
    return m.pack(mavlink2.MAVLink(None, srcSystem=sys_id, srcComponent=comp))


@pytest.fixture
def autopilot():
    ap = Autopilot(build_parser().parse_args(["--sim", "udpin:127.0.0.1:0", "--gcs", "none"]))  # a free port
    port = ap.sim.local_address[1]
    sim = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sim.bind(("127.0.0.1", 0))
    sim.settimeout(1.0)
    yield ap, sim, ("127.0.0.1", port)
    ap.close()
    sim.close()


def _replies(sock: socket.socket) -> list:
    out = []
    sock.settimeout(0.2)
    try:
        while True:
            data = sock.recv(65535)
            p = mavlink2.MAVLink(None)
            out += p.parse_buffer(data) or []
    except socket.timeout:
        pass
    return out


def test_garbage_datagrams_cost_only_themselves(autopilot):
    ap, sim, addr = autopilot
    # GIVEN a simulator that interleaves junk datagrams (a lone start byte, a header claiming 255 bytes, random bytes)
    junk = [b"\xfd", b"\xfd\xff\x00\x00\x00\x01\xc8\x6b\x00\x00", bytes(random.getrandbits(8) for _ in range(60))]
    for k in range(10):
        sim.sendto(junk[k % 3], addr)
        sim.sendto(_sensor(4000 * (k + 1)), addr)
    # WHEN the autopilot reads them (its loop runs one control step per pass)
    for _ in range(25):
        ap.poll(0.02)
    # THEN every valid HIL_SENSOR was answered with HIL_ACTUATOR_CONTROLS for its own timestamp
    acts = [m for m in _replies(sim) if m.get_type() == "HIL_ACTUATOR_CONTROLS"]
    assert sorted(m.time_usec for m in acts) == [4000 * (k + 1) for k in range(10)]
    # (a truncated frame is silently discarded with its datagram; random bytes are counted as BAD_DATA)
    assert ap.counts["bad_data"] >= 1


def test_invalid_foreign_and_repeated_inputs(autopilot):
    ap, sim, addr = autopilot
    # GIVEN a locked simulator link
    sim.sendto(_sensor(4000), addr)
    ap.poll(0.1)
    # WHEN it sends a NaN sample, an out-of-range one, one going back in time, and a repeat of the last
    sim.sendto(_sensor(8000, zacc=math.nan), addr)
    sim.sendto(_sensor(12000, zacc=500.0), addr)
    sim.sendto(_sensor(2000), addr)
    sim.sendto(_sensor(4000), addr)
    # AND another system sends sensor data from another socket
    other = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    other.sendto(_sensor(16000, sys_id=7), addr)
    other.close()
    for _ in range(5):
        ap.poll(0.05)
    # THEN each is dropped and counted by kind, and the repeat is answered from the cache without a new step
    d = ap.decoder.drops
    assert d["imu_not_finite"] == 1 and d["imu_out_of_range"] == 1 and d["time_backwards"] == 1
    assert ap.counts["duplicate_sensor"] == 1 and ap.counts["unexpected_source"] == 1
    acts = [m for m in _replies(sim) if m.get_type() == "HIL_ACTUATOR_CONTROLS"]
    assert [m.time_usec for m in acts] == [4000, 4000]
    assert ap.vehicle.time_us == 4000
