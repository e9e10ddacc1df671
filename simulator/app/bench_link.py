"""Bench mode's I/O shell: the vehicle in a person's hands (simulator/bench.py), told what to do over a UDP port
of 127.0.0.1, one JSON object per datagram:

* ``{"side": "left", "yaw_deg": 0}``: turn to one of the six calibration sides (down, up, left, right, front,
  back) at a hand's pace and hold it still;
* ``{"attitude_deg": [roll, pitch, yaw]}``: turn to that attitude and hold it;
* ``{"spin_deg_s": [x, y, z]}``: spin about the body axes (FRD) at that rate, until told otherwise;
* ``{"release": true}``: put the vehicle down level on the ground at its heading; the physics takes over again;
* ``{"battery": false}`` / ``{"battery": true}``: unplug or plug in the battery (no power, no readings: the
  ESC calibration's procedure).

A datagram that is not one of these is counted, logged once, and changes nothing."""
from __future__ import annotations

import json
import logging
import math
import socket

from simulator.core import SimCore

log = logging.getLogger("simulator")


def apply_command(core: SimCore, cmd: object) -> str:
    """One bench command (above) applied to the core; what it did, or ValueError with the reason."""
    if not isinstance(cmd, dict) or len(cmd) == 0:
        raise ValueError("a bench command is a JSON object")
    if "battery" in cmd and isinstance(cmd["battery"], bool):
        core.battery_connected = cmd["battery"]
        return "battery " + ("connected" if core.battery_connected else "disconnected")
    b = core.bench if core.bench is not None else core.start_bench()
    if "side" in cmd:
        b.hold_side(str(cmd["side"]), math.radians(float(cmd.get("yaw_deg", 0.0))))
        return f"holding the {cmd['side']} side"
    if "attitude_deg" in cmd:
        r, p, y = (math.radians(float(a)) for a in cmd["attitude_deg"])
        b.hold(r, p, y)
        return "holding an attitude"
    if "spin_deg_s" in cmd:
        w = [math.radians(float(a)) for a in cmd["spin_deg_s"]]
        if len(w) != 3 or any(not math.isfinite(x) or abs(x) > math.radians(720.0) for x in w):
            raise ValueError("spin_deg_s: three finite rates of at most 720 deg/s")
        b.spin((w[0], w[1], w[2]))
        return "spinning"
    if cmd.get("release") is True:
        core.release_bench()
        return "released"
    raise ValueError(f"unknown bench command {cmd!r} (side, attitude_deg, spin_deg_s, release)")


class BenchLink:
    def __init__(self, core: SimCore, port: int) -> None:
        self.core = core
        self.bad = 0
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", port))
        self.sock.setblocking(False)
        core.start_bench()
        log.info("bench mode: the vehicle is held by hand; commands on udp 127.0.0.1:%d", port)

    def poll(self) -> None:
        for _ in range(16):
            try:
                data = self.sock.recv(1024)
            except BlockingIOError:
                return
            try:
                what = apply_command(self.core, json.loads(data.decode()))
                log.info("bench: %s", what)
            except (ValueError, TypeError, UnicodeDecodeError) as e:  # JSONDecodeError is a ValueError
                self.bad += 1
                if self.bad == 1:
                    log.warning("bench: command refused (%s); further ones are counted", e)

    def close(self) -> None:
        self.sock.close()
