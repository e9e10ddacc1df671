"""The simulator's link toward the autopilot: a thin adapter over :mod:`mavwire.transport` (I/O shell).

``udpout:HOST:PORT`` (default ``udpout:127.0.0.1:14560``: the autopilot listens there, PX4's ``-u`` pattern),
``udpin:HOST:PORT`` (listen, answer the last sender), ``serial:/dev/X[:BAUD]`` (HITL-style serial line or
pty).
What it adds to the transport: ``recv()`` returns the chunks' bytes only, and ``udpin`` answers whoever sent
last (the simulator serves one autopilot and does not vet its peer).
"""
# trirotor-native: compile  (the per-step path: compiled with mypyc, docs/performance.md)
from __future__ import annotations

from mavwire.transport import Transport, open_transport


class SimLink:
    """Non-blocking send/receive of raw MAVLink bytes. ``recv()`` → list of byte chunks (datagrams or reads).

    With ``rx_timestamps`` every chunk is dated: on UDP by the kernel on arrival where known, and
    ``last_rx_ns`` is that time [ns, CLOCK_REALTIME, as ``time.time_ns()``] for the last chunk returned: when
    the simulator itself runs late, this still says when the autopilot's answer came. Elsewhere (a serial
    line, a platform whose option number is not known) it is the time of the read; ``kernel_timestamps`` says
    which was seen. Without ``rx_timestamps`` nothing is dated (lockstep reads no clock per datagram).
    """

    def __init__(self, url: str, rx_timestamps: bool = False) -> None:
        self.url = url
        self.transport: Transport = open_transport(url, rx_timestamps=rx_timestamps)
        self._answer_sender = self.transport.endpoint.kind == "udpin"

    @property
    def is_stream(self) -> bool:
        return self.transport.is_stream

    @property
    def last_rx_ns(self) -> int:
        """[ns, CLOCK_REALTIME] arrival (or read) time of the last chunk returned; 0 when not dated."""
        return self.transport.last_rx_ns

    @property
    def kernel_timestamps(self) -> bool:
        return self.transport.kernel_timestamps

    def fileno(self) -> int:
        return self.transport.fileno()

    def recv(self, max_chunks: int = 64) -> list[bytes]:
        """Up to max_chunks datagrams (or reads); socket errors are skipped without using up the budget."""
        chunks = self.transport.recv(max_chunks)
        if self._answer_sender:
            for _, src in chunks:
                self.transport.accept_peer(src)
        return [data for data, _ in chunks]

    def send(self, data: bytes) -> bool:
        """True when the bytes were handed to the OS (False: no peer yet, or the OS refused them)."""
        return self.transport.send(data)

    def close(self) -> None:
        self.transport.close()
