"""Connection strings -> an :class:`Endpoint`: the one parser of both processes. Pure: no I/O.

* ``udpin:HOST:PORT`` (or ``udp:HOST:PORT``, an alias): bind HOST:PORT (empty HOST: all interfaces) and
  answer a peer that has spoken (PX4 ``-u``); PORT 0 binds a free port the kernel picks.
* ``udpout:HOST:PORT``: send to HOST:PORT from an ephemeral port, receive the replies there.
* ``serial:/dev/ttyX[:BAUD]`` or a bare ``/dev/ttyX[:BAUD]``: a raw serial line or a pseudo-terminal, BAUD in
  :data:`BAUDS` (default 921600 bit/s).

Datagram endpoints carry one MAVLink datagram per read; a serial line is a byte stream
(``Endpoint.is_stream``).
"""
from __future__ import annotations

from dataclasses import dataclass

BAUDS: tuple[int, ...] = (9600, 57600, 115200, 230400, 460800, 921600)  # [bit/s] accepted serial rates
DEFAULT_BAUD = 921600  # [bit/s]
DATAGRAM_KINDS = ("udpin", "udpout")
STREAM_KINDS = ("serial",)

__all__ = ["BAUDS", "DEFAULT_BAUD", "Endpoint", "LinkError", "parse_url"]


class LinkError(ValueError):
    """A connection string that cannot be parsed or opened; the message says which and why."""


@dataclass(frozen=True)
class Endpoint:
    """Where a link goes. ``kind`` is ``"udpin"``, ``"udpout"`` or ``"serial"``; UDP uses ``host`` and
    ``port`` (0 only when built directly, e.g. by tests: an ephemeral port), serial ``device`` and ``baud``
    [bit/s]."""

    kind: str
    host: str = ""
    port: int = 0
    device: str = ""
    baud: int = DEFAULT_BAUD

    @property
    def is_stream(self) -> bool:
        """True for a byte stream (frames may span reads), False for datagrams."""
        return self.kind in STREAM_KINDS

    def __str__(self) -> str:
        """The canonical connection string of this endpoint."""
        if self.kind in STREAM_KINDS:
            return f"{self.kind}:{self.device}:{self.baud}"
        return f"{self.kind}:{self.host}:{self.port}"


def parse_url(url: str) -> Endpoint:
    """Parse a connection string (see the module docstring); raises :class:`LinkError` saying what is
    wrong."""
    if url.startswith(("udpin:", "udpout:", "udp:")):
        kind, _, rest = url.partition(":")
        host, sep, port = rest.rpartition(":")
        low = 0 if kind in ("udpin", "udp") else 1  # udpin port 0: bind a port the kernel picks (--ready-file)
        if not sep or not port.isdigit() or not low <= int(port) < 65536:
            raise LinkError(f"{url!r}: expected {kind}:HOST:PORT with a port in {low}..65535")
        return Endpoint("udpin" if kind in ("udpin", "udp") else "udpout", host or "0.0.0.0", int(port))
    dev = url[len("serial:"):] if url.startswith("serial:") else url
    if dev.startswith("/"):
        path, sep, baud = dev.partition(":")
        b = int(baud) if sep and baud.isdigit() else DEFAULT_BAUD
        if b not in BAUDS:
            raise LinkError(f"{url!r}: baud {b} not one of {sorted(BAUDS)}")
        return Endpoint("serial", device=path, baud=b)
    raise LinkError(f"{url!r}: unknown connection string "
                    f"(udpin:HOST:PORT, udpout:HOST:PORT, serial:/dev/X[:BAUD])")
