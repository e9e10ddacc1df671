"""The autopilot's CSV flight log (I/O): estimate, setpoints, outputs and mode as CSV rows, flushed every
FLUSH_ROWS rows (0.5 s of flight at 50 Hz) and at each event, so a crash or a kill loses at most that. Rows are
built from the vehicle's snapshot only. An existing file is appended to (a reboot continues the run's log, it
never truncates it). The ULog flight log
(``autopilot/logger/ulog_recorder.py``) is the one the drone ecosystem reads; this CSV serves this project's tests and
scripts."""
from __future__ import annotations

import math
from pathlib import Path

from autopilot.core.cycle import ActuatorCommand
from autopilot.core.rotation import euler_from_quat
from autopilot.vehicle.snapshot import VehicleSnapshot

COLUMNS = ("time_us,pos_n,pos_e,pos_d,vel_n,vel_e,vel_d,q_w,q_x,q_y,q_z,roll,pitch,yaw,sp_n,sp_e,sp_d,sp_yaw,"
           "roll_ref,pitch_ref,rotor1,rotor2,rotor3,tilt,thrust,d_hat_x,d_hat_y,d_hat_z,armed,mode,health_ok")
NAN3 = (math.nan,) * 3
FLUSH_ROWS = 25
_ROW = "%d," + ",".join(["%.6g"] * 27) + ",%d,%s,%d\n"  # one % for the whole row: ~3x cheaper than a join


class FlightLog:
    def __init__(self, path: Path) -> None:
        path.parent.mkdir(parents=True, exist_ok=True)
        fresh = not path.exists() or path.stat().st_size == 0
        self._f = open(path, "a")
        self._rows = 0
        if fresh:
            self._f.write(COLUMNS + "\n")

    def write(self, s: VehicleSnapshot, act: ActuatorCommand) -> None:
        """One row for the cycle that produced ``act`` (nothing before the first estimate)."""
        est = s.estimate
        if est is None:
            return
        sp, fo = s.setpoint, s.flight
        vals = (*est.pos_ned, *est.vel_ned, *est.q_ned_frd, *euler_from_quat(est.q_ned_frd),
                *(sp.pos_ned if sp else NAN3), sp.yaw if sp else math.nan,
                *(fo.eta_ref[:2] if fo else (math.nan, math.nan)), *act.rotor_speed_cmd, act.tilt_cmd,
                fo.allocation.thrust if fo else math.nan, *(fo.d_hat if fo else NAN3))
        self._f.write(_ROW % (act.time_us, *vals, act.armed, s.mode.value, est.health.all_ok))
        self._rows += 1
        if self._rows % FLUSH_ROWS == 0:
            self._f.flush()

    def event(self, time_us: int, text: str) -> None:
        self._f.write(f"# {time_us} {text}\n")
        self._f.flush()

    def close(self) -> None:
        self._f.close()
