"""The simulated radio's I/O shell: the optional live transmitter port (UDP on 127.0.0.1, ArduPilot SITL's RC
input format: 8 or 16 little-endian uint16 pulses [µs] per datagram) and the receiver's RC_CHANNELS frames
(simulator/rc.py is the pure model). Malformed datagrams are counted and dropped, the first one logged."""
from __future__ import annotations

import logging
import socket
import struct
import time
from pathlib import Path

import mavwire
from simulator.hil import RC_CHANNELS, rc_fields
from simulator.rc import TX_TIMEOUT_S, RcRadio, load_script

log = logging.getLogger("simulator")
RC_RATE_HZ = 125.0  # receiver frames per simulated second (SBUS in its fast mode sends every 7-14 ms)


class RadioLink:
    def __init__(self, script_path: str, port: int, rate_hz: float) -> None:
        """script_path: an RC script (simulator/rc.py) or ''; port: the live transmitter's UDP port or 0;
        rate_hz: the HIL_SENSOR rate (receiver frames go out every round(rate / RC_RATE_HZ) steps)."""
        self.radio = RcRadio(load_script(Path(script_path)) if script_path else None)
        self.every = max(1, round(rate_hz / RC_RATE_HZ))
        self.bad_frames = 0
        self._sock: socket.socket | None = None
        self._last_tx = 0.0  # [s, monotonic] arrival of the last good transmitter frame
        if port:
            self._sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            self._sock.bind(("127.0.0.1", port))
            self._sock.setblocking(False)
            log.info("radio: live transmitter frames on udp 127.0.0.1:%d", port)

    def _read_transmitter(self) -> None:
        assert self._sock is not None
        for _ in range(32):
            try:
                data = self._sock.recv(256)
            except BlockingIOError:
                return
            try:
                if len(data) not in (16, 32):
                    raise ValueError(f"{len(data)} bytes: 8 or 16 uint16 pulses are 16 or 32 bytes")
                self.radio.set_channels(list(struct.unpack(f"<{len(data) // 2}H", data)))
                self._last_tx = time.monotonic()
            except ValueError as e:
                self.bad_frames += 1
                if self.bad_frames == 1:
                    log.warning("radio: transmitter frame dropped (%s); further ones are counted", e)

    def frame(self, t_us: int, writer: mavwire.Writer) -> bytes | None:
        """The receiver's RC_CHANNELS frame for this step (None: nothing, the link is lost)."""
        alive = True
        if self._sock is not None:
            self._read_transmitter()
            alive = time.monotonic() - self._last_tx <= TX_TIMEOUT_S
        pulses = self.radio.frame(t_us, alive)
        return None if pulses is None else writer.pack(RC_CHANNELS, *rc_fields(pulses, t_us))

    def close(self) -> None:
        if self._sock is not None:
            self._sock.close()
