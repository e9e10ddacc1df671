"""The autopilot process: HIL link in, estimator → commander → flight controller → allocation, HIL actuators out.

Time is HIL_SENSOR ``time_usec`` (lockstep: the autopilot's clock stands still between sensor messages). Each
HIL_SENSOR is answered at once with the HIL_ACTUATOR_CONTROLS for that timestamp; a repeated timestamp (the
simulator resending after a lost reply) is answered from the cache without running the loop again. Each datagram
is parsed with fresh parser state; garbage and invalid messages are counted and dropped.
"""
from __future__ import annotations

import argparse
import json
import logging
import math
import select
import signal
import time
from collections import Counter
from pathlib import Path

from pymavlink.dialects.v20 import common as mavlink2

from autopilot.commander.commander import Commander, CommanderParams
from autopilot.commander.modes import Mode
from autopilot.control.flight import FlightController, VehicleStateEstimate
from autopilot.control.model import by_name
from autopilot.estimation import Estimator, EstimatorParams
from autopilot.estimation.geomag import declination_deg
from autopilot.flightlog import FlightLog
from autopilot.mavlink.hil_codec import HilDecoder, encode_actuators
from autopilot.mavlink.transport import open_transport

log = logging.getLogger("autopilot")


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="trirotor-autopilot", description="Trirotor NDO-PID autopilot (HIL MAVLink)")
    p.add_argument("--sim", default="udpin:127.0.0.1:14560", help="link to the simulator (connection string)")
    p.add_argument("--airframe", default="table1", help="vehicle model the controller assumes")
    p.add_argument("--controller", default="ndo_pid", choices=["ndo_pid", "pid", "ndo_bks", "cascade"])
    p.add_argument("--auto-takeoff", type=float, default=0.0, help="arm and take off to this altitude [m] once healthy")
    p.add_argument("--auto-land-after", type=float, default=0.0, help="land this many seconds after the takeoff")
    p.add_argument("--log-dir", default="", help="write flight.csv here")
    p.add_argument("--stats-file", default="", help="write loop statistics as JSON here at exit")
    p.add_argument("--no-lockstep-flag", action="store_true", help="do not set the lockstep flag in replies")
    p.add_argument("--cpu", type=int, default=-1)
    return p


class Autopilot:
    def __init__(self, args: argparse.Namespace) -> None:
        self.args = args
        self.model = by_name(args.airframe)
        self.sim = open_transport(args.sim)
        self.mav = mavlink2.MAVLink(None, srcSystem=1, srcComponent=1)
        self.decoder = HilDecoder()
        self._stream_parser = mavlink2.MAVLink(None)
        self._stream_parser.robust_parsing = True
        self.fc = FlightController(self.model, args.controller)
        self.commander = Commander(CommanderParams())
        self.estimator: Estimator | None = None
        self.pending_gps = None
        self.last_time_us = -1
        self.cached_reply: bytes | None = None
        self.stop = False
        self.counts: Counter[str] = Counter()
        self.loop_us: list[float] = []
        self.log = FlightLog(Path(args.log_dir) / "flight.csv") if args.log_dir else None
        self.takeoff_at_us: int | None = None
        self.log_every = 5  # 50 Hz at 250 Hz sensors
        self._n = 0

    # ------------------------------------------------------------------ receive
    def poll(self, timeout_s: float) -> None:
        r, _, _ = select.select([self.sim], [], [], timeout_s)
        if not r:
            return
        stream = self.sim.is_stream
        for data, src in self.sim.recv():
            if stream:  # a byte stream: one persistent parser, frames may span reads
                parser = self._stream_parser
            else:  # a datagram: fresh parser state, garbage costs at most this datagram
                parser = mavlink2.MAVLink(None)
                parser.robust_parsing = True
            try:
                msgs = parser.parse_buffer(data) or []
            except Exception:  # robust parsing should not raise; never let a datagram take the loop down
                self.counts["parse_exceptions"] += 1
                continue
            for m in msgs:
                if m.get_msgId() < 0:
                    self.counts["bad_data"] += 1
                    continue
                self.sim.accept_peer(src)
                self.handle(m)

    def handle(self, m) -> None:
        mid = m.get_msgId()
        if mid == mavlink2.MAVLINK_MSG_ID_HIL_SENSOR:
            self.on_sensor(m)
        elif mid == mavlink2.MAVLINK_MSG_ID_HIL_GPS:
            now = max(self.last_time_us, 0)
            s = self.decoder.gps(m, now)
            if s is not None:
                if self.estimator is None:
                    self.start_estimator(s.lat_deg, s.lon_deg, s.fix_type)
                if self.estimator is not None:
                    self.estimator.push_gps(s)
            self._log_first_drops()
        elif mid == mavlink2.MAVLINK_MSG_ID_HIL_STATE_QUATERNION:
            self.counts["truth_msgs"] += 1  # truth: for logs only, never the estimator
        else:
            self.counts[f"other_{m.get_type()}"] += 1

    def start_estimator(self, lat: float, lon: float, fix: int) -> None:
        if fix < 3:
            return
        decl = declination_deg(lat, lon)
        self.estimator = Estimator(EstimatorParams(mag_declination_deg=decl, gravity=self.model.gravity))
        log.info("estimator started at the first 3D fix (%.6f, %.6f), declination %.2f deg", lat, lon, decl)

    def _log_first_drops(self) -> None:
        for reason in self.decoder.first_drops:
            log.warning("dropping invalid HIL input: %s (first of its kind; all are counted)", reason)
        self.decoder.first_drops.clear()

    # ------------------------------------------------------------------ the loop, once per HIL_SENSOR
    def on_sensor(self, m) -> None:
        status, imu, mag, baro = self.decoder.sensor(m)
        self._log_first_drops()
        if status == "duplicate":
            self.counts["duplicate_sensor"] += 1
            if self.cached_reply is not None:
                self.sim.send(self.cached_reply)
            return
        if status == "dropped":
            return
        t0 = time.perf_counter()
        if status == "reset" and self.estimator is not None:
            log.warning("simulator reset: estimator restarted")
            self.estimator.reset()
        t_us = imu.time_us
        dt_s = (t_us - self.last_time_us) * 1e-6 if self.last_time_us >= 0 else 0.004
        self.last_time_us = t_us
        rotors, tilt, armed = (0.0, 0.0, 0.0), 0.0, False
        est = None
        if self.estimator is not None:
            e = self.estimator
            e.push_imu(imu)
            if mag is not None:
                e.push_mag(mag)
            if baro is not None:
                e.push_baro(baro)
            est = e.estimate(t_us)
            rotors, tilt, armed = self.control(t_us, est, dt_s)
        reply = encode_actuators(t_us, rotors, tilt, armed, not self.args.no_lockstep_flag, self.model).pack(self.mav)
        self.cached_reply = reply
        self.sim.send(reply)
        self.loop_us.append((time.perf_counter() - t0) * 1e6)
        self._n += 1
        if self.log is not None and est is not None and self._n % self.log_every == 0:
            self._write_log(t_us, est, rotors, tilt, armed)

    def control(self, t_us: int, est, dt_s: float) -> tuple[tuple[float, float, float], float, bool]:
        cmdr = self.commander
        a = self.args
        if a.auto_takeoff > 0.0 and not cmdr.armed and self.takeoff_at_us is None and est.health.all_ok:
            if not cmdr.arm(t_us, []):
                cmdr.request_mode(Mode.TAKEOFF, est, altitude=a.auto_takeoff)
                self.takeoff_at_us = t_us
        if (a.auto_land_after > 0.0 and self.takeoff_at_us is not None and cmdr.mode is Mode.HOLD
                and t_us - self.takeoff_at_us > a.auto_land_after * 1e6):
            cmdr.request_mode(Mode.LAND, est)
        out = cmdr.update(t_us, est)
        for ev in cmdr.events:
            log.info("commander: %s", ev)
            if self.log is not None:
                self.log.event(t_us, ev)
        cmdr.events.clear()
        self._last_cmdr = out
        if not out.armed:
            self.fc.reset()
            return (0.0, 0.0, 0.0), 0.0, False
        if out.idle:
            self.fc.reset()
            w = self.model.omega_max * cmdr.p.idle_fraction
            return (w, w, w), 0.0, True
        if out.on_ground:
            self.fc.attitude.reset()
            self.fc.position.reset()
        state = VehicleStateEstimate(est.pos_ned, est.vel_ned, est.q_ned_frd, est.omega_frd)
        fo = self.fc.update(state, out.setpoint, max(dt_s, 1e-4))
        self._last_fo = fo
        return fo.rotor_speed_cmd, fo.tilt_cmd, True

    def _write_log(self, t_us: int, est, rotors, tilt, armed: bool) -> None:
        from autopilot.control.attitude_model import euler_from_quat
        eta = euler_from_quat(est.q_ned_frd)
        out = getattr(self, "_last_cmdr", None)
        fo = getattr(self, "_last_fo", None)
        sp = out.setpoint if out is not None else None
        vals = (*est.pos_ned, *est.vel_ned, *est.q_ned_frd, *eta,
                *(sp.pos_ned if sp else (math.nan,) * 3), sp.yaw if sp else math.nan,
                *(fo.eta_ref[:2] if fo else (math.nan, math.nan)), *rotors, tilt,
                fo.allocation.thrust if fo else math.nan, *(fo.d_hat if fo else (math.nan,) * 3))
        self.log.write(t_us, vals, armed, self.commander.mode.value, est.health.all_ok)

    def run(self) -> None:
        while not self.stop:
            self.poll(0.5)

    def close(self) -> None:
        if self.log is not None:
            self.log.close()
        if self.args.stats_file:
            s = sorted(self.loop_us)
            stats = {"steps": len(s), "loop_p50_us": s[len(s) // 2] if s else None,
                     "loop_p99_us": s[min(len(s) - 1, int(0.99 * len(s)))] if s else None,
                     "counts": dict(self.counts), "drops": dict(self.decoder.drops)}
            Path(self.args.stats_file).write_text(json.dumps(stats))
        self.sim.close()


def main(argv: list[str] | None = None) -> int:
    import os
    args = build_parser().parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(asctime)s autopilot %(levelname)s %(message)s")
    if args.cpu >= 0:
        os.sched_setaffinity(0, {args.cpu})
    ap = Autopilot(args)

    def _stop(signum, frame) -> None:  # noqa: ARG001
        ap.stop = True

    signal.signal(signal.SIGTERM, _stop)
    signal.signal(signal.SIGINT, _stop)
    log.info("autopilot: model %s, controller %s, simulator link %s", args.airframe, args.controller, args.sim)
    try:
        ap.run()
    finally:
        ap.close()
    log.info("autopilot stopped: %s drops %s", dict(ap.counts), dict(ap.decoder.drops))
    return 0
