"""The autopilot's flight log: estimate, setpoints, outputs and mode as CSV rows, line-buffered so a crash or a
kill loses at most the row being written."""
from __future__ import annotations

from pathlib import Path

COLUMNS = ("time_us,pos_n,pos_e,pos_d,vel_n,vel_e,vel_d,q_w,q_x,q_y,q_z,roll,pitch,yaw,sp_n,sp_e,sp_d,sp_yaw,"
           "roll_ref,pitch_ref,rotor1,rotor2,rotor3,tilt,thrust,d_hat_x,d_hat_y,d_hat_z,armed,mode,health_ok")


class FlightLog:
    def __init__(self, path: Path) -> None:
        path.parent.mkdir(parents=True, exist_ok=True)
        self._f = open(path, "w", buffering=1)
        self._f.write(COLUMNS + "\n")

    def write(self, time_us: int, values: tuple[float, ...], armed: bool, mode: str, health_ok: bool) -> None:
        self._f.write(f"{time_us}," + ",".join(f"{v:.6g}" for v in values)
                      + f",{int(armed)},{mode},{int(health_ok)}\n")

    def event(self, time_us: int, text: str) -> None:
        self._f.write(f"# {time_us} {text}\n")

    def close(self) -> None:
        self._f.close()
