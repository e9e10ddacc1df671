"""The simulator process's handling of what arrives on its link (GIVEN / WHEN / THEN), on a real 127.0.0.1 socket."""
from __future__ import annotations

import math
import socket

from pymavlink.dialects.v20 import common as M

from simulator.app.simulation import Simulation

from simulator.app.cli import build_parser


def _sim_and_peer() -> tuple[Simulation, socket.socket]:
    peer = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    peer.bind(("127.0.0.1", 0))
    peer.settimeout(1.0)
    return Simulation(build_parser().parse_args(["--connect", f"udpout:127.0.0.1:{peer.getsockname()[1]}"])), peer


def test_inject_failure_with_non_finite_parameters_is_refused_not_a_crash():
    # GIVEN the simulator and an autopilot-side socket
    sim, peer = _sim_and_peer()
    try:
        mav = M.MAVLink(None, srcSystem=1, srcComponent=1)
        for p1, p2 in ((math.nan, 1.0), (math.inf, 1.0), (101.0, -math.inf), (1e30, 1.0)):
            frame = M.MAVLink_command_long_message(1, 200, M.MAV_CMD_INJECT_FAILURE, 0, p1, p2, 0, 0, 0, 0, 0).pack(mav)
            # WHEN a MAV_CMD_INJECT_FAILURE with NaN / inf / absurd unit numbers arrives
            assert sim._handle(frame, 0) is False
            # THEN it is answered DENIED and no fault is applied
            ack = M.MAVLink(None).parse_buffer(peer.recv(512))[0]
            assert ack.get_type() == "COMMAND_ACK" and ack.result == M.MAV_RESULT_DENIED
        assert sim.core.faults == type(sim.core.faults)()
    finally:
        sim.link.close()
        peer.close()


def test_a_valid_injection_is_accepted_and_applied():
    sim, peer = _sim_and_peer()
    try:
        mav = M.MAVLink(None, srcSystem=1, srcComponent=1)
        frame = M.MAVLink_command_long_message(1, 200, M.MAV_CMD_INJECT_FAILURE, 0, 101, 1, 2, 0, 0, 0, 0).pack(mav)
        sim._handle(frame, 0)  # motor (101) off (1), instance 2
        ack = M.MAVLink(None).parse_buffer(peer.recv(512))[0]
        assert ack.result == M.MAV_RESULT_ACCEPTED and sim.core.faults.motors_off
    finally:
        sim.link.close()
        peer.close()
