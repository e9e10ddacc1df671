"""The transports as the two processes use them (GIVEN / WHEN / THEN): UDP on 127.0.0.1 with ephemeral ports,
a serial line over a pseudo-terminal."""
from __future__ import annotations

import os
import platform
import select
import socket
import sys
import termios
import time
import tty
from pathlib import Path

import pytest

from mavwire.transport import (MAX_ERROR_RETRIES, RCVBUF, SerialTransport, UdpTransport, open_transport)
from mavwire.url import Endpoint, LinkError

LINUX_X86_64 = sys.platform == "linux" and platform.machine() == "x86_64"


def _wait_readable(fd: int, timeout_s: float = 2.0) -> None:
    assert select.select([fd], [], [], timeout_s)[0], "nothing arrived"


@pytest.fixture
def peer():
    """A plain UDP socket on 127.0.0.1 (the other process)."""
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", 0))
    s.settimeout(2.0)
    yield s
    s.close()


@pytest.fixture
def udpin():
    """A listening transport on an ephemeral 127.0.0.1 port (from an Endpoint: URLs need a real port)."""
    with UdpTransport(Endpoint("udpin", "127.0.0.1", 0)) as t:
        yield t


@pytest.fixture
def pty_pair():
    """(master fd, slave device path) of a raw pseudo-terminal; the transport opens the slave by name."""
    master, slave = os.openpty()
    tty.setraw(master)
    name = os.ttyname(slave)
    yield master, name
    os.close(master)
    os.close(slave)


def _recv_all(t, n: int, timeout_s: float = 2.0) -> list:
    out: list = []
    deadline = time.monotonic() + timeout_s
    while len(out) < n and time.monotonic() < deadline:
        _wait_readable(t.fileno(), deadline - time.monotonic())
        out += t.recv(n - len(out))
    return out


# ------------------------------------------------------------------------------------------------- UDP
def test_datagrams_come_back_one_by_one_with_their_source_within_the_budget(udpin, peer):
    # GIVEN a listening transport and a peer that sent three datagrams
    for d in (b"one", b"two", b"three"):
        peer.sendto(d, udpin.local_address)
    time.sleep(0.05)
    # WHEN it reads with a budget of two, then again
    first = udpin.recv(2)
    rest = udpin.recv(64)
    # THEN each datagram is its own chunk, with the sender's address, never more than the budget at once
    assert first == [(b"one", peer.getsockname()), (b"two", peer.getsockname())]
    assert rest == [(b"three", peer.getsockname())]
    assert udpin.recv(64) == []  # and an empty socket does not block
    assert udpin.is_stream is False


def test_udpin_answers_nobody_until_a_peer_is_accepted(udpin, peer):
    # GIVEN a listening transport that has heard a peer but not accepted it
    peer.sendto(b"hello", udpin.local_address)
    [(_, src)] = _recv_all(udpin, 1)
    # WHEN it sends before and after accepting that peer
    before = udpin.send(b"too early")
    udpin.accept_peer(src)
    after = udpin.send(b"answer")
    # THEN only the second goes out (no peer is not an error), and the peer gets it
    assert (before, after) == (False, True) and udpin.send_errors == 0
    assert peer.recv(64) == b"answer"


def test_udpout_sends_to_its_target_and_hears_the_replies(peer):
    # GIVEN a transport opened from a udpout connection string toward the peer
    with open_transport(f"udpout:127.0.0.1:{peer.getsockname()[1]}") as t:
        # WHEN it sends, and the peer replies to where it came from
        assert t.send(b"ping")
        data, addr = peer.recvfrom(64)
        peer.sendto(b"pong", addr)
        # THEN the datagram came from the transport's ephemeral 127.0.0.1 port and the reply is read back
        assert data == b"ping" and addr == t.local_address and addr[0] == "127.0.0.1"
        assert _recv_all(t, 1) == [(b"pong", peer.getsockname())]


def test_accept_peer_ignores_a_source_that_is_not_an_address(udpin):
    # GIVEN a listening transport with no peer
    # WHEN a serial-style source (None) is accepted
    udpin.accept_peer(None)
    # THEN it still has no peer
    assert udpin.peer is None and udpin.send(b"x") is False


class _FlakySocket:
    """A socket stand-in whose recvfrom raises ``errors`` OSErrors, returns ``datagrams``, then EAGAIN."""

    def __init__(self, errors: int, datagrams: list[bytes]) -> None:
        self.errors, self.datagrams, self.calls = errors, list(datagrams), 0

    def recvfrom(self, n: int):
        self.calls += 1
        if self.errors:
            self.errors -= 1
            raise ConnectionRefusedError(111, "Connection refused")
        if self.datagrams:
            return self.datagrams.pop(0), ("127.0.0.1", 9)
        raise BlockingIOError(11, "Resource temporarily unavailable")

    def close(self) -> None:
        pass


def test_socket_errors_are_skipped_without_using_up_the_budget(udpin, monkeypatch):
    # GIVEN a socket that reports three errors (e.g. ECONNREFUSED of earlier sends) before two datagrams
    real = udpin.sock
    monkeypatch.setattr(udpin, "sock", _FlakySocket(3, [b"a", b"b"]))
    # WHEN the transport reads with a budget of two
    got = udpin.recv(2)
    udpin.sock = real
    # THEN both datagrams come back: the errors did not count against the budget
    assert [d for d, _ in got] == [b"a", b"b"]


def test_a_storm_of_socket_errors_ends_the_read_after_eight(udpin, monkeypatch):
    # GIVEN a socket that reports nothing but errors
    real = udpin.sock
    flaky = _FlakySocket(1000, [])
    monkeypatch.setattr(udpin, "sock", flaky)
    # WHEN the transport reads
    got = udpin.recv(64)
    udpin.sock = real
    # THEN it gives up after skipping at most 8 (the loop is not held), with nothing read
    assert got == [] and flaky.calls == MAX_ERROR_RETRIES + 1


def test_a_send_the_os_refuses_is_counted_not_raised(peer):
    # GIVEN a udpout transport
    with open_transport(f"udpout:127.0.0.1:{peer.getsockname()[1]}") as t:
        # WHEN it is asked to send a datagram larger than UDP allows (EMSGSIZE)
        ok = t.send(b"x" * 70_000)
        # THEN the send reports failure and is counted; the next one goes out
        assert ok is False and t.send_errors == 1
        assert t.send(b"fine") and peer.recv(64) == b"fine"


@pytest.mark.skipif(not Path("/proc/sys/net/core/rmem_max").exists(), reason="Linux only")
def test_the_receive_buffer_is_asked_for_one_mebibyte(udpin):
    # GIVEN the kernel's cap on receive buffers
    cap = int(Path("/proc/sys/net/core/rmem_max").read_text())
    # WHEN the transport's buffer is read back
    size = udpin.sock.getsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF)
    # THEN it is 1 MiB (or the cap), doubled by Linux for its bookkeeping
    assert size == 2 * min(RCVBUF, cap)


def test_udpin_on_a_port_in_use_is_a_link_error(udpin):
    # GIVEN a port already bound without SO_REUSEADDR by a plain socket
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", 0))
    try:
        # WHEN a transport is opened to listen there
        with pytest.raises(LinkError, match=r"udpin:127\.0\.0\.1:\d+: cannot bind"):
            open_transport(f"udpin:127.0.0.1:{s.getsockname()[1]}")
        # THEN a LinkError says which and why
    finally:
        s.close()


# ------------------------------------------------------------------------------------------------- timestamps
def test_without_rx_timestamps_nothing_is_dated(udpin, peer):
    # GIVEN a transport opened without rx_timestamps
    peer.sendto(b"x", udpin.local_address)
    # WHEN a datagram is read
    assert len(_recv_all(udpin, 1)) == 1
    # THEN no time was taken
    assert udpin.last_rx_ns == 0 and udpin.kernel_timestamps is False


def test_rx_timestamps_date_each_datagram_on_arrival(peer):
    # GIVEN a listening transport asked for receive timestamps, and a datagram left 0.2 s before the read
    with UdpTransport(Endpoint("udpin", "127.0.0.1", 0), rx_timestamps=True) as t:
        # (Linux turns arrival stamping on from a work queue when the first socket asks: until then the kernel
        # dates at the read. Give it a moment, as the simulator's first exchanges do.)
        time.sleep(0.05)
        sent_ns = time.time_ns()
        peer.sendto(b"x", t.local_address)
        time.sleep(0.2)
        # WHEN it is read
        assert _recv_all(t, 1) == [(b"x", peer.getsockname())]
        read_ns = time.time_ns()
        # THEN last_rx_ns is CLOCK_REALTIME within a second of now
        assert abs(t.last_rx_ns - time.time_ns()) < 1_000_000_000
        if LINUX_X86_64:
            # AND on Linux x86_64 the kernel dated it on arrival, not at the read
            assert t.kernel_timestamps is True
            assert sent_ns - 1_000_000 <= t.last_rx_ns <= read_ns - 150_000_000


def test_serial_reads_are_dated_by_the_read_time_when_asked(pty_pair):
    # GIVEN a serial transport asked for receive timestamps (no kernel stamps on a tty)
    master, name = pty_pair
    with open_transport(f"serial:{name}", rx_timestamps=True) as t:
        os.write(master, b"bytes")
        # WHEN they are read
        assert b"".join(d for d, _ in _recv_all(t, 1)) == b"bytes"
        # THEN the read time is recorded
        assert abs(t.last_rx_ns - time.time_ns()) < 1_000_000_000 and t.kernel_timestamps is False


# ------------------------------------------------------------------------------------------------- serial
def test_a_serial_line_carries_bytes_both_ways_at_its_baud(pty_pair):
    # GIVEN a serial transport on a pseudo-terminal at 115200 bit/s
    master, name = pty_pair
    with open_transport(f"serial:{name}:115200") as t:
        assert isinstance(t, SerialTransport) and t.is_stream is True
        # WHEN the other end writes and the transport sends
        os.write(master, b"\xfd\x09stream")
        chunks = _recv_all(t, 1)
        assert t.send(b"reply")
        _wait_readable(master)
        # THEN the bytes arrive (source None: a line has no sender address), the line is raw at the asked rate
        assert b"".join(d for d, _ in chunks) == b"\xfd\x09stream" and all(s is None for _, s in chunks)
        assert os.read(master, 64) == b"reply"
        attrs = termios.tcgetattr(t.fileno())
        assert attrs[4] == attrs[5] == termios.B115200
        assert t.recv(64) == []  # nothing buffered: no block, no chunk
        t.accept_peer(("127.0.0.1", 1))  # meaningless on a line: ignored
        assert t.send_errors == 0


def test_a_bare_device_path_opens_a_serial_line(pty_pair):
    # GIVEN a bare /dev path (no serial: prefix)
    _, name = pty_pair
    # WHEN it is opened
    with open_transport(name) as t:
        # THEN it is a serial line at the default rate
        assert t.is_stream and t.endpoint.baud == 921600


def test_a_closed_other_end_ends_the_read_without_raising():
    # GIVEN a serial transport whose pseudo-terminal master has gone away
    master, slave = os.openpty()
    name = os.ttyname(slave)
    t = open_transport(f"serial:{name}")
    os.close(slave)
    os.close(master)
    try:
        # WHEN it reads and sends
        got, sent = t.recv(64), t.send(b"x")
        # THEN nothing comes back, the failed send is counted, nothing raised
        assert got == [] and sent is False and t.send_errors == 1
    finally:
        t.close()
        t.close()  # closing twice is harmless


def test_a_missing_device_is_a_link_error(tmp_path):
    # GIVEN a device path that does not exist
    # WHEN it is opened
    # THEN a LinkError names it
    with pytest.raises(LinkError, match="serial:.*/nope: cannot open"):
        open_transport(f"serial:{tmp_path}/nope")
