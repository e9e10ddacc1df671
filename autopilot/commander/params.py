"""Commander parameters (arming, takeoff/land, land detector, failsafes), declared once."""
from __future__ import annotations

from autopilot.commander.commander import CommanderParams
from autopilot.core.params import INT32, ParamDef

PARAMS = [
    ParamDef("MIS_TAKEOFF_ALT", 1.0, 0.2, 20.0, "m", "Takeoff altitude when NAV_TAKEOFF gives none (NaN)"),
    ParamDef("MPC_TKO_SPEED", 0.8, 0.1, 3.0, "m/s", "Takeoff climb rate"),
    ParamDef("MPC_LAND_SPEED", 0.5, 0.1, 2.0, "m/s", "Landing descent rate"),
    ParamDef("COM_DISARM_LAND", 1.5, 0.0, 20.0, "s", "Auto-disarm delay after touchdown (must exceed LNDMC_TRIG_TIME)"),
    ParamDef("COM_DISARM_PRFLT", 10.0, 1.0, 60.0, "s", "Auto-disarm if armed and no takeoff within this"),
    ParamDef("LNDMC_TRIG_TIME", 1.0, 0.1, 5.0, "s", "Land detector: low and slow for this long"),
    ParamDef("LNDMC_Z_VEL_MAX", 0.15, 0.05, 1.0, "m/s", "Land detector: vertical speed limit"),
    ParamDef("GF_MAX_VER_DIST", 10.0, 1.0, 120.0, "m", "Altitude limit (takeoff above it is refused; geofence)"),
    ParamDef("COM_ARM_BAT_MIN", 0.2, 0.0, 0.9, "", "Battery remaining below which arming is refused"),
    ParamDef("COM_ARM_WO_GPS", 0, 0, 1, "", "Allow arming without a GPS fix (1) or not (0)", INT32),
    ParamDef("COM_OF_LOSS_T", 1.0, 0.2, 10.0, "s", "Offboard setpoint stream timeout"),
    ParamDef("COM_IDLE_FRAC", 0.15, 0.0, 0.4, "", "Rotor idle speed when armed on the ground, fraction of max"),
]


def commander_params(v: dict[str, float]) -> CommanderParams:
    return CommanderParams(climb_rate=v["MPC_TKO_SPEED"], descent_rate=v["MPC_LAND_SPEED"],
                           takeoff_alt=v["MIS_TAKEOFF_ALT"], disarm_after_land_s=v["COM_DISARM_LAND"],
                           disarm_no_takeoff_s=v["COM_DISARM_PRFLT"], land_time_s=v["LNDMC_TRIG_TIME"],
                           land_speed=v["LNDMC_Z_VEL_MAX"], idle_fraction=v["COM_IDLE_FRAC"])
