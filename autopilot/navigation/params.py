"""Navigation parameters, declared once, with PX4's names, units and defaults (docs/parameters.md).

Where this vehicle differs from a PX4 multicopter a description says so. ``NavParams`` is the typed view the
flight tasks read (SI units: degrees are converted here).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Mapping

from autopilot.core.params import INT32, ParamDef

PARAMS = [
    ParamDef("MPC_XY_CRUISE", 5.0, 0.5, 20.0, "m/s", "Horizontal speed in the auto modes (mission, RTL, goto)"),
    ParamDef("MPC_ACC_HOR", 3.0, 0.5, 10.0, "m/s^2", "Horizontal acceleration in the auto modes"),
    ParamDef("MPC_JERK_AUTO", 4.0, 0.5, 40.0, "m/s^3", "Jerk limit of the auto trajectories"),
    ParamDef("MPC_JERK_MAX", 8.0, 0.5, 500.0, "m/s^3", "Jerk limit of the stick trajectories in position mode"),
    ParamDef("MPC_Z_V_AUTO_UP", 3.0, 0.5, 8.0, "m/s", "Climb speed in the auto modes"),
    ParamDef("MPC_Z_V_AUTO_DN", 1.5, 0.3, 4.0, "m/s", "Descent speed in the auto modes"),
    ParamDef("MPC_ACC_UP_MAX", 4.0, 1.0, 10.0, "m/s^2", "Vertical acceleration limit, climbing"),
    ParamDef("MPC_ACC_DOWN_MAX", 3.0, 1.0, 10.0, "m/s^2", "Vertical acceleration limit, descending"),
    ParamDef("MPC_Z_VEL_MAX_UP", 3.0, 0.5, 8.0, "m/s", "Climb-rate limit (full stick, offboard)"),
    ParamDef("MPC_Z_VEL_MAX_DN", 1.5, 0.3, 4.0, "m/s", "Descent-rate limit (full stick, offboard)"),
    ParamDef("MPC_TKO_SPEED", 1.5, 0.3, 5.0, "m/s", "Takeoff climb rate"),
    ParamDef("MPC_LAND_SPEED", 0.7, 0.2, 2.0, "m/s", "Landing descent rate"),
    ParamDef("MPC_YAW_MODE", 0, 0, 5, "", "Heading in the auto modes: 0 towards the waypoint, 1 towards home, "
             "2 away from home, 3 along the trajectory, 4 towards the waypoint (yaw first), 5 fixed", INT32),
    ParamDef("MPC_YAWRAUTO_MAX", 60.0, 5.0, 360.0, "deg/s", "Heading-rate limit in the auto modes"),
    ParamDef("MPC_VEL_MANUAL", 10.0, 1.0, 20.0, "m/s", "Horizontal speed at full stick in position mode"),
    ParamDef("MPC_MAN_TILT_MAX", 35.0, 5.0, 60.0, "deg", "Tilt at full stick in stabilized and altitude modes"),
    ParamDef("MPC_MAN_Y_MAX", 150.0, 10.0, 400.0, "deg/s", "Heading rate at full yaw stick"),
    ParamDef("MAN_DEADZONE", 0.1, 0.0, 0.5, "", "Stick deadzone in the position and altitude modes"),
    ParamDef("MPC_THR_HOVER", 0.5, 0.1, 0.9, "", "Collective thrust (0..1 of the zero-moment maximum) that hovers: "
             "the thrust stick's centre in stabilized mode; this vehicle's true hover is 0.50"),
    ParamDef("MPC_MANTHR_MIN", 0.08, 0.0, 0.3, "", "Minimum collective thrust in stabilized mode"),
    ParamDef("MPC_XY_TRAJ_P", 0.5, 0.1, 1.0, "", "Fraction of MPC_ACC_HOR allowed as centripetal acceleration "
             "through a fly-through waypoint (PX4's name and default; it sets the speed in a turn)"),
    ParamDef("NAV_ACC_RAD", 10.0, 0.05, 200.0, "m", "Default horizontal acceptance radius of a waypoint"),
    ParamDef("NAV_MC_ALT_RAD", 0.8, 0.05, 200.0, "m", "Vertical acceptance radius of a waypoint"),
    ParamDef("MIS_TAKEOFF_ALT", 2.5, 0.2, 100.0, "m", "Takeoff altitude above home when NAV_TAKEOFF gives none"),
    ParamDef("RTL_RETURN_ALT", 60.0, 0.0, 1000.0, "m", "Return altitude above the destination (cone-limited)"),
    ParamDef("RTL_DESCEND_ALT", 30.0, 1.0, 1000.0, "m", "Altitude above the destination to descend to before "
             "landing"),
    ParamDef("RTL_LAND_DELAY", 0.0, -1.0, 300.0, "s", "Hover at RTL_DESCEND_ALT before landing (-1: never land)"),
    ParamDef("RTL_CONE_ANG", 45, 0, 90, "deg", "Half-angle of the return cone (0: always RTL_RETURN_ALT)", INT32),
    ParamDef("RTL_MIN_DIST", 10.0, 0.5, 100.0, "m", "Closer to the destination than this, return at the current "
             "altitude"),
    ParamDef("RTL_TYPE", 0, 0, 6, "", "Return destination: 0 closest of home and rally points, 1 a rally point "
             "before home, 3 as 0 (no mission landings here), 5 rally points only, 6 home if the battery allows, "
             "else a rally point (2, 4: mission-path returns, not built: refused)", INT32),
    ParamDef("RTL_APPR_FORCE", 0, 0, 0, "", "Return only to points with a landing approach (PX4: fixed-wing "
             "approaches of rally points, none here: only 0)", INT32),
    ParamDef("RTL_TIME_FACTOR", 1.1, 1.0, 2.0, "", "Return time estimate safety factor (RTL_TYPE 6)"),
    ParamDef("RTL_TIME_MARGIN", 100, 0, 3600, "s", "Return time estimate safety margin (RTL_TYPE 6)", INT32),
    ParamDef("MC_ORBIT_RAD_MAX", 1000.0, 1.0, 10000.0, "m", "Largest orbit radius"),
    ParamDef("MC_ORBIT_YAW_MOD", 0, 0, 4, "", "Orbit heading: 0 front to centre, 1 hold initial heading, "
             "2 uncontrolled, 3 front tangent to the circle, 4 RC controlled", INT32),
    ParamDef("FLW_TGT_HT", 8.0, 8.0, 100.0, "m", "Follow-me height above the target"),
    ParamDef("FLW_TGT_DST", 8.0, 1.0, 100.0, "m", "Follow-me horizontal distance to the target"),
    ParamDef("FLW_TGT_FA", 180.0, -180.0, 180.0, "deg", "Follow-me angle, 0 in front of the target's course, "
             "clockwise"),
    ParamDef("FLW_TGT_RS", 0.1, 0.0, 1.0, "", "Follow-me responsiveness: lower is more responsive"),
    ParamDef("FLW_TGT_ALT_M", 0, 0, 2, "", "Follow-me altitude mode: 0 constant above home, 1 terrain (as 0 "
             "here: no terrain data), 2 the target's GPS altitude", INT32),
    ParamDef("FLW_TGT_MAX_VEL", 5.0, 0.0, 20.0, "m/s", "Follow-me orbit speed when the follow angle changes"),
]


@dataclass(frozen=True, slots=True)
class NavParams:
    """The navigation parameters in SI units."""

    cruise: float = 5.0  # [m/s]
    acc_xy: float = 3.0  # [m/s²]
    jerk: float = 4.0  # [m/s³] auto trajectories
    jerk_manual: float = 8.0  # [m/s³] position-mode sticks
    v_up: float = 3.0  # [m/s] auto climb
    v_down: float = 1.5  # [m/s] auto descent
    acc_up: float = 4.0  # [m/s²]
    acc_down: float = 3.0  # [m/s²]
    v_up_max: float = 3.0  # [m/s] stick / offboard climb limit
    v_down_max: float = 1.5  # [m/s]
    takeoff_speed: float = 1.5  # [m/s]
    land_speed: float = 0.7  # [m/s]
    yaw_mode: int = 0
    yaw_rate_max: float = math.radians(60.0)  # [rad/s]
    vel_manual: float = 10.0  # [m/s]
    man_tilt_max: float = math.radians(35.0)  # [rad]
    man_yaw_rate_max: float = math.radians(150.0)  # [rad/s]
    deadzone: float = 0.1
    thr_hover: float = 0.5
    thr_min: float = 0.08
    acc_rad: float = 10.0  # [m]
    traj_p: float = 0.5  # MPC_XY_TRAJ_P
    alt_rad: float = 0.8  # [m]
    takeoff_alt: float = 2.5  # [m]
    rtl_return_alt: float = 60.0  # [m]
    rtl_descend_alt: float = 30.0  # [m]
    rtl_land_delay: float = 0.0  # [s]
    rtl_cone: float = math.radians(45.0)  # [rad]
    rtl_min_dist: float = 10.0  # [m]
    rtl_type: int = 0
    rtl_time_factor: float = 1.1
    rtl_time_margin: float = 100.0  # [s]
    orbit_r_max: float = 1000.0  # [m]
    orbit_yaw_mode: int = 0
    follow_height: float = 8.0  # [m]
    follow_dist: float = 8.0  # [m]
    follow_angle: float = math.pi  # [rad]
    follow_resp: float = 0.1
    follow_alt_mode: int = 0
    follow_max_vel: float = 5.0  # [m/s]


def nav_params(v: Mapping[str, float]) -> NavParams:
    return NavParams(
        cruise=v["MPC_XY_CRUISE"], acc_xy=v["MPC_ACC_HOR"], jerk=v["MPC_JERK_AUTO"], jerk_manual=v["MPC_JERK_MAX"], v_up=v["MPC_Z_V_AUTO_UP"],
        v_down=v["MPC_Z_V_AUTO_DN"], acc_up=v["MPC_ACC_UP_MAX"], acc_down=v["MPC_ACC_DOWN_MAX"],
        v_up_max=v["MPC_Z_VEL_MAX_UP"], v_down_max=v["MPC_Z_VEL_MAX_DN"], takeoff_speed=v["MPC_TKO_SPEED"],
        land_speed=v["MPC_LAND_SPEED"], yaw_mode=int(v["MPC_YAW_MODE"]),
        yaw_rate_max=math.radians(v["MPC_YAWRAUTO_MAX"]), vel_manual=v["MPC_VEL_MANUAL"],
        man_tilt_max=math.radians(v["MPC_MAN_TILT_MAX"]), man_yaw_rate_max=math.radians(v["MPC_MAN_Y_MAX"]),
        deadzone=v["MAN_DEADZONE"], thr_hover=v["MPC_THR_HOVER"], thr_min=v["MPC_MANTHR_MIN"],
        acc_rad=v["NAV_ACC_RAD"], traj_p=v["MPC_XY_TRAJ_P"], alt_rad=v["NAV_MC_ALT_RAD"], takeoff_alt=v["MIS_TAKEOFF_ALT"],
        rtl_return_alt=v["RTL_RETURN_ALT"], rtl_descend_alt=v["RTL_DESCEND_ALT"], rtl_land_delay=v["RTL_LAND_DELAY"],
        rtl_cone=math.radians(v["RTL_CONE_ANG"]), rtl_min_dist=v["RTL_MIN_DIST"],
        rtl_type=int(v["RTL_TYPE"]), rtl_time_factor=v["RTL_TIME_FACTOR"], rtl_time_margin=v["RTL_TIME_MARGIN"],
        orbit_r_max=v["MC_ORBIT_RAD_MAX"],
        orbit_yaw_mode=int(v["MC_ORBIT_YAW_MOD"]), follow_height=v["FLW_TGT_HT"], follow_dist=v["FLW_TGT_DST"],
        follow_angle=math.radians(v["FLW_TGT_FA"]), follow_resp=v["FLW_TGT_RS"],
        follow_alt_mode=int(v["FLW_TGT_ALT_M"]), follow_max_vel=v["FLW_TGT_MAX_VEL"])


NOT_BUILT_RTL_TYPES = {2: "mission path to landing, else reverse home", 4: "mission path, closest of landing or home"}


def check_rtl_type(value: float) -> None:
    """RTL_TYPE values PX4 has and this vehicle does not fly (ValueError with the reason)."""
    why = NOT_BUILT_RTL_TYPES.get(int(value))
    if why is not None:
        raise ValueError(f"return type {int(value)} ({why}) is not built here; use 0, 1, 3, 5 or 6")
