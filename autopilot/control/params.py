"""Parameters of the flight-control library, declared once, and the gain sets built from them."""
from __future__ import annotations

import math
from typing import Mapping

from autopilot.control.gains import (AltitudeGains, BksGains, CascadeGains, GainError, NdoGains, PidGains,
                                     PositionGains)
from autopilot.core.params import INT32, ParamDef

PARAMS = [  # ATT_CTRL, which selects the law, is declared with the controller table (registry.py)
    ParamDef("ATT_OMEGA_N", 6.0, 0.5, 30.0, "rad/s", "Attitude PID natural frequency (pole placement, docs/model.md §6.5)"),
    ParamDef("ATT_ZETA", 1.0, 0.2, 3.0, "", "Attitude PID damping ratio"),
    ParamDef("ATT_P_I", 2.0, 0.0, 20.0, "rad/s", "Attitude PID integral pole"),
    ParamDef("ATT_REF_2DOF", 1, 0, 1, "", "Attitude PID reference shaping: 1 = references follow the designed "
             "ATT_OMEGA_N/ATT_ZETA response (no overshoot from the integral zero), 0 = the paper's PID on the error "
             "(docs/model.md §6.5)", INT32),
    ParamDef("ATT_I_LIM", 40.0, 0.0, 200.0, "rad/s^2", "Attitude integral clamp |K_I int e|"),
    ParamDef("NDO_L_ROLL", 25.0, 1.0, 200.0, "rad/s", "NDO gain, roll (>= 3 ATT_OMEGA_N, <= 1/tau_m)"),
    ParamDef("NDO_L_PITCH", 25.0, 1.0, 200.0, "rad/s", "NDO gain, pitch"),
    ParamDef("NDO_L_YAW", 25.0, 1.0, 200.0, "rad/s", "NDO gain, yaw"),
    ParamDef("BKS_C1", 5.0, 0.1, 50.0, "1/s", "Backstepping gain c1"),
    ParamDef("BKS_C2", 7.0, 0.1, 50.0, "1/s", "Backstepping gain c2"),
    ParamDef("CAS_K_ATT", 5.0, 0.1, 30.0, "1/s", "Cascade attitude P gain"),
    ParamDef("CAS_K_RATE", 15.0, 0.1, 100.0, "1/s", "Cascade rate P gain"),
    ParamDef("CAS_KI_RATE", 20.0, 0.0, 200.0, "1/s^2", "Cascade rate I gain"),
    ParamDef("ALT_KP", 4.0, 0.1, 50.0, "1/s^2", "Altitude PD proportional gain (docs/model.md §6.3)"),
    ParamDef("ALT_KD", 4.0, 0.1, 50.0, "1/s", "Altitude PD derivative gain"),
    ParamDef("ALT_ACC_LIM", 0.5, 0.05, 1.0, "g", "Altitude loop acceleration limit, fraction of g"),
    ParamDef("POS_K", 1.0, 0.0, 10.0, "1/s", "Position error to velocity demand (docs/model.md §6.2)"),
    ParamDef("POS_V_MAX", 2.0, 0.1, 10.0, "m/s", "Limit on the position-error part of the velocity demand"),
    ParamDef("VEL_KP", 2.5, 0.1, 20.0, "1/s", "Velocity error to acceleration gain"),
    ParamDef("VEL_KD", 0.2, 0.0, 5.0, "", "Velocity loop acceleration damping"),
    # POS_TILT_MAX (retired, never reused) was the tilt limit: MPC_TILTMAX_AIR replaces it
    ParamDef("MPC_TILTMAX_AIR", 45.0, 20.0, 89.0, "deg", "Tilt limit in the position and velocity modes: the whole "
             "tilt, trim roll included, as PX4's (the paper's scenario limits 20 about trim)"),
    ParamDef("MPC_XY_VEL_MAX", 12.0, 0.5, 20.0, "m/s", "Limit on the whole horizontal velocity demand"),
    ParamDef("MPC_Z_VEL_I_ACC", 2.0, 0.0, 3.0, "1/s^2", "Climb-rate error integral gain (PX4's name and default: "
             "removes the steady climb-rate error that drag and thrust-model errors leave; the paper's PD has none)"),
    ParamDef("EKF2_MCOEF", 0.37, 0.0, 2.0, "1/s", "Linear drag per unit mass, a = −k v_air (PX4's momentum drag "
             "coefficient, default 0.15 for its x500): turns the velocity integral into the wind estimate of WIND_COV, "
             "and gives the altitude loop the drag a climb meets as feed-forward (k times the reference climb rate; "
             "0 leaves it to the climb-rate integral); 0.37 is this airframe's 0.3 N s/m over 0.81 kg"),
    ParamDef("MPC_XY_VEL_I_ACC", 2.0, 0.0, 5.0, "1/s^2", "Velocity-error integral gain, holds against wind (PX4's "
             "default is 0.4; this airframe's drag in a 5 m/s crosswind needs 2.0 to keep a 200 m leg within 1 m; "
             "the paper's law has none)"),
]

NAMES = frozenset(d.name for d in PARAMS)


def pid_gains(v: Mapping[str, float]) -> PidGains:
    return PidGains(omega_n=v["ATT_OMEGA_N"], zeta=v["ATT_ZETA"], p_i=v["ATT_P_I"], i_limit=v["ATT_I_LIM"],
                    ref_filter=bool(v["ATT_REF_2DOF"]))


def ndo_gains(v: Mapping[str, float]) -> NdoGains:
    return NdoGains(v["NDO_L_ROLL"], v["NDO_L_PITCH"], v["NDO_L_YAW"])


def bks_gains(v: Mapping[str, float]) -> BksGains:
    return BksGains(c1=v["BKS_C1"], c2=v["BKS_C2"])


def cascade_gains(v: Mapping[str, float]) -> CascadeGains:
    return CascadeGains(k_att=v["CAS_K_ATT"], k_rate=v["CAS_K_RATE"], ki_rate=v["CAS_KI_RATE"])


def altitude_gains(v: Mapping[str, float]) -> AltitudeGains:
    return AltitudeGains(kp=v["ALT_KP"], kd=v["ALT_KD"], accel_limit_g=v["ALT_ACC_LIM"], ki=v["MPC_Z_VEL_I_ACC"])


def drag_per_mass(v: Mapping[str, float]) -> float:
    """[1/s] the airframe's linear drag per unit mass (EKF2_MCOEF), the altitude loop's drag feed-forward."""
    return v["EKF2_MCOEF"]


def position_gains(v: Mapping[str, float]) -> PositionGains:
    return PositionGains(k_pos=v["POS_K"], v_max=v["POS_V_MAX"], kp_vel=v["VEL_KP"], kd_vel=v["VEL_KD"],
                         tilt_max=math.radians(v["MPC_TILTMAX_AIR"]), v_total_max=v["MPC_XY_VEL_MAX"],
                         ki_vel=v["MPC_XY_VEL_I_ACC"], tilt_whole=True)


def check(v: Mapping[str, float], tau_motor: float) -> None:
    """Raise GainError if the parameter set breaks a stability bound (used to refuse a PARAM_SET)."""
    pid = pid_gains(v)
    ndo_gains(v).check_rule(pid.omega_n, tau_motor)
    bks_gains(v)
    cascade_gains(v)
    altitude_gains(v)
    position_gains(v)


__all__ = ["NAMES", "PARAMS", "GainError", "check"]
