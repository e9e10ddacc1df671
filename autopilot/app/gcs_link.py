"""Ground-station / API links (I/O shell): one transport per connection string, its encoder, its counters.

Like PX4 SITL the autopilot sends to 127.0.0.1:14550 (ground stations) and 127.0.0.1:14540 (MAVSDK / API) from
its own socket and answers whoever talks to it there. Every datagram is parsed with fresh parser state; BAD_DATA
and unknown messages are counted, never acted on; at most ``budget`` datagrams are read per call so a flood cannot
starve the control loop.
"""
# trirotor-native: compile  (the per-step path: compiled with mypyc, docs/performance.md)
from __future__ import annotations

import logging
import time
from collections import Counter
from typing import TYPE_CHECKING

from pymavlink.dialects.v20 import common as mavlink2

from autopilot.mavlink.signing import setup_outgoing, signing_time
from autopilot.mavlink.telemetry import StreamScheduler
from mavwire import FrameParser, open_transport

if TYPE_CHECKING:
    from autopilot.mavlink.ftp import FtpServer
    from autopilot.mavlink.log_transfer import LogTransfer
    from autopilot.logger.tlog import TlogWriter

log = logging.getLogger(__name__)


class GcsLink:
    def __init__(self, url: str, sysid: int, compid: int, verifier=None, signing_key: bytes | None = None,
                 link_id: int = 0, profile: str = "normal") -> None:
        self.url = url
        self.profile = profile
        self.scheduler = StreamScheduler(profile)  # this link's stream rates (PX4: per MAVLink instance)
        self.tlog: TlogWriter | None = None  # records every frame in and out (autopilot/logger/tlog.py)
        self.ftp: FtpServer | None = None  # this link's MAVLink FTP server, when the vehicle has a data folder
        self.logs: LogTransfer | None = None  # this link's log-download server (mavlink/log_transfer.py)
        self.transport = open_transport(url)
        self.mav = mavlink2.MAVLink(None, srcSystem=sysid, srcComponent=compid)
        self.counts: Counter[str] = Counter()
        self.last_gcs_heartbeat_s: float | None = None  # [s] wall time of the last GCS/API heartbeat
        self._parser = FrameParser(self.transport.is_stream)
        self.verifier = verifier  # SignatureVerifier shared by all links, or None (signing off)
        if signing_key is not None:
            setup_outgoing(self.mav, signing_key, link_id, signing_time(time.time()))

    def fileno(self) -> int:
        return self.transport.fileno()

    def send(self, msg) -> None:
        """Pack and send one message; the sequence number advances per message (pymavlink advances it only in
        its own ``send``), so ground stations can count lost packets from the gaps."""
        try:
            data = msg.pack(self.mav)
            self.mav.seq = (self.mav.seq + 1) % 256
            self.transport.send(data)
            if self.tlog is not None:
                self.tlog.frame(data)
        except Exception as e:  # a message that cannot be packed is a bug: count it, keep flying
            self.counts["pack_errors"] += 1
            log.error("%s: cannot pack %s: %s", self.url, msg.get_type(), e)

    def receive(self, budget: int = 32) -> list:
        """Valid messages from up to ``budget`` datagrams (garbage counted and dropped)."""
        out = []
        for data, src in self.transport.recv(budget):
            msgs = self._parser.parse(data)
            valid = False
            for msg in msgs:
                mid = msg.get_msgId()
                if mid < 0:
                    self.counts["bad_data"] += 1
                    continue
                if msg.get_type().startswith("UNKNOWN"):
                    self.counts["unknown"] += 1
                    continue
                if self.verifier is not None and not self.verifier.accept(msg, signing_time(time.time())):
                    self.counts["signing_rejected"] += 1
                    continue
                valid = True
                out.append(msg)
                if self.tlog is not None:
                    self.tlog.frame(bytes(msg.get_msgbuf()))
            if valid:
                self.transport.accept_peer(src)
        self.counts["received"] += len(out)
        return out

    @property
    def parser_exceptions(self) -> int:
        return self._parser.exceptions

    def close(self) -> None:
        self.transport.close()
