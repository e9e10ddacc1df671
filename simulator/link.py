"""The simulator's transport toward the autopilot: one connection string, UDP or a serial line (I/O shell).

``udpout:HOST:PORT`` (default ``udpout:127.0.0.1:14560``: the autopilot listens there, PX4's ``-u`` pattern),
``udpin:HOST:PORT`` (listen, answer the last sender), ``serial:/dev/X[:BAUD]`` (HITL-style serial line or pty).
"""
from __future__ import annotations

import os
import socket
import struct
import termios
import time
import tty


SO_TIMESTAMPNS = 35  # Linux asm-generic/socket.h: a CLOCK_REALTIME receive timestamp on each datagram
_TIMESPEC = struct.Struct("qq")


class SimLink:
    """Non-blocking send/receive of raw MAVLink bytes. ``recv()`` → list of byte chunks (datagrams or reads).

    With ``rx_timestamps`` (UDP only) the kernel dates every datagram on arrival, and ``last_rx_ns`` is that
    time [ns, CLOCK_REALTIME, as ``time.time_ns()``] for the last chunk returned: when the simulator itself runs
    late, this still says when the autopilot's answer came. Without it (or on a serial line) it is the time of
    the read.
    """

    def __init__(self, url: str, rx_timestamps: bool = False) -> None:
        self.url = url
        self.is_stream = False
        self.last_rx_ns = 0
        self._sock: socket.socket | None = None
        self._fd = -1
        self._peer: tuple[str, int] | None = None
        kind, _, rest = url.partition(":")
        self._answer_sender = kind in ("udpin", "udp")  # listen: answer whoever sent last
        if kind in ("udpout", "udpin", "udp"):
            host, _, port = rest.rpartition(":")
            if not port.isdigit():
                raise ValueError(f"{url!r}: expected {kind}:HOST:PORT")
            s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            if kind == "udpout":
                self._peer = (host, int(port))
                s.bind(("127.0.0.1" if host.startswith("127.") else "0.0.0.0", 0))
            else:
                s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
                s.bind((host or "0.0.0.0", int(port)))
            s.setblocking(False)
            self._sock = s
            self._timestamps = False
            if rx_timestamps:
                try:
                    s.setsockopt(socket.SOL_SOCKET, SO_TIMESTAMPNS, 1)
                    self._timestamps = True
                except OSError:
                    pass  # not Linux: read times instead
        elif kind == "serial" or url.startswith("/dev/"):
            path = (rest if kind == "serial" else url).split(":")[0]
            self._fd = os.open(path, os.O_RDWR | os.O_NOCTTY | os.O_NONBLOCK)
            try:
                tty.setraw(self._fd)
            except termios.error:
                pass
            self.is_stream = True
        else:
            raise ValueError(f"{url!r}: use udpout:HOST:PORT, udpin:HOST:PORT or serial:/dev/X[:BAUD]")

    def fileno(self) -> int:
        return self._sock.fileno() if self._sock is not None else self._fd

    def recv(self, max_chunks: int = 64) -> list[bytes]:
        out: list[bytes] = []
        for _ in range(max_chunks):
            try:
                if self._sock is not None:
                    if self._timestamps:
                        data, anc, _, addr = self._sock.recvmsg(65535, 64)
                        self.last_rx_ns = next((sec * 1_000_000_000 + nsec for lvl, typ, d in anc
                                                if lvl == socket.SOL_SOCKET and typ == SO_TIMESTAMPNS
                                                for sec, nsec in [_TIMESPEC.unpack_from(d)]), time.time_ns())
                    else:
                        data, addr = self._sock.recvfrom(65535)
                        self.last_rx_ns = time.time_ns()
                    if self._peer is None or self._answer_sender:
                        self._peer = addr
                else:
                    data = os.read(self._fd, 4096)
                    if not data:
                        break
                    self.last_rx_ns = time.time_ns()
            except (BlockingIOError, InterruptedError):
                break
            except OSError:
                if self._sock is None:
                    break
                continue
            out.append(data)
        return out

    def send(self, data: bytes) -> bool:
        try:
            if self._sock is not None:
                if self._peer is None:
                    return False
                self._sock.sendto(data, self._peer)
            else:
                os.write(self._fd, data)
            return True
        except OSError:
            return False

    def close(self) -> None:
        if self._sock is not None:
            self._sock.close()
        elif self._fd >= 0:
            os.close(self._fd)
