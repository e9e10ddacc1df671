"""Byte transports behind connection strings; the only socket / device code of the autopilot.

* ``udpin:HOST:PORT``: bind HOST:PORT and answer the last peer a valid message came from (PX4 ``-u``).
* ``udpout:HOST:PORT``: send to HOST:PORT from an ephemeral port, receive the replies there.
* ``serial:/dev/ttyX[:BAUD]`` or a bare ``/dev/ttyX[:BAUD]``: a raw serial line (or a pseudo-terminal).

Datagram transports return each datagram separately so that the caller parses each with fresh parser state
(reliability.md §5); a serial line is a byte stream, parsed with one persistent parser.
"""
from __future__ import annotations

import os
import socket
import termios
import tty
from dataclasses import dataclass

BAUDS = {9600: termios.B9600, 57600: termios.B57600, 115200: termios.B115200, 230400: termios.B230400,
         460800: getattr(termios, "B460800", termios.B230400), 921600: getattr(termios, "B921600", termios.B230400)}
MAX_DATAGRAM = 65535
MAX_ERROR_RETRIES = 8  # socket errors skipped per recv() call


class LinkError(ValueError):
    """A connection string that cannot be opened; the message says which and why."""


@dataclass(frozen=True)
class Endpoint:
    kind: str  # "udpin" | "udpout" | "serial"
    host: str = ""
    port: int = 0
    device: str = ""
    baud: int = 921600


def parse_url(url: str) -> Endpoint:
    """Parse a connection string (see the module docstring)."""
    if url.startswith(("udpin:", "udpout:", "udp:")):
        kind, _, rest = url.partition(":")
        host, sep, port = rest.rpartition(":")
        if not sep or not port.isdigit() or not 0 < int(port) < 65536:
            raise LinkError(f"{url!r}: expected {kind}:HOST:PORT with a port in 1..65535")
        return Endpoint("udpin" if kind in ("udpin", "udp") else "udpout", host or "0.0.0.0", int(port))
    dev = url[len("serial:"):] if url.startswith("serial:") else url
    if dev.startswith("/dev/") or dev.startswith("/"):
        path, sep, baud = dev.partition(":")
        b = int(baud) if sep and baud.isdigit() else 921600
        if b not in BAUDS:
            raise LinkError(f"{url!r}: baud {b} not one of {sorted(BAUDS)}")
        return Endpoint("serial", device=path, baud=b)
    raise LinkError(f"{url!r}: unknown connection string (udpin:HOST:PORT, udpout:HOST:PORT, serial:/dev/X[:BAUD])")


class Transport:
    """Non-blocking byte transport. ``recv()`` returns a list of (bytes, source) chunks."""

    is_stream = False

    def fileno(self) -> int:
        raise NotImplementedError

    def recv(self, max_chunks: int = 64) -> list[tuple[bytes, object]]:
        raise NotImplementedError

    def send(self, data: bytes) -> None:
        raise NotImplementedError

    def accept_peer(self, source: object) -> None:
        """Answer ``source`` from now on (called after a valid message from it)."""

    def close(self) -> None:
        raise NotImplementedError


class UdpTransport(Transport):
    def __init__(self, ep: Endpoint) -> None:
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 20)
        self.peer: tuple[str, int] | None = None
        if ep.kind == "udpin":
            self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
            try:
                self.sock.bind((ep.host, ep.port))
            except OSError as e:
                raise LinkError(f"udpin:{ep.host}:{ep.port}: cannot bind: {e}") from e
        else:
            self.peer = (ep.host, ep.port)
            self.sock.bind(("127.0.0.1" if ep.host.startswith("127.") else "0.0.0.0", 0))
        self.sock.setblocking(False)
        self.send_errors = 0

    def fileno(self) -> int:
        return self.sock.fileno()

    def recv(self, max_chunks: int = 64) -> list[tuple[bytes, object]]:
        """Up to max_chunks datagrams; socket errors are skipped without using up the budget (at most 8)."""
        out = []
        errors = 0
        while len(out) < max_chunks:
            try:
                data, addr = self.sock.recvfrom(MAX_DATAGRAM)
            except (BlockingIOError, InterruptedError):
                break
            except OSError:  # e.g. ECONNREFUSED from an earlier send to a closed port
                errors += 1
                if errors > MAX_ERROR_RETRIES:
                    break
                continue
            out.append((data, addr))
        return out

    def accept_peer(self, source: object) -> None:
        if isinstance(source, tuple):
            self.peer = source  # type: ignore[assignment]

    def send(self, data: bytes) -> None:
        if self.peer is None:
            return
        try:
            self.sock.sendto(data, self.peer)
        except OSError:
            self.send_errors += 1

    def close(self) -> None:
        self.sock.close()


class SerialTransport(Transport):
    is_stream = True

    def __init__(self, ep: Endpoint) -> None:
        try:
            self.fd = os.open(ep.device, os.O_RDWR | os.O_NOCTTY | os.O_NONBLOCK)
        except OSError as e:
            raise LinkError(f"serial:{ep.device}: cannot open: {e}") from e
        try:
            tty.setraw(self.fd)
            attrs = termios.tcgetattr(self.fd)
            attrs[4] = attrs[5] = BAUDS[ep.baud]
            termios.tcsetattr(self.fd, termios.TCSANOW, attrs)
        except termios.error:
            pass  # not a tty (a plain pipe or file): fine for tests
        self.send_errors = 0

    def fileno(self) -> int:
        return self.fd

    def recv(self, max_chunks: int = 64) -> list[tuple[bytes, object]]:
        out = []
        for _ in range(max_chunks):
            try:
                data = os.read(self.fd, 4096)
            except (BlockingIOError, InterruptedError):
                break
            except OSError:
                break
            if not data:
                break
            out.append((data, None))
        return out

    def send(self, data: bytes) -> None:
        try:
            os.write(self.fd, data)
        except OSError:
            self.send_errors += 1

    def close(self) -> None:
        os.close(self.fd)


class FrameParser:
    """MAVLink frames from received chunks: fresh parser state per datagram (garbage costs at most its own
    datagram, reliability.md §5), one persistent parser for a byte stream (frames may span reads).

    With ``fast`` (mavwire specs), a datagram made only of clean frames of those types is decoded by mavwire in
    one pass; any other datagram goes to pymavlink's robust parser exactly as without it."""

    def __init__(self, is_stream: bool, fast: list | None = None) -> None:
        from pymavlink.dialects.v20 import common as mavlink2

        import mavwire
        self._new = mavlink2.MAVLink
        self.is_stream = is_stream
        self._stream = self._fresh()
        self.exceptions = 0
        self.fast = mavwire.Reader(fast) if fast and not is_stream else None

    def _fresh(self):
        p = self._new(None)
        p.robust_parsing = True
        return p

    def parse(self, data: bytes) -> list:
        """Messages in ``data``, BAD_DATA included (msgId < 0); never raises."""
        if self.fast is not None:
            msgs = self.fast.parse(data)
            if msgs is not None:
                return msgs
        parser = self._stream if self.is_stream else self._fresh()
        try:
            return parser.parse_buffer(data) or []
        except Exception:  # robust parsing should not raise; never let a chunk take the loop down
            self.exceptions += 1
            if self.is_stream:
                self._stream = self._fresh()
            return []


def open_transport(url: str) -> Transport:
    ep = parse_url(url)
    return SerialTransport(ep) if ep.kind == "serial" else UdpTransport(ep)
