"""Fault injection in the simulator (pure state), in the spirit of PX4's unit × failure-type matrix
(MAV_CMD_INJECT_FAILURE) and ArduPilot's SIM_* parameters.

Faults are set from the command line (``--fault UNIT:TYPE[:INSTANCE]@T``, T in simulated seconds) or at run time
by MAV_CMD_INJECT_FAILURE, which the autopilot forwards over the HIL link (gated by its SYS_FAILURE_EN parameter).

| unit (MAVLink FAILURE_UNIT) | type | effect |
|---|---|---|
| gyro / accel (0 / 1) | off | HIL_SENSOR stops (the IMU stream is the HIL link's clock) |
| gyro / accel | stuck | HIL_SENSOR keeps coming, with the values frozen |
| gyro / accel | garbage | IMU fields become NaN |
| mag (2) / baro (3) | off | that group is no longer flagged in fields_updated |
| mag / baro | stuck | that group keeps coming, with the values frozen at the last sample |
| gps (4) | off | no HIL_GPS |
| gps | wrong | the fix jumps ``GPS_GLITCH_M`` north |
| battery (100) | wrong / off | the pack degrades: +0.5 Ω internal resistance and 20× drain |
| motor (101), instance 1..3 (0 all) | off | that rotor produces no thrust (another instance is refused) |
| servo (102) | stuck | the tail tilt stays where it is |
| mavlink_signal (105) | intermittent | 10 % of HIL datagrams are dropped (both ways) |
| any | ok | clears the unit's faults |
"""
# trirotor-native: compile  (the per-step path: compiled with mypyc, docs/performance.md)
from __future__ import annotations

from dataclasses import dataclass, field

UNIT_GYRO, UNIT_ACCEL, UNIT_MAG, UNIT_BARO, UNIT_GPS = 0, 1, 2, 3, 4
UNIT_BATTERY, UNIT_MOTOR, UNIT_SERVO, UNIT_MAVLINK = 100, 101, 102, 105
TYPE_OK, TYPE_OFF, TYPE_STUCK, TYPE_GARBAGE, TYPE_WRONG, TYPE_INTERMITTENT = 0, 1, 2, 3, 4, 7
UNIT_NAMES = {"gyro": UNIT_GYRO, "accel": UNIT_ACCEL, "mag": UNIT_MAG, "baro": UNIT_BARO, "gps": UNIT_GPS,
              "battery": UNIT_BATTERY, "motor": UNIT_MOTOR, "servo": UNIT_SERVO, "mavlink": UNIT_MAVLINK}
TYPE_NAMES = {"ok": TYPE_OK, "off": TYPE_OFF, "stuck": TYPE_STUCK, "garbage": TYPE_GARBAGE, "wrong": TYPE_WRONG,
              "intermittent": TYPE_INTERMITTENT}
GPS_GLITCH_M = 30.0


@dataclass
class FaultState:
    imu_off: bool = False
    imu_stuck: bool = False
    imu_garbage: bool = False
    mag_off: bool = False
    mag_stuck: bool = False
    baro_off: bool = False
    baro_stuck: bool = False
    gps_off: bool = False
    gps_glitch_m: float = 0.0
    battery_degraded: bool = False
    motors_off: set[int] = field(default_factory=set)  # rotor indices 0..2
    servo_stuck: bool = False
    hil_drop: float = 0.0  # share of HIL datagrams dropped

    def apply(self, unit: int, ftype: int, instance: int = 0) -> str:
        """Set or clear one fault; returns a description, or raises ValueError for an unsupported pair."""
        ok = ftype == TYPE_OK
        if unit in (UNIT_GYRO, UNIT_ACCEL):
            if ftype not in (TYPE_OK, TYPE_OFF, TYPE_STUCK, TYPE_GARBAGE):
                raise ValueError(f"imu fault type {ftype} not supported")
            self.imu_off, self.imu_stuck, self.imu_garbage = ftype == TYPE_OFF, ftype == TYPE_STUCK, ftype == TYPE_GARBAGE
        elif unit == UNIT_MAG and ftype in (TYPE_OK, TYPE_OFF, TYPE_STUCK):
            self.mag_off, self.mag_stuck = ftype == TYPE_OFF, ftype == TYPE_STUCK
        elif unit == UNIT_BARO and ftype in (TYPE_OK, TYPE_OFF, TYPE_STUCK):
            self.baro_off, self.baro_stuck = ftype == TYPE_OFF, ftype == TYPE_STUCK
        elif unit == UNIT_GPS and ftype in (TYPE_OK, TYPE_OFF, TYPE_WRONG):
            self.gps_off = ftype == TYPE_OFF
            self.gps_glitch_m = GPS_GLITCH_M if ftype == TYPE_WRONG else 0.0
        elif unit == UNIT_BATTERY and ftype in (TYPE_OK, TYPE_OFF, TYPE_WRONG):
            self.battery_degraded = not ok
        elif unit == UNIT_MOTOR and ftype in (TYPE_OK, TYPE_OFF):
            if not 0 <= instance <= 3:
                raise ValueError(f"motor {instance} does not exist (1 tail, 2 front left, 3 front right, 0 all)")
            which = {instance - 1} if instance else {0, 1, 2}
            self.motors_off = (self.motors_off - which) if ok else (self.motors_off | which)
        elif unit == UNIT_SERVO and ftype in (TYPE_OK, TYPE_STUCK, TYPE_OFF):
            self.servo_stuck = not ok
        elif unit == UNIT_MAVLINK and ftype in (TYPE_OK, TYPE_INTERMITTENT):
            self.hil_drop = 0.0 if ok else 0.1
        else:
            raise ValueError(f"failure unit {unit} / type {ftype} not supported")
        return f"fault unit {unit} type {ftype} instance {instance}"


def parse_fault_spec(spec: str) -> tuple[float, int, int, int]:
    """'motor:off:1@12.5' → (12.5 s, unit, type, instance)."""
    what, _, at = spec.partition("@")
    parts = what.split(":")
    if len(parts) not in (2, 3) or parts[0] not in UNIT_NAMES or parts[1] not in TYPE_NAMES:
        raise ValueError(f"--fault {spec!r}: expected UNIT:TYPE[:INSTANCE]@SECONDS with UNIT in "
                         f"{sorted(UNIT_NAMES)} and TYPE in {sorted(TYPE_NAMES)}")
    t = float(at) if at else 0.0
    return t, UNIT_NAMES[parts[0]], TYPE_NAMES[parts[1]], int(parts[2]) if len(parts) == 3 else 0
