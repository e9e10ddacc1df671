"""The autopilot process (I/O shell): simulator link, GCS/API links, the loop, logs. The vehicle logic is pure
(``autopilot.vehicle``); this file only moves bytes, reads clocks and writes files.

Time: the control loop runs once per HIL_SENSOR and its clock is HIL_SENSOR ``time_usec`` (lockstep). Each
HIL_SENSOR is answered at once with the HIL_ACTUATOR_CONTROLS for that timestamp; a repeated timestamp (the
simulator resending after a lost reply) is answered from the cache without running the loop again. Links to people
(telemetry rates, heartbeats, the duplicate-command window) run on the wall clock.
"""
from __future__ import annotations

import argparse
import gc
import json
import logging
import math
import os
import select
import signal
import time
from collections import Counter
from pathlib import Path

from pymavlink.dialects.v20 import common as mavlink2

import mavwire
from autopilot.commander.checks import BatteryState
from autopilot.commander.modes import Mode
from autopilot.control.attitude_model import euler_from_quat
from autopilot.control.flight import FlightSetpoint
from autopilot.control.model import by_name
from autopilot.core.params import ParamStore
from autopilot.flightlog import FlightLog
from autopilot.mavlink import telemetry
from autopilot.mavlink.commands import CommandHandler, from_command_int, from_command_long
from autopilot.mavlink.gcs import GcsLink
from autopilot.mavlink.hil_codec import RECEIVED, HilDecoder, encode_actuators
from autopilot.mavlink.param_protocol import ParamProtocol
from autopilot.mavlink.signing import SignatureVerifier
from autopilot.mavlink.transport import FrameParser, open_transport
from autopilot.vehicle import Vehicle, vehicle_params

log = logging.getLogger("autopilot")
M = mavlink2


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="trirotor-autopilot", description="Trirotor NDO-PID autopilot (HIL MAVLink)")
    p.add_argument("--sim", default="udpin:127.0.0.1:14560", help="link to the simulator (connection string)")
    p.add_argument("--gcs", action="append", default=None,
                   help="ground-station / API link (repeatable); default udpout:127.0.0.1:14550 and "
                        "udpout:127.0.0.1:14540 like PX4 SITL; 'none' for no GCS link")
    p.add_argument("--airframe", default="table1", help="vehicle model the controller assumes")
    p.add_argument("--params-file", default="", help="persist parameters here (JSON); empty = not persisted")
    p.add_argument("--param", action="append", default=[], metavar="NAME=VALUE", help="set a parameter at start")
    p.add_argument("--auto-takeoff", type=float, default=0.0, help="arm and take off to this altitude [m] once healthy")
    p.add_argument("--auto-land-after", type=float, default=0.0, help="land this many seconds after the takeoff")
    p.add_argument("--log-dir", default="", help="write flight.csv here")
    p.add_argument("--stats-file", default="", help="write loop statistics as JSON here at exit")
    p.add_argument("--signing-key-file", default="",
                   help="file with a 32-byte MAVLink 2 signing key as 64 hex digits: GCS links then require signed "
                        "packets (RADIO_STATUS excepted) and sign their own; never logged, never a parameter")
    p.add_argument("--cpu", type=int, default=-1)
    return p


class Autopilot:
    def __init__(self, args: argparse.Namespace) -> None:
        self.args = args
        self.model = by_name(args.airframe)
        self.params = ParamStore(vehicle_params())
        problems = self.params.load(Path(args.params_file)) if args.params_file else []
        for pr in problems:
            log.warning("%s", pr)
        for item in args.param:
            name, _, value = item.partition("=")
            self.params.set(name.strip(), float(value))
        self.vehicle = Vehicle(self.model, self.params)
        sysid, compid = int(self.params["MAV_SYS_ID"]), int(self.params["MAV_COMP_ID"])
        self.sysid, self.compid = sysid, compid
        self.px4_identity = self.params["MAV_IDENTITY"] == 1
        self.sim = open_transport(args.sim)
        self.sim_mav = mavlink2.MAVLink(None, srcSystem=sysid, srcComponent=compid)
        self.sim_writer = mavwire.Writer(sysid, compid)  # one sequence for everything sent to the simulator
        gcs_urls = args.gcs if args.gcs is not None else ["udpout:127.0.0.1:14550", "udpout:127.0.0.1:14540"]
        key = None
        self.verifier = None
        if args.signing_key_file:
            try:
                key = bytes.fromhex(Path(args.signing_key_file).read_text().strip())
                self.verifier = SignatureVerifier(key)
            except ValueError as e:
                raise SystemExit(f"--signing-key-file: {e} (expected 64 hex digits)") from None
        self.gcs = [GcsLink(u, sysid, compid, self.verifier, key, link_id=i)
                    for i, u in enumerate(u for u in gcs_urls if u != "none")]
        self.scheduler = telemetry.StreamScheduler()
        self.commands = CommandHandler(self.vehicle, self.scheduler)
        self.param_proto = ParamProtocol(self.params, self.vehicle.check_param)
        self.decoder = HilDecoder()
        self._sim_parser = FrameParser(self.sim.is_stream, fast=RECEIVED)
        self._sim_fd = self.sim.fileno()
        self._poller = select.poll()  # registered once: cheaper per call than select.select on a list
        for fd in (self._sim_fd, *(link.fileno() for link in self.gcs)):
            self._poller.register(fd, select.POLLIN)
        self._sim_key: tuple[int, int] | None = None  # (sysid, compid) of the simulator
        self._sim_src: object = None  # its address (None on a serial line)
        self._sim_heard = 0.0  # [s] wall time it was last heard
        self.cached_reply: bytes | None = None
        self.stop = False
        self.counts: Counter[str] = Counter()
        self.loop_us: list[float] = []
        self.log = FlightLog(Path(args.log_dir) / "flight.csv") if args.log_dir else None
        self.takeoff_at_us: int | None = None
        self._n = 0
        self._text_id = 0
        self._last_sensor_wall: float | None = None  # [s] wall time of the last accepted HIL_SENSOR

    # ------------------------------------------------------------------ simulator link
    def poll(self, timeout_s: float) -> None:
        ready = {fd for fd, _ in self._poller.poll(timeout_s * 1000.0)}
        if self._sim_fd in ready:
            self._read_sim()
        for link in self.gcs:
            if link.fileno() in ready:
                for msg in link.receive():
                    self.handle_gcs(link, msg)
        self._sensor_watchdog()
        self.service_gcs()

    def _sensor_watchdog(self) -> None:
        """HIL_SENSOR is the loop's clock: when it stops while armed (wall time COM_SENS_LOSS_T), cut the motors
        (a disarmed HIL_ACTUATOR_CONTROLS goes out at once); nothing is computed from the stale data."""
        v = self.vehicle
        if not v.commander.armed or self._last_sensor_wall is None:
            return
        if time.monotonic() - self._last_sensor_wall >= self.params["COM_SENS_LOSS_T"]:
            v.sensor_stream_lost()
            self.sim.send(encode_actuators(max(v.last_time_us, 0), (0.0, 0.0, 0.0), 0.0, False, True,
                                           self.model, self.sim_writer))

    def _read_sim(self) -> None:
        """Read simulator datagrams one at a time until one held a HIL_SENSOR (the step is done and answered:
        back to the loop, which comes straight back if more is queued) or none is left (at most 64)."""
        for _ in range(64):
            chunks = self.sim.recv(1)
            if not chunks:
                return
            data, src = chunks[0]
            stepped = False
            for m in self._sim_parser.parse(data):
                mid = m.get_msgId()
                if mid < 0:
                    self.counts["bad_data"] += 1
                    continue
                if not self._from_simulator(m, src):
                    continue
                self.handle_sim(m)
                stepped = stepped or mid == M.MAVLINK_MSG_ID_HIL_SENSOR
            if stepped:
                return

    def _from_simulator(self, m, src) -> bool:
        """Lock onto the first simulator (address and sysid/compid) that sends a HIL message; drop the rest.

        The lock is released when the locked simulator has been silent for 1 s of wall time (a restarted simulator
        comes back from a new port)."""
        now = time.monotonic()
        key = (m.get_srcSystem(), m.get_srcComponent())
        if self._sim_key is None or now - self._sim_heard > 1.0:
            if m.get_msgId() not in (M.MAVLINK_MSG_ID_HIL_SENSOR, M.MAVLINK_MSG_ID_HEARTBEAT):
                self.counts["before_simulator"] += 1
                return False
            if self._sim_key is not None:
                log.warning("simulator link re-locked to %s %s", src, key)
            self._sim_key, self._sim_src = key, src
            self.sim.accept_peer(src)
        if key != self._sim_key or (src is not None and src != self._sim_src):
            if "unexpected_source" not in self.counts:
                log.warning("dropping HIL traffic from an unexpected source %s %s (first of its kind)", src, key)
            self.counts["unexpected_source"] += 1
            return False
        self._sim_heard = now
        return True

    def handle_sim(self, m) -> None:
        mid = m.get_msgId()
        v = self.vehicle
        if mid == M.MAVLINK_MSG_ID_HIL_SENSOR:
            self.on_sensor(m)
        elif mid == M.MAVLINK_MSG_ID_HIL_GPS:
            s = self.decoder.gps(m, max(v.last_time_us, 0))
            if s is not None:
                v.on_gps(s)
            self._log_first_drops()
        elif mid == M.MAVLINK_MSG_ID_BATTERY_STATUS:
            cells = [c for c in m.voltages if c != 65535]
            volt = sum(cells) / 1000.0
            rem = m.battery_remaining / 100.0 if m.battery_remaining >= 0 else math.nan
            if cells and 0.0 < volt < 100.0 and 0.0 <= rem <= 1.0:
                v.on_battery(BatteryState(volt, m.current_battery / 100.0, rem, max(v.last_time_us, 0)))
            else:
                self.counts["battery_invalid"] += 1
        elif mid == M.MAVLINK_MSG_ID_HIL_STATE_QUATERNION:
            self.counts["truth_msgs"] += 1  # truth: for logs only, never the estimator
        else:
            self.counts[f"sim_{m.get_type()}"] += 1

    def _log_first_drops(self) -> None:
        for reason in self.decoder.first_drops:
            log.warning("dropping invalid HIL input: %s (first of its kind; all are counted)", reason)
        self.decoder.first_drops.clear()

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
        self._last_sensor_wall = time.monotonic()
        v = self.vehicle
        if status == "reset":
            v.reset_estimator()
        dt_s = (imu.time_us - v.last_time_us) * 1e-6 if v.last_time_us >= 0 else 0.004
        self._auto_mission(imu.time_us)
        heard = [l.last_gcs_heartbeat_s for l in self.gcs if l.last_gcs_heartbeat_s is not None]
        v.gcs_age_s = time.monotonic() - max(heard) if heard else None  # links to people run on wall time
        rotors, tilt, armed = v.step(imu, mag, baro, dt_s)
        reply = encode_actuators(imu.time_us, rotors, tilt, armed, True, self.model, self.sim_writer)
        self.cached_reply = reply
        self.sim.send(reply)
        self.loop_us.append((time.perf_counter() - t0) * 1e6)
        self._n += 1
        if self.log is not None and v.est is not None and self._n % 5 == 0:
            self._write_log(imu.time_us, rotors, tilt, armed)

    def _auto_mission(self, t_us: int) -> None:
        """--auto-takeoff / --auto-land-after: the scripted flight of the two-process tests (no GCS needed)."""
        a, v = self.args, self.vehicle
        if a.auto_takeoff > 0.0 and self.takeoff_at_us is None and v.est is not None and not v.prearm_failures():
            if v.arm(False)[0] == 0 and v.takeoff(a.auto_takeoff)[0] == 0:
                self.takeoff_at_us = t_us
        if (a.auto_land_after > 0.0 and self.takeoff_at_us is not None and v.commander.mode is Mode.HOLD
                and t_us - self.takeoff_at_us > a.auto_land_after * 1e6):
            v.set_mode(Mode.LAND)

    def _write_log(self, t_us: int, rotors, tilt, armed: bool) -> None:
        v = self.vehicle
        est, out, fo = v.est, v.out, v.flight
        eta = euler_from_quat(est.q_ned_frd)
        sp = out.setpoint if out is not None else None
        nan3 = (math.nan,) * 3
        vals = (*est.pos_ned, *est.vel_ned, *est.q_ned_frd, *eta, *(sp.pos_ned if sp else nan3),
                sp.yaw if sp else math.nan, *(fo.eta_ref[:2] if fo else (math.nan, math.nan)), *rotors, tilt,
                fo.allocation.thrust if fo else math.nan, *(fo.d_hat if fo else nan3))
        self.log.write(t_us, vals, armed, v.commander.mode.value, est.health.all_ok)

    # ------------------------------------------------------------------ GCS links
    def _for_us(self, msg) -> bool:
        ts = getattr(msg, "target_system", None)
        tc = getattr(msg, "target_component", None)
        if ts is not None and ts not in (0, self.sysid):
            return False
        if tc is not None and tc not in (0, self.compid):
            return False
        return True

    def handle_gcs(self, link: GcsLink, msg) -> None:
        mid = msg.get_msgId()
        if mid == M.MAVLINK_MSG_ID_HEARTBEAT:
            if msg.type == M.MAV_TYPE_GCS:  # a ground station (QGC, MAVProxy, MAVSDK as GCS) is alive
                link.last_gcs_heartbeat_s = time.monotonic()
            return
        if not self._for_us(msg):
            link.counts["not_for_us"] += 1
            return
        if mid in (M.MAVLINK_MSG_ID_COMMAND_LONG, M.MAVLINK_MSG_ID_COMMAND_INT):
            cmd = from_command_long(msg) if mid == M.MAVLINK_MSG_ID_COMMAND_LONG else from_command_int(msg)
            out = self.commands.handle(cmd, time.monotonic())
            if cmd.command == M.MAV_CMD_INJECT_FAILURE and out.result == 0 and not out.duplicate:
                p = cmd.params  # forwarded to the simulator, which owns the failures (PX4: SimulatorMavlink)
                self.sim.send(self.sim_writer.pack_message(M.MAVLink_command_long_message(
                    self._sim_key[0] if self._sim_key else 0, self._sim_key[1] if self._sim_key else 0,
                    cmd.command, 0, *p), self.sim_mav))
            ack = M.MAVLink_command_ack_message(cmd.command, out.result, 0, 0, cmd.source[0], cmd.source[1])
            link.send(ack)
            if out.reason and not out.duplicate:
                log.info("command %d from %s: result %d: %s", cmd.command, cmd.source, out.result, out.reason)
            for want in out.send_messages:
                m = telemetry.build(want, self.vehicle, self.px4_identity)
                if m is not None:
                    link.send(m)
            if self.vehicle.mode_changed:
                self._heartbeat_now()
        elif mid == M.MAVLINK_MSG_ID_PARAM_REQUEST_LIST:
            self.param_proto.request_list()
        elif mid == M.MAVLINK_MSG_ID_PARAM_REQUEST_READ:
            msgs, why = self.param_proto.request_read(msg)
            self._param_answer(link, msgs, why)
        elif mid == M.MAVLINK_MSG_ID_PARAM_SET:
            msgs, why = self.param_proto.set(msg)
            self._param_answer(link, msgs, why, broadcast=True)
        elif mid == M.MAVLINK_MSG_ID_SET_POSITION_TARGET_LOCAL_NED:
            self._offboard(msg)
        else:
            link.counts[f"ignored_{msg.get_type()}"] += 1

    def _param_answer(self, link: GcsLink, msgs: list, why: str, broadcast: bool = False) -> None:
        for m in msgs:
            for target in (self.gcs if broadcast else [link]):
                target.send(m)
        if why:
            self.vehicle.statustexts.append((4, why))

    def _offboard(self, msg) -> None:
        vals = (msg.x, msg.y, msg.z, msg.vx, msg.vy, msg.vz, msg.yaw)
        if msg.coordinate_frame != M.MAV_FRAME_LOCAL_NED:
            self.counts["offboard_bad_frame"] += 1
            return
        tm = msg.type_mask
        pos_ok, vel_ok = not (tm & 0b111), not (tm & 0b111000)
        yaw = msg.yaw if not (tm & 0x400) else (euler_from_quat(self.vehicle.est.q_ned_frd)[2]
                                                if self.vehicle.est is not None else 0.0)
        used = [vals[i] for i in range(3) if pos_ok] + [vals[3 + i] for i in range(3) if vel_ok] + [yaw]
        if not all(math.isfinite(x) for x in used) or not (pos_ok or vel_ok):
            self.counts["offboard_invalid"] += 1
            return
        pos = (msg.x, msg.y, msg.z) if pos_ok else (0.0, 0.0, 0.0)
        vel = (msg.vx, msg.vy, msg.vz) if vel_ok else (0.0, 0.0, 0.0)
        self.vehicle.commander.offboard_setpoint(FlightSetpoint(pos_ned=pos, yaw=yaw, vel_ff_ned=vel),
                                                 max(self.vehicle.last_time_us, 0), velocity_only=not pos_ok)

    def _heartbeat_now(self) -> None:
        hb = telemetry.heartbeat(self.vehicle, self.px4_identity)
        for link in self.gcs:
            link.send(hb)
        self.vehicle.mode_changed = False

    def service_gcs(self) -> None:
        """Telemetry due now, queued parameter values, STATUSTEXTs, immediate heartbeats on state changes."""
        v = self.vehicle
        if v.mode_changed:
            self._heartbeat_now()
        for severity, text in v.statustexts:
            for st in self._statustext_chunks(severity, text):
                for link in self.gcs:
                    link.send(st)
            if self.log is not None:
                self.log.event(max(v.last_time_us, 0), text)
            log.info("statustext: %s", text)
        v.statustexts.clear()
        for msg in self.param_proto.pending(20):
            for link in self.gcs:
                link.send(msg)
        for mid in self.scheduler.due(time.monotonic()):
            msg = telemetry.build(mid, v, self.px4_identity)
            if msg is not None:
                for link in self.gcs:
                    link.send(msg)

    def _statustext_chunks(self, severity: int, text: str) -> list:
        """STATUSTEXT holds 50 characters; longer texts go out in chunks sharing one id (MAVLink 2 chunk_seq)."""
        raw = text.encode("ascii", errors="replace")
        if len(raw) <= 50:
            return [M.MAVLink_statustext_message(severity, raw)]
        self._text_id = self._text_id % 65535 + 1
        chunks = [raw[i:i + 50] for i in range(0, len(raw), 50)]
        if len(chunks[-1]) == 50:
            chunks.append(b"")  # a short (here empty) chunk marks the end
        return [M.MAVLink_statustext_message(severity, c, self._text_id, k) for k, c in enumerate(chunks)]

    def run(self) -> None:
        while not self.stop:
            self.poll(0.05)

    def close(self) -> None:
        if self.log is not None:
            self.log.close()
        if self.args.stats_file:
            s = sorted(self.loop_us)
            stats = {"steps": len(s), "loop_p50_us": s[len(s) // 2] if s else None,
                     "loop_p99_us": s[min(len(s) - 1, int(0.99 * len(s)))] if s else None,
                     "counts": dict(self.counts), "drops": dict(self.decoder.drops),
                     "gcs": {l.url: dict(l.counts) for l in self.gcs}, "commands": self.commands.counts,
                     "parser_exceptions": self._sim_parser.exceptions + sum(l.parser_exceptions for l in self.gcs),
                     "signing_rejected": dict(self.verifier.rejected) if self.verifier else {}}
            Path(self.args.stats_file).write_text(json.dumps(stats))
        self.sim.close()
        for link in self.gcs:
            link.close()


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(asctime)s autopilot %(levelname)s %(message)s")
    if args.cpu >= 0:
        os.sched_setaffinity(0, {args.cpu})
    ap = Autopilot(args)

    def _stop(signum, frame) -> None:  # noqa: ARG001
        ap.stop = True

    signal.signal(signal.SIGTERM, _stop)
    signal.signal(signal.SIGINT, _stop)
    # Keep the garbage collector out of the loop's deadlines: freeze what start-up allocated and collect rarely
    # (the loop allocates few cyclic objects; young-generation passes every 700 allocations cost ~0.1-1 ms).
    gc.collect()
    gc.freeze()
    gc.set_threshold(50_000, 50, 100)
    log.info("autopilot: model %s, controller %s, sysid %d, simulator link %s, GCS links %s", args.airframe,
             ap.vehicle.fc.attitude.name, ap.sysid, args.sim, [l.url for l in ap.gcs] or "none")
    try:
        ap.run()
    finally:
        ap.close()
    log.info("autopilot stopped: %s drops %s", dict(ap.counts), dict(ap.decoder.drops))
    return 0
