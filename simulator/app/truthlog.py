"""Truth logs (I/O shell): ``truth.csv``, one row per truth sample, line-buffered so a killed process loses at most
the row being written; and ``truth.ulg``, the same truth as ULog with PX4's ground-truth topic names
(``simulator/truth_topics.py``), written from a background thread by ``ulogio.writer.ULogWriter`` so that the
estimate and truth load together in the drone ecosystem's log tools."""
from __future__ import annotations

from pathlib import Path

from ulogio.writer import ULogWriter

from simulator import truth_topics
from simulator.dynamics import TruthState

COLUMNS = ("time_us,pos_n,pos_e,pos_d,vel_n,vel_e,vel_d,q_w,q_x,q_y,q_z,omega_x,omega_y,omega_z,"
           "rotor1,rotor2,rotor3,tilt,on_ground,crashed,armed")


class TruthLog:
    def __init__(self, path: Path, ulog_path: Path | None = None, home: tuple[float, float, float] = (0, 0, 0),
                 info: dict | None = None) -> None:
        path.parent.mkdir(parents=True, exist_ok=True)
        self._f = open(path, "w", buffering=1)  # line-buffered: each row reaches the OS at once
        self._f.write(COLUMNS + "\n")
        self.home = home
        self.ulog = ULogWriter(ulog_path, truth_topics.TOPICS, {"sys_name": "trirotor-sitl simulator",
                                                                 "ver_hw": "SITL", **(info or {})}) \
            if ulog_path is not None else None

    def write(self, t: TruthState, armed: bool, torque_frd=(0.0, 0.0, 0.0), wind_ned=(0.0, 0.0, 0.0)) -> None:
        vals = (*t.pos_ned, *t.vel_ned, *t.q_ned_frd, *t.omega_frd, *t.rotor_speed, t.tilt)
        self._f.write(f"{t.time_us}," + ",".join(f"{v:.6g}" for v in vals)
                      + f",{int(t.on_ground)},{int(t.crashed)},{int(armed)}\n")
        if self.ulog is not None:
            self.ulog.write_many(truth_topics.records(t, self.home, torque_frd, wind_ned, armed))

    def event(self, time_us: int, text: str) -> None:
        self._f.write(f"# {time_us} {text}\n")
        if self.ulog is not None:
            self.ulog.log_text(6, time_us, text)

    def close(self) -> None:
        self._f.close()
        if self.ulog is not None:
            self.ulog.close()
