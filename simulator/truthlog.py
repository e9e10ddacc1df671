"""Truth log: one CSV row per truth sample, line-buffered so a killed process loses at most the row being written."""
from __future__ import annotations

from pathlib import Path

from simulator.dynamics import TruthState

COLUMNS = ("time_us,pos_n,pos_e,pos_d,vel_n,vel_e,vel_d,q_w,q_x,q_y,q_z,omega_x,omega_y,omega_z,"
           "rotor1,rotor2,rotor3,tilt,on_ground,crashed,armed")


class TruthLog:
    def __init__(self, path: Path) -> None:
        path.parent.mkdir(parents=True, exist_ok=True)
        self._f = open(path, "w", buffering=1)  # line-buffered: each row reaches the OS at once
        self._f.write(COLUMNS + "\n")

    def write(self, t: TruthState, armed: bool) -> None:
        vals = (*t.pos_ned, *t.vel_ned, *t.q_ned_frd, *t.omega_frd, *t.rotor_speed, t.tilt)
        self._f.write(f"{t.time_us}," + ",".join(f"{v:.6g}" for v in vals)
                      + f",{int(t.on_ground)},{int(t.crashed)},{int(armed)}\n")

    def event(self, time_us: int, text: str) -> None:
        self._f.write(f"# {time_us} {text}\n")

    def close(self) -> None:
        self._f.close()
