"""The GCS link's framing as a ground station sees it (GIVEN / WHEN / THEN), over a real socket on 127.0.0.1."""
from __future__ import annotations

import socket

from pymavlink.dialects.v20 import common as M

from autopilot.app.gcs_link import GcsLink


def test_sequence_number_advances_per_message_and_wraps():
    # GIVEN a ground station socket and the autopilot's link toward it
    gcs = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    gcs.bind(("127.0.0.1", 0))
    gcs.settimeout(2.0)
    link = GcsLink(f"udpout:127.0.0.1:{gcs.getsockname()[1]}", 1, 1)
    try:
        # WHEN 300 messages are sent (each read before the next, so the socket buffer cannot overflow)
        seqs = []
        parser = M.MAVLink(None)
        for _ in range(300):
            link.send(M.MAVLink_heartbeat_message(2, 12, 0, 0, 4, 3))
            seqs += [m.get_seq() for m in parser.parse_buffer(gcs.recv(512)) or []]
        # THEN each carries the next sequence number, modulo 256 (a GCS counts loss from the gaps)
        assert seqs == [k % 256 for k in range(300)]
    finally:
        link.close()
        gcs.close()
