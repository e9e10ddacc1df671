"""Commander parameters (arming, takeoff/land, land detector, failsafes), declared once."""
from __future__ import annotations

from typing import Mapping

from autopilot.commander.commander import CommanderParams
from autopilot.core.params import INT32, ParamDef

PARAMS = [
    ParamDef("COM_DISARM_LAND", 2.0, 0.0, 20.0, "s", "Auto-disarm delay after touchdown"),
    ParamDef("COM_DISARM_PRFLT", 10.0, 1.0, 60.0, "s", "Auto-disarm if armed and no takeoff within this"),
    ParamDef("LNDMC_TRIG_TIME", 1.0, 0.1, 5.0, "s", "Land detector: low and slow for this long"),
    ParamDef("LNDMC_Z_VEL_MAX", 0.25, 0.05, 1.0, "m/s", "Land detector: vertical speed limit (PX4 default; the "
             "estimate after a touchdown keeps ~0.1-0.15 m/s for a second: the impact clips the accelerometer)"),
    ParamDef("COM_ARM_BAT_MIN", 0.2, 0.0, 0.9, "", "Battery remaining below which arming is refused"),
    ParamDef("COM_JITTER_MAX", 1000.0, 0.0, 100_000.0, "us", "With --realtime: arming refused while the control "
             "loop's wake-up latency p99 over the last 10 s exceeds this; 0 disables the check"),
    ParamDef("COM_ARM_WO_GPS", 0, 0, 1, "", "Allow arming without a GPS fix (1) or not (0)", INT32),
    ParamDef("COM_OF_LOSS_T", 1.0, 0.2, 60.0, "s", "Offboard setpoint stream loss time"),
    ParamDef("COM_OBL_RC_ACT", 0, 0, 6, "", "Offboard loss action: 0 position, 1 altitude, 2 stabilized (these "
             "need sticks, else hold), 3 return, 4 land, 5 hold, 6 terminate", INT32),
    ParamDef("COM_MOT_TEST_EN", 1, 0, 1, "", "Motor and actuator tests (DO_MOTOR_TEST, ACTUATOR_TEST) allowed while "
             "disarmed on the ground (1) or refused (0)", INT32),
    ParamDef("COM_MAN_THR_MIN", -1.0, -1.0, 1.0, "", "In the air, switching into Stabilized (manual thrust) "
             "is refused while the throttle stick (-1 down, 0 centre, 1 up) is below this; -1 never refuses"),
    ParamDef("COM_FAIL_ACT_T", 0.0, 0.0, 0.0, "s", "Failsafe action delay: PX4 holds this long before a failsafe's "
             "Return or Land (its default 5 s); this vehicle acts at once, so only 0 is accepted"),
    ParamDef("COM_IDLE_FRAC", 0.15, 0.0, 0.4, "", "Rotor idle speed when armed on the ground, fraction of max"),
]


def commander_params(v: Mapping[str, float]) -> CommanderParams:
    return CommanderParams(disarm_after_land_s=v["COM_DISARM_LAND"], disarm_no_takeoff_s=v["COM_DISARM_PRFLT"],
                           idle_fraction=v["COM_IDLE_FRAC"])
