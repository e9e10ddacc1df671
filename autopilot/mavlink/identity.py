"""How the vehicle presents itself on MAVLink: its ids and its autopilot identity (the modes' encoding is in
``mavlink/modes.py``)."""
from __future__ import annotations

from autopilot.core.params import INT32, ParamDef

PARAMS = [
    ParamDef("MAV_SYS_ID", 1, 1, 250, "", "MAVLink system id of this vehicle", INT32, in_flight=False),
    ParamDef("MAV_COMP_ID", 1, 1, 254, "", "MAVLink component id of the autopilot", INT32, in_flight=False),
    ParamDef("MAV_TYPE", 15, 15, 15, "", "MAVLink vehicle type: 15 tricopter (PX4's name; read by Flight Review and "
             "pyulog to know the vehicle; fixed)", INT32, in_flight=False),
    ParamDef("MAV_IDENTITY", 1, 0, 1, "", "HEARTBEAT autopilot: 1 PX4 (PX4's mode encoding; ground stations know "
             "the modes by name), 0 GENERIC (ArduCopter's mode numbers, for MAVProxy and other ArduPilot-minded "
             "clients)", INT32, in_flight=False),
    ParamDef("MAV_HASH_CHK_EN", 1, 0, 1, "", "Parameter hash check: a ground station whose cache matches "
             "_HASH_CHECK stops the parameter dump (QGroundControl's cache); 0 always sends every parameter",
             INT32),
]
