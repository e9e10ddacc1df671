"""Non-blocking byte transports behind connection strings (I/O): the socket / device code of both processes.

``recv()`` returns a list of ``(bytes, source)`` chunks: one per datagram on UDP (the caller parses each with
fresh parser state, docs/mavlink.md §9; ``source`` is the sender's ``(host, port)``), one per read on a serial
line (a byte stream: one persistent parser; ``source`` is None). A UDP transport answers its ``peer``: the
``udpout`` target from the start, or whoever :meth:`Transport.accept_peer` names (the caller calls it after a
valid message, so garbage cannot steal the link).

With ``rx_timestamps=True`` every chunk read is dated in ``last_rx_ns`` [ns, CLOCK_REALTIME, as
``time.time_ns()``]: on UDP on Linux x86_64 / aarch64 by the kernel on arrival (``SO_TIMESTAMPNS``; when the
reader runs late this still says when the datagram came, and ``kernel_timestamps`` becomes True), elsewhere
by the time of the read. Without it nothing is dated (no clock read per datagram) and ``last_rx_ns`` stays 0.
"""
# trirotor-native: compile  (the per-step path: compiled with mypyc, docs/performance.md)
from __future__ import annotations

import errno
import logging
import os
import platform
import socket
import struct
import sys
import termios
import time
import tty
from abc import ABC, abstractmethod
from typing import Any, Final

from mavwire.url import Endpoint, LinkError, parse_url

log = logging.getLogger(__name__)

__all__ = ["MAX_DATAGRAM", "MAX_ERROR_RETRIES", "SerialTransport", "Source", "Transport", "UdpTransport",
           "open_transport"]

Source = Any  # a UDP sender's (host, port), or None on a serial line
MAX_DATAGRAM: Final = 65535  # [bytes] largest UDP payload read
MAX_ERROR_RETRIES: Final = 8  # socket errors (e.g. ECONNREFUSED of an earlier send) skipped per recv() call
SERIAL_READ: Final = 4096  # [bytes] per read of a serial line
RCVBUF: Final = 1 << 20  # [bytes] SO_RCVBUF asked for (the kernel caps it at net.core.rmem_max)
# SO_TIMESTAMPNS (Linux asm-generic/socket.h, the value on x86-64 and arm64; Python 3.11 does not export
# it): a CLOCK_REALTIME receive timestamp on each datagram. Elsewhere the read time is used instead.
SO_TIMESTAMPNS: Final = 35
TIMESTAMPS_KNOWN = sys.platform == "linux" and platform.machine() in ("x86_64", "aarch64")
_TIMESPEC = struct.Struct("qq")  # struct timespec: tv_sec, tv_nsec
_ANCILLARY: Final = 64  # [bytes] control-message buffer for one timespec
_TERMIOS_BAUD = {9600: "B9600", 57600: "B57600", 115200: "B115200", 230400: "B230400", 460800: "B460800",
                 921600: "B921600"}


class Transport(ABC):
    """One non-blocking link. Attributes: ``endpoint``; ``is_stream`` (byte stream, not datagrams);
    ``send_errors`` (sends the OS refused or cut short); ``last_rx_ns`` [ns] and ``kernel_timestamps`` (see
    the module docstring)."""

    is_stream = False

    def __init__(self, endpoint: Endpoint, rx_timestamps: bool = False) -> None:
        self.endpoint = endpoint
        self.send_errors = 0
        self.last_rx_ns = 0  # [ns, CLOCK_REALTIME] arrival (or read) of the last chunk read; 0: never dated
        self.kernel_timestamps = False  # a kernel receive timestamp has been seen
        self._date_reads = rx_timestamps

    @abstractmethod
    def fileno(self) -> int:
        """The descriptor to poll for readability (constant for the transport's life)."""

    @abstractmethod
    def recv(self, max_chunks: int = 64) -> list[tuple[bytes, Source]]:
        """Up to ``max_chunks`` chunks that are ready now, as ``(bytes, source)``; never blocks."""

    @abstractmethod
    def send(self, data: bytes) -> bool:
        """Hand ``data`` to the OS; True when all of it was taken. False without a peer (not an error) or when
        the OS refused it (counted in ``send_errors``); never raises."""

    def accept_peer(self, source: Source) -> None:
        """Answer ``source`` from now on (called after a valid message from it); ignored on a serial line."""

    @abstractmethod
    def close(self) -> None:
        """Release the socket / device; calling it again does nothing."""

    def __enter__(self) -> Transport:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


class UdpTransport(Transport):
    """``udpin`` (bind HOST:PORT, no peer until one is accepted) or ``udpout`` (an ephemeral port, peer
    HOST:PORT)."""

    def __init__(self, ep: Endpoint, rx_timestamps: bool = False) -> None:
        super().__init__(ep, rx_timestamps)
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.peer: tuple[str, int] | None = None
        try:
            self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, RCVBUF)
            if ep.kind == "udpin":
                # no SO_REUSEADDR: on Linux it lets a second UDP socket bind the same port and share its traffic
                # (a second SITL on the same instance); UDP has no TIME_WAIT, so a restart does not need it
                try:
                    self.sock.bind((ep.host, ep.port))
                except OSError as e:
                    why = "in use (another vehicle or simulator on it?)" if e.errno == errno.EADDRINUSE else str(e)
                    raise LinkError(f"udpin:{ep.host}:{ep.port}: cannot bind: {why}") from e
            else:
                self.peer = (ep.host, ep.port)
                self.sock.bind(("127.0.0.1" if ep.host.startswith("127.") else "0.0.0.0", 0))
        except BaseException:
            self.sock.close()
            raise
        self.sock.setblocking(False)
        self._kernel_stamps = False
        if rx_timestamps and TIMESTAMPS_KNOWN:
            try:
                self.sock.setsockopt(socket.SOL_SOCKET, SO_TIMESTAMPNS, 1)
                self._kernel_stamps = True
            except OSError:
                log.info("%s: no kernel receive timestamps, dating reads instead", ep)

    @property
    def local_address(self) -> tuple[str, int]:
        """The (host, port) this transport receives on (the ephemeral port of ``udpout``)."""
        return self.sock.getsockname()

    def fileno(self) -> int:
        return self.sock.fileno()

    def _recv_one(self) -> tuple[bytes, Source]:
        """One datagram, dated as asked; raises what the socket raises."""
        if self._kernel_stamps:
            data, anc, _, addr = self.sock.recvmsg(MAX_DATAGRAM, _ANCILLARY)
            stamp = next((sec * 1_000_000_000 + nsec for lvl, typ, d in anc
                          if lvl == socket.SOL_SOCKET and typ == SO_TIMESTAMPNS
                          for sec, nsec in [_TIMESPEC.unpack_from(d)]), None)
            self.kernel_timestamps |= stamp is not None
            self.last_rx_ns = stamp if stamp is not None else time.time_ns()
        else:
            data, addr = self.sock.recvfrom(MAX_DATAGRAM)
            if self._date_reads:
                self.last_rx_ns = time.time_ns()
        return data, addr

    def recv(self, max_chunks: int = 64) -> list[tuple[bytes, Source]]:
        """Up to max_chunks datagrams; socket errors are skipped without using up the budget (at most 8)."""
        out: list[tuple[bytes, Source]] = []
        errors = 0
        while len(out) < max_chunks:
            try:
                out.append(self._recv_one())
            except (BlockingIOError, InterruptedError):
                break
            except OSError:  # e.g. ECONNREFUSED from an earlier send to a closed port
                errors += 1
                if errors > MAX_ERROR_RETRIES:
                    break
        return out

    def accept_peer(self, source: Source) -> None:
        if isinstance(source, tuple):
            self.peer = source

    def send(self, data: bytes) -> bool:
        if self.peer is None:
            return False
        try:
            self.sock.sendto(data, self.peer)
            return True
        except OSError:
            self.send_errors += 1
            return False

    def close(self) -> None:
        self.sock.close()


class SerialTransport(Transport):
    """A raw serial line (or pty) at ``ep.baud``; a plain file or pipe works too (no line settings then)."""

    is_stream = True

    def __init__(self, ep: Endpoint, rx_timestamps: bool = False) -> None:
        super().__init__(ep, rx_timestamps)
        try:
            self.fd = os.open(ep.device, os.O_RDWR | os.O_NOCTTY | os.O_NONBLOCK)
        except OSError as e:
            raise LinkError(f"serial:{ep.device}: cannot open: {e}") from e
        try:
            tty.setraw(self.fd)
            attrs = termios.tcgetattr(self.fd)
            speed = getattr(termios, _TERMIOS_BAUD[ep.baud], termios.B230400)
            attrs[4] = attrs[5] = speed
            termios.tcsetattr(self.fd, termios.TCSANOW, attrs)
        except termios.error:
            log.debug("%s: not a tty, no line settings", ep)

    def fileno(self) -> int:
        return self.fd

    def recv(self, max_chunks: int = 64) -> list[tuple[bytes, Source]]:
        """Up to max_chunks reads of what is buffered; stops at the first empty read or error."""
        out: list[tuple[bytes, Source]] = []
        for _ in range(max_chunks):
            try:
                data = os.read(self.fd, SERIAL_READ)
            except OSError:  # nothing buffered (EAGAIN), or the line went away (EIO on a closed pty)
                break
            if not data:
                break
            if self._date_reads:
                self.last_rx_ns = time.time_ns()
            out.append((data, None))
        return out

    def send(self, data: bytes) -> bool:
        try:
            n = os.write(self.fd, data)
        except OSError:
            self.send_errors += 1
            return False
        if n < len(data):  # the line's buffer is full: the rest is lost (the reader resynchronises)
            self.send_errors += 1
            return False
        return True

    def close(self) -> None:
        if self.fd >= 0:
            fd, self.fd = self.fd, -1
            os.close(fd)


def open_transport(url: str | Endpoint, rx_timestamps: bool = False) -> Transport:
    """Open the transport behind a connection string (or an already parsed Endpoint); raises LinkError."""
    ep = parse_url(url) if isinstance(url, str) else url
    if ep.kind == "serial":
        return SerialTransport(ep, rx_timestamps)
    if ep.kind in ("udpin", "udpout"):
        return UdpTransport(ep, rx_timestamps)
    raise LinkError(f"{ep}: no transport for kind {ep.kind!r}")
