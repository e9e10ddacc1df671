"""mavwire: the MAVLink plumbing both processes share, as both share pymavlink (a library of neither side).

* :mod:`mavwire.codec`: whole-frame MAVLink 2 pack/unpack for the per-step HIL messages (``Spec``, ``specs``,
  ``Writer``, ``Reader``). Pure.
* :mod:`mavwire.url`: connection strings -> ``Endpoint`` (``parse_url``, ``LinkError``). Pure.
* :mod:`mavwire.parser`: ``FrameParser``, messages from received chunks (fast path, then pymavlink). Pure.
* :mod:`mavwire.transport`: the non-blocking UDP / serial transports behind connection strings
  (``open_transport``). The only I/O here.
"""
from __future__ import annotations

from trirotor_native.guard import check as _check_compiled

_check_compiled(__name__, __path__[0])  # compiled modules only while they match their sources

from mavwire.codec import CRC, HEADER, HEADER_LEN, MAGIC_V2, Reader, Spec, Writer, specs
from mavwire.parser import FrameParser
from mavwire.transport import SerialTransport, Transport, UdpTransport, open_transport
from mavwire.url import BAUDS, DEFAULT_BAUD, Endpoint, LinkError, parse_url

__all__ = ["BAUDS", "CRC", "DEFAULT_BAUD", "HEADER", "HEADER_LEN", "MAGIC_V2", "Endpoint", "FrameParser",
           "LinkError", "Reader", "SerialTransport", "Spec", "Transport", "UdpTransport", "Writer",
           "open_transport", "parse_url", "specs"]
