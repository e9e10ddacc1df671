"""The simulator's transport toward the autopilot: one connection string, UDP or a serial line (I/O shell).

``udpout:HOST:PORT`` (default ``udpout:127.0.0.1:14560``: the autopilot listens there, PX4's ``-u`` pattern),
``udpin:HOST:PORT`` (listen, answer the last sender), ``serial:/dev/X[:BAUD]`` (HITL-style serial line or pty).
"""
from __future__ import annotations

import os
import platform
import socket
import struct
import sys
import termios
import time
import tty


# SO_TIMESTAMPNS (Linux asm-generic/socket.h, the value on x86-64 and arm64; Python 3.11 does not export it): a
# CLOCK_REALTIME receive timestamp on each datagram. Elsewhere the read time is used instead.
SO_TIMESTAMPNS = 35
_TIMESTAMPS_KNOWN = sys.platform == "linux" and platform.machine() in ("x86_64", "aarch64")
_TIMESPEC = struct.Struct("qq")
MAX_ERROR_RETRIES = 8  # socket errors (e.g. ECONNREFUSED of an earlier send) skipped per recv() call


class SimLink:
    """Non-blocking send/receive of raw MAVLink bytes. ``recv()`` → list of byte chunks (datagrams or reads).

    With ``rx_timestamps`` (UDP only) the kernel dates every datagram on arrival, and ``last_rx_ns`` is that
    time [ns, CLOCK_REALTIME, as ``time.time_ns()``] for the last chunk returned: when the simulator itself runs
    late, this still says when the autopilot's answer came. Without it (or on a serial line, or a platform
    whose option number is not known here) it is the time of the read; ``kernel_timestamps`` says which was seen.
    """

    def __init__(self, url: str, rx_timestamps: bool = False) -> None:
        self.url = url
        self.is_stream = False
        self.last_rx_ns = 0
        self.kernel_timestamps = False  # a kernel receive timestamp has been seen
        self._date_reads = rx_timestamps  # without the option, date reads only if asked (not in lockstep)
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
            if rx_timestamps and _TIMESTAMPS_KNOWN:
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
        """Up to max_chunks datagrams (or reads); socket errors are skipped without using up the budget."""
        out: list[bytes] = []
        errors = 0
        while len(out) < max_chunks:
            try:
                if self._sock is not None:
                    if self._timestamps:
                        data, anc, _, addr = self._sock.recvmsg(65535, 64)
                        stamp = next((sec * 1_000_000_000 + nsec for lvl, typ, d in anc
                                      if lvl == socket.SOL_SOCKET and typ == SO_TIMESTAMPNS
                                      for sec, nsec in [_TIMESPEC.unpack_from(d)]), None)
                        self.kernel_timestamps |= stamp is not None
                        self.last_rx_ns = stamp if stamp is not None else time.time_ns()
                    else:
                        data, addr = self._sock.recvfrom(65535)
                        if self._date_reads:
                            self.last_rx_ns = time.time_ns()
                    if self._peer is None or self._answer_sender:
                        self._peer = addr
                else:
                    data = os.read(self._fd, 4096)
                    if not data:
                        break
                    if self._date_reads:
                        self.last_rx_ns = time.time_ns()
            except (BlockingIOError, InterruptedError):
                break
            except OSError:
                errors += 1
                if self._sock is None or errors > MAX_ERROR_RETRIES:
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
