"""A minimal independent ground station on pymavlink (not MAVSDK), for SITL tests."""
from __future__ import annotations

import math
import socket
import time

from pymavlink.dialects.v20 import common as m


class PymavlinkGcs:
    """Listens on 127.0.0.1:port (the vehicle sends there, like QGroundControl on 14550) and talks back."""

    def __init__(self, port: int, sysid: int = 255, compid: int = 190) -> None:
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", port))
        self.sock.settimeout(0.05)
        self.mav = m.MAVLink(None, srcSystem=sysid, srcComponent=compid)
        self.vehicle: tuple[str, int] | None = None
        self.seen: list = []
        self.texts: list[str] = []  # STATUSTEXTs, chunks reassembled (MAVLink 2 id / chunk_seq)
        self._chunks: dict[int, list[str]] = {}

    def recv(self, timeout_s: float) -> list:
        out, end = [], time.monotonic() + timeout_s
        while time.monotonic() < end:
            try:
                data, addr = self.sock.recvfrom(65535)
            except socket.timeout:
                continue
            self.vehicle = addr
            p = m.MAVLink(None)
            p.robust_parsing = True
            msgs = [x for x in (p.parse_buffer(data) or []) if x.get_msgId() >= 0]
            self.seen += msgs
            out += msgs
            for x in msgs:
                if x.get_type() == "STATUSTEXT":
                    self._text(x)
        return out

    def _text(self, x) -> None:
        if x.id == 0:
            self.texts.append(x.text)
            return
        parts = self._chunks.setdefault(x.id, [])
        parts.append(x.text)
        if len(x.text) < 50:
            self.texts.append("".join(parts))
            del self._chunks[x.id]

    def wait_text(self, needle: str, timeout_s: float = 2.0) -> str | None:
        end = time.monotonic() + timeout_s
        while True:
            hit = [t for t in self.texts if needle in t]
            if hit:
                return hit[-1]
            if time.monotonic() >= end:
                return None
            self.recv(0.05)

    def wait(self, pred, timeout_s: float):
        end = time.monotonic() + timeout_s
        while time.monotonic() < end:
            for msg in self.recv(0.05):
                if pred(msg):
                    return msg
        return None

    def send(self, msg) -> None:
        assert self.vehicle is not None, "no vehicle heard yet"
        self.sock.sendto(msg.pack(self.mav), self.vehicle)

    def send_raw(self, data: bytes) -> None:
        self.sock.sendto(data, self.vehicle)

    def heartbeat(self) -> None:
        self.send(m.MAVLink_heartbeat_message(m.MAV_TYPE_GCS, m.MAV_AUTOPILOT_INVALID, 0, 0, 0, 3))

    def command(self, cmd: int, *params: float, target: int = 1, timeout_s: float = 1.0):
        """Send COMMAND_LONG; return (list of ACKs for it within timeout_s, first ACK latency [s])."""
        p = list(params) + [math.nan] * (7 - len(params))
        t0 = time.monotonic()
        self.send(m.MAVLink_command_long_message(target, 1, cmd, 0, *p))
        acks, first = [], None
        end = t0 + timeout_s
        while time.monotonic() < end:
            for msg in self.recv(0.02):
                if msg.get_type() == "COMMAND_ACK" and msg.command == cmd:
                    acks.append(msg)
                    if first is None:
                        first = time.monotonic() - t0
        return acks, first

    def set_param(self, name: str, value: float, ptype: int = m.MAV_PARAM_TYPE_REAL32):
        self.send(m.MAVLink_param_set_message(1, 1, name.encode(), value, ptype))
        return self.wait(lambda x: x.get_type() == "PARAM_VALUE" and x.param_id == name, 2.0)

    def upload_plan(self, items: list, mission_type: int = 0, stop_after: int | None = None,
                    timeout_s: float = 8.0):
        """Upload MISSION_ITEM_INT messages (their seq and mission_type set here) as a ground station does: COUNT,
        then answer each MISSION_REQUEST_INT. ``stop_after``: go silent after that many items (a cut-off upload).
        Returns the final MISSION_ACK, or None when none came."""
        for k, it in enumerate(items):
            it.seq, it.mission_type, it.target_system, it.target_component = k, mission_type, 1, 1
        self.send(m.MAVLink_mission_count_message(1, 1, len(items), mission_type))
        sent, end = 0, time.monotonic() + timeout_s
        while time.monotonic() < end:
            for x in self.recv(0.05):
                if x.get_type() == "MISSION_ACK" and x.mission_type == mission_type:
                    return x
                if x.get_type() in ("MISSION_REQUEST_INT", "MISSION_REQUEST") and x.mission_type == mission_type:
                    if stop_after is not None and sent >= stop_after:
                        continue
                    self.send(items[x.seq])
                    sent = max(sent, x.seq + 1)
        return None

    def download_plan(self, mission_type: int = 0, timeout_s: float = 5.0) -> list | None:
        """MISSION_REQUEST_LIST, then each item by MISSION_REQUEST_INT; the items, or None on a timeout."""
        self.send(m.MAVLink_mission_request_list_message(1, 1, mission_type))
        count = self.wait(lambda x: x.get_type() == "MISSION_COUNT" and x.mission_type == mission_type, timeout_s)
        if count is None:
            return None
        items = []
        for seq in range(count.count):
            self.send(m.MAVLink_mission_request_int_message(1, 1, seq, mission_type))
            it = self.wait(lambda x: x.get_type() == "MISSION_ITEM_INT" and x.seq == seq, timeout_s)
            if it is None:
                return None
            items.append(it)
        self.send(m.MAVLink_mission_ack_message(1, 1, m.MAV_MISSION_ACCEPTED, mission_type))
        return items

    def close(self) -> None:
        self.sock.close()
