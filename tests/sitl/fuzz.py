"""Malformed-datagram generator for the fuzz tests (the classes of docs/mavlink.md §9). Seeded; no I/O."""
from __future__ import annotations

import random
import struct

from pymavlink.dialects.v20 import common as m

# Messages that command or configure the vehicle are left out of the "valid CRC, random payload" class: a fuzzer
# must not be able to fly the vehicle by accident (they are covered by their own tests with real validation).
COMMANDING = {"COMMAND_LONG", "COMMAND_INT", "SET_MODE", "PARAM_SET", "PARAM_REQUEST_LIST", "PARAM_REQUEST_READ",
              "SET_POSITION_TARGET_LOCAL_NED", "SET_POSITION_TARGET_GLOBAL_INT", "SET_ATTITUDE_TARGET",
              "MANUAL_CONTROL", "RC_CHANNELS_OVERRIDE", "MISSION_ITEM", "MISSION_ITEM_INT", "MISSION_COUNT",
              "MISSION_CLEAR_ALL", "MISSION_SET_CURRENT", "SET_HOME_POSITION", "SET_GPS_GLOBAL_ORIGIN",
              "HIL_SENSOR", "HIL_GPS", "HIL_STATE_QUATERNION", "HIL_ACTUATOR_CONTROLS", "SETUP_SIGNING",
              "COMMAND_ACK", "FILE_TRANSFER_PROTOCOL", "SERIAL_CONTROL", "V2_EXTENSION", "HEARTBEAT",
              "BATTERY_STATUS", "PARAM_EXT_SET", "COMMAND_CANCEL", "LOG_ERASE", "LOG_REQUEST_DATA", "GPS_INJECT_DATA",
              "GPS_RTCM_DATA", "SET_ACTUATOR_CONTROL_TARGET"}
CLASSES = ("random", "bitflip", "truncated", "bad_length", "incompat_flags", "lone_start", "mavlink1", "random_payload",
           "mission")
# the mission protocol's messages, sent to the vehicle with random fields (the "mission" class): counts of 0 to
# 65535, unknown plan types, items with NaN / out-of-range values and random sequence numbers, stray requests and
# acknowledgements. A random exchange cannot complete an upload of more than one item, and the single-item plans it
# might complete are validated like any other.
MISSION = ("MISSION_COUNT", "MISSION_ITEM_INT", "MISSION_ITEM", "MISSION_REQUEST_INT", "MISSION_REQUEST",
           "MISSION_REQUEST_LIST", "MISSION_ACK", "MISSION_SET_CURRENT")


def _random_value(rng: random.Random, fmt: str):
    if fmt in "fd":
        return rng.choice([rng.uniform(-1e6, 1e6), float("nan"), float("inf"), -float("inf"), 0.0, 1e38])
    if fmt == "c":
        return bytes([rng.randrange(32, 127)])
    bits = struct.calcsize(fmt) * 8
    lo, hi = (0, 2 ** bits - 1) if fmt.isupper() or fmt == "B" else (-(2 ** (bits - 1)), 2 ** (bits - 1) - 1)
    return rng.randint(lo, hi)


class Fuzzer:
    def __init__(self, seed: int) -> None:
        self.rng = random.Random(seed)
        self.mav = m.MAVLink(None, srcSystem=self.rng.randrange(1, 255), srcComponent=1)
        self.mav1 = m.MAVLink(None, srcSystem=200, srcComponent=1)
        self.msg_classes = [c for c in m.mavlink_map.values() if c.msgname not in COMMANDING]
        self.valid = [self._valid_frame() for _ in range(64)]

    def _random_message(self, cls=None):
        """A message of a random non-commanding type (or of ``cls``) with random field values (NaN, inf and extremes
        included)."""
        cls = cls or self.rng.choice(self.msg_classes)
        lengths = dict(zip(cls.ordered_fieldnames, cls.array_lengths))
        values = []
        for name, t in zip(cls.fieldnames, cls.fieldtypes):
            code = {"float": "f", "double": "d", "char": "c", "int8_t": "b", "uint8_t": "B", "int16_t": "h",
                    "uint16_t": "H", "int32_t": "i", "uint32_t": "I", "int64_t": "q", "uint64_t": "Q",
                    "uint8_t_mavlink_version": "B"}[t]
            n = lengths.get(name, 0)
            if t == "char":
                values.append(bytes(self.rng.randrange(32, 127) for _ in range(max(n, 1))))
            elif n:
                values.append([_random_value(self.rng, code) for _ in range(n)])
            else:
                values.append(_random_value(self.rng, code))
        return cls(*values)

    def _valid_frame(self) -> bytes:
        for _ in range(20):
            try:
                return self._random_message().pack(self.mav)
            except Exception:
                continue
        return m.MAVLink_system_time_message(1, 2).pack(self.mav)

    def datagram(self, kind: str) -> bytes:
        r = self.rng
        if kind == "random":
            return bytes(r.getrandbits(8) for _ in range(r.randrange(1, 300)))
        if kind == "bitflip":
            f = bytearray(r.choice(self.valid))
            i = r.randrange(len(f))
            f[i] ^= 1 << r.randrange(8)
            return bytes(f)
        if kind == "truncated":
            f = r.choice(self.valid)
            return f[:r.randrange(1, len(f))]
        if kind == "bad_length":
            f = bytearray(r.choice(self.valid))
            f[1] = r.choice([0, 255, (f[1] + r.randrange(1, 255)) % 256])
            return bytes(f)
        if kind == "incompat_flags":
            f = bytearray(r.choice(self.valid))
            f[2] = r.choice([0x02, 0x04, 0x80, 0xFE])
            return bytes(f)
        if kind == "lone_start":
            return r.choice([b"\xfd", b"\xfe", b"\xfd" * r.randrange(2, 40), b"\xfe\xfd\xfe"])
        if kind == "mavlink1":
            try:
                return self._random_message().pack(self.mav1, force_mavlink1=True)
            except Exception:
                return b"\xfe\x09\x00\x01\x01\x00" + bytes(11)
        if kind == "random_payload":
            return self._valid_frame()
        if kind == "mission":
            cls = getattr(m, f"MAVLink_{r.choice(MISSION).lower()}_message")
            for _ in range(20):
                msg = self._random_message(cls)
                msg.target_system, msg.target_component = 1, r.choice([1, 0, 190])
                if hasattr(msg, "mission_type") and r.random() < 0.8:
                    msg.mission_type = r.choice([0, 1, 2, 255])
                try:
                    return msg.pack(self.mav)
                except Exception:
                    continue
            return m.MAVLink_mission_request_list_message(1, 1, 0).pack(self.mav)
        raise ValueError(kind)

    def next(self) -> tuple[str, bytes]:
        kind = CLASSES[self.rng.randrange(len(CLASSES))]
        return kind, self.datagram(kind)
