"""The simulator's link adapter over mavwire's transports (GIVEN / WHEN / THEN), on real 127.0.0.1 sockets."""
from __future__ import annotations

import select
import socket
import time

import pytest

from mavwire import LinkError
from simulator.app.link import SimLink


def _free_port() -> int:
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    return port


def _peer() -> socket.socket:
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", 0))
    s.settimeout(2.0)
    return s


def test_udpin_returns_bytes_and_answers_whoever_sent_last():
    # GIVEN a listening simulator link and two autopilot-side sockets
    port = _free_port()
    link, a, b = SimLink(f"udpin:127.0.0.1:{port}"), _peer(), _peer()
    try:
        assert link.send(b"nobody yet") is False
        # WHEN one then the other sends, and the link reads and answers
        a.sendto(b"from a", ("127.0.0.1", port))
        b.sendto(b"from b", ("127.0.0.1", port))
        time.sleep(0.05)
        chunks = link.recv(64)
        assert link.send(b"answer")
        # THEN the chunks are plain bytes, and the answer went to the last sender
        assert chunks == [b"from a", b"from b"]
        assert b.recv(64) == b"answer"
        assert not select.select([a], [], [], 0.05)[0]
        assert link.is_stream is False and link.last_rx_ns == 0 and link.kernel_timestamps is False
    finally:
        link.close()
        a.close()
        b.close()


def test_udpout_with_rx_timestamps_dates_the_answer():
    # GIVEN a simulator link toward an autopilot socket, dating what it receives
    ap = _peer()
    link = SimLink(f"udpout:127.0.0.1:{ap.getsockname()[1]}", rx_timestamps=True)
    try:
        # WHEN it sends and the autopilot answers
        assert link.send(b"sensor")
        _, addr = ap.recvfrom(64)
        ap.sendto(b"actuators", addr)
        assert select.select([link], [], [], 2.0)[0]  # select() takes the link itself (fileno)
        # THEN the answer is read and dated within a second of now
        assert link.recv(1) == [b"actuators"]
        assert abs(link.last_rx_ns - time.time_ns()) < 1_000_000_000
    finally:
        link.close()
        ap.close()


def test_a_bad_connection_string_is_a_value_error():
    # GIVEN / WHEN a connection string without a port
    # THEN the link refuses it with a LinkError, a ValueError as before
    with pytest.raises(LinkError, match="expected udpout:HOST:PORT"):
        SimLink("udpout:127.0.0.1")
