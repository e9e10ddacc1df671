"""The autopilot process (I/O shell): simulator link, GCS/API links, the loop, logs.

This file reads sockets and clocks, calls the pure vehicle (``autopilot.vehicle``) and the pure protocol modules
(``autopilot.mavlink``), and writes bytes and files; it decides nothing about flight.

Time: the control loop runs once per HIL_SENSOR and its clock is HIL_SENSOR ``time_usec`` (lockstep). Each
HIL_SENSOR is answered at once with the HIL_ACTUATOR_CONTROLS for that timestamp; a repeated timestamp (the
simulator resending after a lost reply) is answered from the cache without running the loop again. Links to people
(telemetry rates, heartbeats, the duplicate-command window, the GCS-loss age) run on the wall clock.
"""
# trirotor-native: compile  (the per-step path: compiled with mypyc, docs/performance.md)
from __future__ import annotations

import argparse
import collections
import json
import logging
import math
import select
import time
from collections import Counter
from pathlib import Path
from typing import Final

from pymavlink.dialects.v20 import development as mavlink2

import mavwire
from autopilot.app.board_link import SimbusClient
from autopilot.app.gcs_link import GcsLink
from autopilot.app.guard_client import GuardClient
from autopilot.app.linux_bus import linux_buses
from autopilot.commander.offboard_script import OffboardScript
from autopilot.commander.script import FlightScript
from autopilot.control.model import ModelError, by_name
from autopilot.core.cycle import ActuatorCommand, ImuSample, StepResult, VehicleInputs
from autopilot.core.geo import FlatEarth
from autopilot.core.loop_timing import LoopTiming, TimingSummary
from autopilot.core.params import ParamError, ParamStore
from autopilot.core.rotation import yaw_from_quat
from autopilot.core.topics import Plan
from autopilot.core.types import Event, Severity
from autopilot.logger.csvlog import FlightLog
from autopilot.logger.tlog import TlogWriter
from autopilot.logger.ulog_recorder import FlightRecorder, params_for_log
from autopilot.logger.ulog_topics import loop_timing_record
from autopilot.mavlink import component_metadata, streams_sensors, telemetry
from autopilot.mavlink.commands import (Command, CommandHandler, from_command_int, from_command_long, from_set_mode,
                                       guided_waypoint)
from autopilot.mavlink.ftp import FtpServer
from autopilot.mavlink.hil_codec import RECEIVED, HilDecoder, encode_actuators
from autopilot.mavlink.log_transfer import LogTransfer
from autopilot.mavlink.manual import ManualArbiter, decode_manual_control
from autopilot.mavlink.mission_protocol import MissionProtocol
from autopilot.mavlink.offboard import FrameContext
from autopilot.mavlink.offboard import decode as decode_offboard
from autopilot.mavlink.param_protocol import ParamProtocol
from autopilot.mavlink.peer import PeerLock
from autopilot.mavlink.signing import SignatureVerifier
from autopilot.mavlink.statustext import StatusTextEncoder
from autopilot.mavlink.streams_nav import MissionReporter
from autopilot.navigation.plan import make_plan
from autopilot.navigation.qgc_plan import PlanFileError, parse_plan
from autopilot.platform.board import BoardPlatform
from autopilot.platform.board_file import BoardFileError, parse_board
from autopilot.storage.ftproot import RootedFileStore
from autopilot.storage.logstore import DirectoryLogStore
from autopilot.storage.paramfile import ParamFile
from autopilot.storage.planfile import PlanFile
from autopilot.vehicle import Vehicle
from autopilot.vehicle.parameters import GROUPS as PARAM_GROUPS
from autopilot.vehicle.parameters import all_params
from mavwire import FrameParser, open_transport, simbus

log = logging.getLogger("autopilot")
M = mavlink2
OFFBOARD_IDS = frozenset({M.MAVLINK_MSG_ID_SET_POSITION_TARGET_LOCAL_NED, M.MAVLINK_MSG_ID_SET_POSITION_TARGET_GLOBAL_INT,
                          M.MAVLINK_MSG_ID_SET_ATTITUDE_TARGET})
MISSION_IDS = frozenset({M.MAVLINK_MSG_ID_MISSION_COUNT, M.MAVLINK_MSG_ID_MISSION_ITEM_INT, M.MAVLINK_MSG_ID_MISSION_ITEM,
                         M.MAVLINK_MSG_ID_MISSION_REQUEST_INT, M.MAVLINK_MSG_ID_MISSION_REQUEST,
                         M.MAVLINK_MSG_ID_MISSION_REQUEST_LIST, M.MAVLINK_MSG_ID_MISSION_ACK,
                         M.MAVLINK_MSG_ID_MISSION_CLEAR_ALL, M.MAVLINK_MSG_ID_MISSION_SET_CURRENT})
LOG_IDS = frozenset({M.MAVLINK_MSG_ID_LOG_REQUEST_LIST, M.MAVLINK_MSG_ID_LOG_REQUEST_DATA, M.MAVLINK_MSG_ID_LOG_ERASE,
                     M.MAVLINK_MSG_ID_LOG_REQUEST_END})
DEFAULT_DT_S: Final = 0.004  # [s] the first cycle's step (one 250 Hz period)
SERVICE_PERIOD_S: Final = 0.002  # [s] wall time between telemetry / file-transfer passes (PX4 streams are <= 250 Hz)
HEALTH_EVERY: Final = 25  # board cycles between refreshes of the chips' health (10 Hz at 250 Hz)
FORWARD_TIMEOUT_S: Final = 1.0  # [s] wall time the simulator has to answer a forwarded INJECT_FAILURE




def _load_params(args: argparse.Namespace) -> tuple[ParamStore, ParamFile | None]:
    """Declared defaults, then the parameter file (persisted), then --param overrides (this run only)."""
    params = ParamStore(all_params())
    pfile = ParamFile(params, Path(args.params_file)) if args.params_file else None
    for pr in pfile.load() if pfile is not None else []:
        log.warning("%s", pr)
    if pfile is not None:
        log.info("parameters: %d loaded from %s", len(pfile.persisted), args.params_file)
    for item in args.param:
        name, _, value = item.partition("=")
        try:
            params.set(name.strip(), float(value))
        except (ParamError, ValueError) as e:
            raise SystemExit(f"--param {item}: {e}") from None
    if args.param:
        log.info("parameters: %s set for this run only (not persisted)", ", ".join(args.param))
    if pfile is not None:
        params.on_change(pfile.persist)  # from now on every accepted PARAM_SET is persisted
    return params, pfile


class _ParamFiles:
    """``@PARAM/param.pck`` for the FTP servers: the parameter protocol's packed file; an upload's refusal is
    said to people (STATUSTEXT) as a PARAM_SET's is."""

    def __init__(self, ap: Autopilot) -> None:
        self._ap = ap

    def pack(self, with_defaults: bool) -> bytes:
        return self._ap.param_proto.pack(with_defaults)

    def load(self, data: bytes) -> str:
        why = self._ap.param_proto.load(data)
        if why:
            self._ap.publish((Event(max(self._ap.vehicle.time_us, 0), Severity.WARNING, why),))
        return why


class Autopilot:
    def __init__(self, args: argparse.Namespace) -> None:
        self.args = args
        try:
            self.model = by_name(args.airframe)
        except ModelError as e:
            raise SystemExit(str(e)) from None
        self.params, self.param_file = _load_params(args)
        # (link, command, wall time) of each INJECT_FAILURE the simulator has not answered yet, oldest first (it
        # answers in order over one link)
        self._forwarded: collections.deque = collections.deque()
        self._serviced_s = -math.inf  # [s] wall time of the last service_gcs pass
        self.exit_action = ""  # "reboot" / "shutdown" asked by PREFLIGHT_REBOOT_SHUTDOWN
        if args.auto_mission and args.auto_takeoff > 0.0:
            raise SystemExit("--auto-takeoff and --auto-mission: choose one (a mission starts with its own takeoff)")
        offboard = _load_offboard_script(args)
        try:
            script = FlightScript(args.auto_takeoff, args.auto_land_after, mission=args.auto_mission,
                                  offboard=offboard) if args.auto_takeoff > 0.0 or args.auto_mission else None
        except ValueError as e:
            raise SystemExit(f"scripted flight: {e}") from None
        self.vehicle = Vehicle(self.model, self.params, script)
        sysid, compid = int(self.params["MAV_SYS_ID"]), int(self.params["MAV_COMP_ID"])
        self.sysid, self.compid = sysid, compid
        self.ident = telemetry.LinkIdentity(px4=self.params["MAV_IDENTITY"] == 1,
                                            battery_min=self.params["COM_ARM_BAT_MIN"])
        # --board with --sim none: the board itself, its chips on the Linux buses, the loop on the clock. No
        # simulator: the HIL socket is a local one nobody sends to (the HIL paths stay inert)
        self.on_linux = bool(args.board) and args.sim == "none"
        self.sim = open_transport("udpin:127.0.0.1:0" if self.on_linux else args.sim, rx_timestamps=True)  # the kernel dates each sample: wake-up latency
        self.sim_mav = mavlink2.MAVLink(None, srcSystem=sysid, srcComponent=compid)
        self.sim_writer = mavwire.Writer(sysid, compid)  # one sequence for everything sent to the simulator
        gcs_urls = [(u, "normal") for u in (args.gcs if args.gcs is not None else ["udpout:127.0.0.1:14550"])]
        if args.onboard is not None or args.gcs is None:  # --gcs alone replaces both defaults
            gcs_urls += [(u, "onboard") for u in (args.onboard or ["udpout:127.0.0.1:14540"])]
        key = None
        self.verifier = None
        if args.signing_key_file:
            try:
                key = bytes.fromhex(Path(args.signing_key_file).read_text().strip())
                self.verifier = SignatureVerifier(key)
            except ValueError as e:
                raise SystemExit(f"--signing-key-file: {e} (expected 64 hex digits)") from None
        self.gcs = [GcsLink(u, sysid, compid, self.verifier, key, link_id=i, profile=prof)
                    for i, (u, prof) in enumerate((u, prof) for u, prof in gcs_urls if u != "none")]
        self.commands = CommandHandler(self.vehicle, telemetry.StreamScheduler(), px4_identity=self.ident.px4)
        self.mission = MissionProtocol(sysid, compid, self.vehicle.requests.plan, self._commit_plan,
                                       lambda seq: self.vehicle.requests.set_mission_current(seq).reason)
        self.reporter = MissionReporter()
        self.arbiter = ManualArbiter()
        plans_dir = args.plans_dir or (str(Path(args.params_file).parent) if args.params_file else "")
        self.plan_file = PlanFile(Path(plans_dir)) if plans_dir else None
        for plan in self._load_plans():
            _, why = self.vehicle.requests.commit_plan(plan)
            if why:
                log.warning("stored %s plan not applied: %s", ("mission", "fence", "rally")[plan.mission_type], why)
        if args.mission:
            self._load_plan_file(Path(args.mission))
        if args.auto_mission and not self.vehicle.requests.plan(0).items:
            raise SystemExit("--auto-mission: no mission to fly (give --mission FILE.plan, or upload one first)")
        self.param_proto = ParamProtocol(self.params, self.vehicle.check_param)
        data_dir = args.data_dir or (str(Path(args.params_file).parent) if args.params_file else "")
        self.data_dir = Path(data_dir) if data_dir else None
        if self.data_dir is not None:
            (self.data_dir / "log").mkdir(parents=True, exist_ok=True)
            files = RootedFileStore(self.data_dir, writable=None, logs="log")
            logs = DirectoryLogStore(self.data_dir / "log")
            meta = component_metadata.build([(title, defs) for title, _, defs in PARAM_GROUPS], compid)
            self.commands.metadata = meta  # COMPONENT_METADATA points into every link's FTP server
            for link in self.gcs:  # one FTP server and one log server per link, as PX4 has per MAVLink instance
                link.ftp = FtpServer(files, target=(sysid, compid), params=_ParamFiles(self), extras=meta.files)
                link.logs = LogTransfer(logs, target=(sysid, compid))
        self.recorder: FlightRecorder | None = None
        if self.data_dir is not None and int(self.params["SDLOG_MODE"]) >= 0:
            # the run folder (the simulator's truth.ulg beside flight.csv) goes into the file, so that a report
            # finds this flight's truth by its run, not by a "latest" link that a later run has moved
            run = {"run_dir": str(Path(args.log_dir).resolve())} if args.log_dir else None
            self.recorder = FlightRecorder(self.data_dir / "log", params_for_log(self.params), run,
                                           mode=int(self.params["SDLOG_MODE"]), airframe=self.model.name)
            rec = self.recorder
            self.params.on_change(lambda n, val: rec.on_param(n, val, max(self.vehicle.time_us, 0)))
        self.texts = StatusTextEncoder()
        self.decoder = HilDecoder()
        self.peer = PeerLock()
        self._sim_parser = FrameParser(self.sim.is_stream, fast=RECEIVED)
        self._sim_fd = self.sim.fileno()
        # --board: the board's drivers over the simulated bus instead of the HIL messages (docs/hardware.md §2)
        self.bus: SimbusClient | None = None
        self.board: BoardPlatform | None = None
        self.guard: GuardClient | None = None
        self.loop_period_us = round(DEFAULT_DT_S * 1e6)  # [µs] the board file's loop rate with --board
        if args.board:
            try:
                board = parse_board(Path(args.board).read_text())
            except (OSError, UnicodeDecodeError, BoardFileError) as e:
                raise SystemExit(f"--board {args.board}: {e}") from None
            self.bus = None if self.on_linux else SimbusClient(self.sim)
            sbus = frozenset(c.path for c in board.chips if c.chip == "sbus")
            # the PWM chip repeats its last pulses forever: the output guard process owns it (docs/hardware.md §5)
            self.guard = GuardClient(str(Path(args.board).resolve()), Path(args.log_dir) if args.log_dir else None)
            self.board = BoardPlatform(board, linux_buses(sbus) if self.bus is None else self.bus.buses(),
                                       self.model.omega_max, self.model.tilt_max, outputs=self.guard)
            self.loop_period_us = round(1e6 / board.loop_hz)
            if self.on_linux:
                self.guard.start(None)  # the guard opens the PWM chip on its I2C bus itself
            log.info("board %s: %s", board.name, ", ".join(f"{c.role} {c.chip}" for c in board.chips))
        self._last_tick_us = -1
        self._health_k = 0  # board cycles, for the 10 Hz health refresh
        self._last_cmd: ActuatorCommand | None = None
        self._poller = select.poll()  # registered once: cheaper per call than select.select on a list
        for fd in (self._sim_fd, *(link.fileno() for link in self.gcs)):
            self._poller.register(fd, select.POLLIN)
        self.cached_reply: bytes | None = None
        self.stop = False
        self.counts: Counter[str] = Counter()
        self.loop_us: list[float] = []
        self.timing = LoopTiming()  # wake-up latency and compute per cycle (docs/hardware.md §4)
        self.realtime: str | None = None  # --realtime: None not asked, "" granted, else what was refused
        self.log = FlightLog(Path(args.log_dir) / "flight.csv") if args.log_dir else None
        self.tlog = TlogWriter(Path(args.log_dir) / "mav.tlog") if args.log_dir and self.gcs else None
        for link in self.gcs:
            link.tlog = self.tlog
        self._n = 0
        self._last_sensor_wall: float | None = None  # [s] wall time of the last accepted HIL_SENSOR
        self._offboard_refusals: set[str] = set()
        self._tick_s = 0.0  # [s] wall time of the last 1 s tick (mission item reached repeats)

    # ------------------------------------------------------------------ plans
    def _load_plans(self) -> list[Plan]:
        if self.plan_file is None:
            return []
        plans, problems = self.plan_file.load()
        for pr in problems:
            log.warning("%s", pr)
        return [p for p in plans.values() if p.items]

    def _load_plan_file(self, path: Path) -> None:
        """--mission: the file's mission, fence and rally plans, each committed as a complete upload would be (a
        type the file leaves empty is cleared, as QGroundControl's upload of the file does)."""
        try:
            by_type = parse_plan(path.read_text())
        except (OSError, UnicodeDecodeError, PlanFileError) as e:
            raise SystemExit(f"--mission {path}: {e}") from None
        for mtype, items in by_type.items():
            plan = make_plan(mtype, items)
            _, why = self.vehicle.requests.commit_plan(plan)
            if why:
                raise SystemExit(f"--mission {path}: {('mission', 'geofence', 'rally points')[mtype]} refused: {why}")
            if self.plan_file is not None:
                try:
                    self.plan_file.save(plan)
                except OSError as e:
                    log.warning("--mission %s: plan not saved: %s", path, e)
        log.info("--mission %s: %d mission items, %d fence items, %d rally points", path, *map(len, by_type.values()))

    def _commit_plan(self, plan: Plan) -> tuple[int, str]:
        """A complete upload: the vehicle takes it (or says why not: MAV_MISSION_RESULT, reason), then it is
        persisted."""
        code, why = self.vehicle.requests.commit_plan(plan)
        if code == 0 and self.plan_file is not None:
            try:
                self.plan_file.save(plan)
            except OSError as e:
                self.publish((Event(max(self.vehicle.time_us, 0), Severity.WARNING, f"plan not saved: {e}"),))
        return code, why

    # ------------------------------------------------------------------ the loop
    def poll(self, timeout_s: float) -> None:
        ready = {fd for fd, _ in self._poller.poll(timeout_s * 1000.0)}
        if self._sim_fd in ready:
            if self.bus is not None:
                self._read_board()
            else:
                self._read_sim()
        heard = False
        for link in self.gcs:
            if link.fileno() in ready:
                for msg in link.receive():
                    heard = True
                    try:
                        self.handle_gcs(link, msg)
                    except Exception:  # a bug in a ground-station handler must not take the vehicle down
                        self._handler_error(f"handling {msg.get_type()}")
        while self._forwarded and time.monotonic() - self._forwarded[0][2] > FORWARD_TIMEOUT_S:
            self._forward_answered(None)
        if self._last_sensor_wall is not None:
            r = self.vehicle.sensors_silent(time.monotonic() - self._last_sensor_wall)
            if r is not None:
                if self.board is not None:
                    self.board.write(r.actuators)
                    self._last_cmd = r.actuators
                else:
                    self.sim.send(encode_actuators(r.actuators, True, self.model, self.sim_writer))
                self.publish(r.events, r.heartbeat_due)
        t = time.monotonic()
        if heard or t - self._serviced_s >= SERVICE_PERIOD_S:  # lockstep at 20x polls every ~0.2 ms of wall time
            self._serviced_s = t
            self.service_gcs()
        if self.guard is not None:
            self.guard.keepalive()  # alive between cycles too: a paused simulator is not a dead autopilot
        if self.tlog is not None:
            self.tlog.commit()  # this iteration's frames: one queue item

    def _handler_error(self, what: str) -> None:
        self.counts["handler_errors"] += 1
        if self.counts["handler_errors"] <= 5:
            log.exception("internal error while %s (the vehicle keeps flying; counted)", what)

    def run(self) -> None:
        if self.on_linux:
            self._run_on_the_clock()
            return
        idle_s = 0.01 if self.guard is not None else 0.05  # the guard needs a word every KEEPALIVE_S
        while not self.stop:
            self.poll(idle_s)

    def _run_on_the_clock(self) -> None:
        """The board on Linux: one cycle per loop period at absolute deadlines of the monotonic clock (the IMU's
        FIFO holds the samples between), the ground links served in between. A cycle that ends past the next
        deadline skips to the one after it (counted), it never runs two back to back."""
        period_ns = self.loop_period_us * 1000
        t0_ns = time.monotonic_ns()
        due_ns = t0_ns + period_ns
        while not self.stop:
            left_s = (due_ns - time.monotonic_ns()) * 1e-9
            if left_s > 0.0005:
                self.poll(min(left_s - 0.0003, 0.01))  # GCS traffic, telemetry; wakes a little early
                continue
            while time.monotonic_ns() < due_ns:  # the last few hundred µs: spin for an exact start
                pass
            self._board_cycle((due_ns - t0_ns) // 1000, due_ns - time.monotonic_ns() + time.time_ns())
            due_ns += period_ns
            now_ns = time.monotonic_ns()
            if now_ns > due_ns:
                missed = (now_ns - due_ns) // period_ns + 1
                self.counts["skipped_cycles"] += missed
                due_ns += missed * period_ns

    # ------------------------------------------------------------------ simulator link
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
                verdict = self.peer.admit(mid, (m.get_srcSystem(), m.get_srcComponent()), src, time.monotonic())
                if verdict == "early":
                    self.counts["before_simulator"] += 1
                    continue
                if verdict == "stranger":
                    if "unexpected_source" not in self.counts:
                        log.warning("dropping HIL traffic from an unexpected source %s (first of its kind)", src)
                    self.counts["unexpected_source"] += 1
                    continue
                if verdict in ("locked", "relocked"):
                    if verdict == "relocked":
                        log.warning("simulator link re-locked to %s %s", src, self.peer.key)
                    self.sim.accept_peer(src)
                self.handle_sim(m)
                stepped = stepped or mid == M.MAVLINK_MSG_ID_HIL_SENSOR
            if stepped:
                return

    def _read_board(self) -> None:
        """The simulated bus: each TICK is one cycle through the board's drivers (docs/hardware.md §2)."""
        assert self.bus is not None
        for mtype, body in self.bus.receive():
            if mtype == simbus.TICK:
                peer = getattr(self.sim, "peer", None)
                if self.guard is not None and self.guard.proc is None and peer is not None:
                    self.guard.start(peer)  # the simulator's address is known now
                self._board_cycle(int(body), self.sim.last_rx_ns)  # type: ignore[call-overload]
            else:  # MAVLink from the simulator beside the bus (the answer to a forwarded INJECT_FAILURE)
                for m in self._sim_parser.parse(body):  # type: ignore[arg-type]
                    if m.get_msgId() == M.MAVLINK_MSG_ID_COMMAND_ACK and m.command == M.MAV_CMD_INJECT_FAILURE:
                        self._forward_answered(m.result == M.MAV_RESULT_ACCEPTED)
                    else:
                        self.counts["board_mav_ignored"] += 1

    def _done(self, t_us: int) -> None:
        if self.bus is not None:  # the simulated bus: the simulator may step now
            self.bus.done(t_us)

    def _board_cycle(self, t_us: int, event_ns: int) -> None:
        """One cycle through the board's drivers at ``t_us``; ``event_ns`` [ns, CLOCK_REALTIME] when it was due
        (the TICK's arrival, or the clock's deadline), for the wake-up latency."""
        assert self.board is not None
        if t_us == self._last_tick_us:  # resent: this cycle ran, its outputs are written; say so again
            self.counts["duplicate_tick"] += 1
            self._done(t_us)
            return
        self._last_tick_us = t_us
        woke_ns = time.time_ns()
        rx_ns = event_ns
        t0 = time.perf_counter()
        now = time.monotonic()
        v = self.vehicle
        samples = self.board.cycle(t_us)
        self._health_k += 1
        if self._health_k % HEALTH_EVERY == 1 % HEALTH_EVERY:  # the chips' health for the arming check, 10 Hz
            v.set_board_failures(tuple(self.board.failures()))
        if samples.rc is not None:
            v.rc_input(samples.rc)
        if samples.battery is not None:
            v.on_battery(samples.battery)
        if samples.imu is None:  # no IMU data this cycle: the outputs stay as they are (the watchdog judges)
            self._done(t_us)
            self.timing.record((woke_ns - rx_ns) * 1e-3 if rx_ns else 0.0, (time.perf_counter() - t0) * 1e6,
                               self.loop_period_us)
            return
        self._last_sensor_wall = now
        dt_s = (t_us - v.time_us) * 1e-6 if v.time_us >= 0 else DEFAULT_DT_S
        heard = [l.last_gcs_heartbeat_s for l in self.gcs if l.last_gcs_heartbeat_s is not None]
        r: StepResult = v.step(VehicleInputs(samples.imu, samples.mag, samples.baro, dt_s,
                                             now - max(heard) if heard else None))
        self.board.write(r.actuators)
        self._last_cmd = r.actuators
        self._done(t_us)
        self._after_step(r, samples.imu, t0, woke_ns, rx_ns, dt_s)
        if samples.gps is not None:
            self.publish(v.on_gps(samples.gps))

    def handle_sim(self, m) -> None:
        mid = m.get_msgId()
        v = self.vehicle
        if mid == M.MAVLINK_MSG_ID_HIL_SENSOR:
            self.on_sensor(m)
        elif mid == M.MAVLINK_MSG_ID_HIL_GPS:
            s = self.decoder.gps(m, max(v.time_us, 0))
            if s is not None:
                self.publish(v.on_gps(s))
        elif mid == M.MAVLINK_MSG_ID_BATTERY_STATUS:
            b = self.decoder.battery(m, max(v.time_us, 0))
            if b is not None:
                v.on_battery(b)
        elif mid == M.MAVLINK_MSG_ID_RC_CHANNELS:
            f = self.decoder.rc(m, max(v.time_us, 0))
            if f is not None:
                v.rc_input(f)
        elif mid == M.MAVLINK_MSG_ID_HIL_STATE_QUATERNION:
            self.counts["truth_msgs"] += 1  # truth: for logs only, never the estimator
        elif mid == M.MAVLINK_MSG_ID_COMMAND_ACK and m.command == M.MAV_CMD_INJECT_FAILURE:
            self._forward_answered(m.result == M.MAV_RESULT_ACCEPTED)
        else:
            self.counts[f"sim_{m.get_type()}"] += 1
        self._log_first_drops()

    def _forward_answered(self, ok: bool | None) -> None:
        """The simulator's answer to a forwarded INJECT_FAILURE (None: none within FORWARD_TIMEOUT_S): the final
        COMMAND_ACK to the ground station that asked, and a STATUSTEXT saying what happened."""
        if not self._forwarded:
            return
        link, cmd, _ = self._forwarded.popleft()
        result = M.MAV_RESULT_FAILED if ok is None else (M.MAV_RESULT_ACCEPTED if ok else M.MAV_RESULT_DENIED)
        link.send(M.MAVLink_command_ack_message(cmd.command, result, 0, 0, cmd.source[0], cmd.source[1]))
        p = cmd.params
        what = f"unit {p[0]:g} type {p[1]:g} instance {p[2]:g}"
        text = (f"failure injected: {what}" if ok else "failure injection refused by the simulator: " + what
                if ok is not None else "failure injection failed: the simulator did not answer")
        self.publish((Event(max(self.vehicle.time_us, 0), Severity.INFO if ok else Severity.WARNING, text),))

    def _log_first_drops(self) -> None:
        for reason in self.decoder.first_drops:
            log.warning("dropping invalid HIL input: %s (first of its kind; all are counted)", reason)
        self.decoder.first_drops.clear()

    def on_sensor(self, m) -> None:
        status, imu, mag, baro = self.decoder.sensor(m)
        if status == "duplicate":
            self.counts["duplicate_sensor"] += 1
            if self.cached_reply is not None:
                self.sim.send(self.cached_reply)
            return
        if status == "dropped" or imu is None:
            return
        woke_ns = time.time_ns()
        t0 = time.perf_counter()
        now = time.monotonic()
        self._last_sensor_wall = now
        v = self.vehicle
        if status == "reset":
            self.publish(v.on_simulator_reset())
        dt_s = (imu.time_us - v.time_us) * 1e-6 if v.time_us >= 0 else DEFAULT_DT_S
        heard = [l.last_gcs_heartbeat_s for l in self.gcs if l.last_gcs_heartbeat_s is not None]
        r: StepResult = v.step(VehicleInputs(imu, mag, baro, dt_s, now - max(heard) if heard else None))
        reply = encode_actuators(r.actuators, True, self.model, self.sim_writer)
        self.cached_reply = reply
        self.sim.send(reply)
        self._after_step(r, imu, t0, woke_ns, self.sim.last_rx_ns, dt_s)

    def _after_step(self, r: StepResult, imu: ImuSample, t0: float, woke_ns: int, rx_ns: int, dt_s: float) -> None:
        """What follows every control step once its outputs are out, on either platform: the loop's timing
        (wake-up from ``rx_ns``, the event, to ``woke_ns`` [ns, CLOCK_REALTIME]; compute from ``t0``
        [s, perf_counter]), the flight logs, the events."""
        compute_us = (time.perf_counter() - t0) * 1e6
        self.loop_us.append(compute_us)
        self.timing.record((woke_ns - rx_ns) * 1e-3 if rx_ns else 0.0, compute_us, dt_s * 1e6)
        self._n += 1
        v = self.vehicle
        if self.log is not None and self._n % 5 == 0:
            self.log.write(v.snapshot(), r.actuators)
        if self.recorder is not None:
            self.recorder.on_step(v.snapshot, imu, changed=r.heartbeat_due)
        if r.events or r.heartbeat_due:
            self.publish(r.events, r.heartbeat_due)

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
            self._command(link, msg)
        elif mid == M.MAVLINK_MSG_ID_TIMESYNC:
            if msg.tc1 == 0:  # a request: answer with our time (a reply to our own request needs nothing)
                link.send(streams_sensors.timesync_reply(self.vehicle.snapshot(), msg.ts1))
        elif mid == M.MAVLINK_MSG_ID_SET_MODE:
            self._command(link, msg, from_set_mode(msg, self.ident.px4))
        elif mid == M.MAVLINK_MSG_ID_PARAM_REQUEST_LIST:
            self.param_proto.request_list()
        elif mid == M.MAVLINK_MSG_ID_PARAM_REQUEST_READ:
            msgs, why = self.param_proto.request_read(msg)
            self._param_answer(link, msgs, why)
        elif mid == M.MAVLINK_MSG_ID_PARAM_SET:
            msgs, why = self.param_proto.set(msg)
            self._param_answer(link, msgs, why, broadcast=True)
        elif mid in OFFBOARD_IDS:
            self._offboard(link, msg)
        elif mid in (M.MAVLINK_MSG_ID_MISSION_ITEM_INT, M.MAVLINK_MSG_ID_MISSION_ITEM) and msg.current == 2 \
                and getattr(msg, "mission_type", 0) == 0:
            self._guided_waypoint(link, msg)
        elif mid in MISSION_IDS:
            for out in self.mission.handle(msg, self.gcs.index(link), time.monotonic()):
                self.gcs[out.link].send(out.msg)
            self._mission_events()
        elif mid == M.MAVLINK_MSG_ID_MANUAL_CONTROL:
            self._manual(link, msg)
        elif mid == M.MAVLINK_MSG_ID_FILE_TRANSFER_PROTOCOL and link.ftp is not None:
            for reply in link.ftp.handle(msg, time.monotonic()):
                link.send(reply)
        elif mid in LOG_IDS and link.logs is not None:
            for reply in link.logs.handle(msg, time.monotonic()):
                link.send(reply)
        elif mid == M.MAVLINK_MSG_ID_FOLLOW_TARGET:
            # the velocity when flagged, or when the sender filled it without the flag (MAVSDK never sets it);
            # NaN or all-zero unflagged: unknown, the target estimator learns it from the positions
            v = tuple(msg.vel)
            if not msg.est_capabilities & 2 and not any(x != 0.0 for x in v if math.isfinite(x)):
                v = (math.nan, math.nan, math.nan)
            self.vehicle.follow_target(msg.lat * 1e-7, msg.lon * 1e-7, msg.alt, v)
        else:
            link.counts[f"ignored_{msg.get_type()}"] += 1

    def _guided_waypoint(self, link: GcsLink, msg) -> None:
        """ArduPilot's guided waypoint (current = 2): a DO_REPOSITION, answered with MISSION_ACK as ArduPilot does."""
        cmd = guided_waypoint(msg)
        out = self.commands.handle(cmd, time.monotonic())
        ok = out.result == M.MAV_RESULT_ACCEPTED
        link.send(M.MAVLink_mission_ack_message(cmd.source[0], cmd.source[1], M.MAV_MISSION_ACCEPTED if ok
                                                else M.MAV_MISSION_ERROR, 0))
        if not out.duplicate:
            self.publish(out.events, out.heartbeat_due)

    def _mission_events(self) -> None:
        if self.mission.events:
            t = max(self.vehicle.time_us, 0)
            self.publish(tuple(Event(t, Severity.WARNING, text) for text in self.mission.events))
            self.mission.events.clear()

    def _manual(self, link: GcsLink, msg) -> None:
        d = decode_manual_control(msg, max(self.vehicle.time_us, 0), self.sysid)
        if d.input is None:
            link.counts["manual_refused"] += 1
            self._say_once(d.reason)
            return
        for note in d.notes:
            self._say_once(note)
        self.publish(self.arbiter.update(d.input))
        self.vehicle.manual_input(d.input)

    def _command(self, link: GcsLink, msg, cmd: Command | None = None) -> None:
        if cmd is None:
            cmd = from_command_long(msg) if msg.get_msgId() == M.MAVLINK_MSG_ID_COMMAND_LONG else from_command_int(msg)
        self.commands.scheduler = link.scheduler  # SET_MESSAGE_INTERVAL and REQUEST_MESSAGE act on this link (PX4)
        out = self.commands.handle(cmd, time.monotonic())
        if out.action == "forward" and not out.duplicate:
            key = self.peer.key or (0, 0)  # forwarded to the simulator, which owns the failures (PX4: SimulatorMavlink)
            frame = self.sim_writer.pack_message(M.MAVLink_command_long_message(
                key[0], key[1], cmd.command, 0, *cmd.params), self.sim_mav)
            self.sim.send(simbus.mav(frame) if self.bus is not None else frame)  # --board: inside the bus's MAV
            self._forwarded.append((link, cmd, time.monotonic()))
        link.send(M.MAVLink_command_ack_message(cmd.command, out.result, 0, 0, cmd.source[0], cmd.source[1]))
        if out.action in ("reboot", "shutdown") and not out.duplicate:
            self.exit_action, self.stop = out.action, True
        if out.reason and not out.duplicate:
            log.info("command %d from %s: result %d: %s", cmd.command, cmd.source, out.result, out.reason)
        for want in out.send_messages:
            asked = telemetry.build(want, self.vehicle.snapshot(), self.ident, int(time.time() * 1e6))
            if asked is not None:
                link.send(asked)
        for m in out.messages:
            link.send(m)
        if not out.duplicate:
            self.publish(out.events, out.heartbeat_due)

    def _param_answer(self, link: GcsLink, msgs: list, why: str, broadcast: bool = False) -> None:
        for m in msgs:
            for target in (self.gcs if broadcast else [link]):
                target.send(m)
        if why:
            self.publish((Event(max(self.vehicle.time_us, 0), Severity.WARNING, why),))

    def _offboard(self, link: GcsLink, msg) -> None:
        s = self.vehicle.snapshot()
        e = s.estimate
        if e is None:
            link.counts["offboard_refused"] += 1
            return
        ctx = FrameContext(max(s.time_us, 0), e.pos_ned, yaw_from_quat(e.q_ned_frd),
                           FlatEarth(e.origin_lat_deg, e.origin_lon_deg) if math.isfinite(e.origin_lat_deg) else None,
                           e.origin_alt_m, s.home[2] if s.home is not None else math.nan)
        d = decode_offboard(msg, ctx)
        if d.setpoint is None:
            link.counts["offboard_refused"] += 1
            self._say_once(d.reason)
            return
        sp = d.setpoint
        self.vehicle.offboard_setpoint(sp, needs_position=sp.q_ned_frd is None and sp.body_rates_frd is None)

    def _say_once(self, reason: str) -> None:
        """A refusal of a streamed message (20 Hz): said once per kind."""
        if reason not in self._offboard_refusals:
            self._offboard_refusals.add(reason)
            self.publish((Event(max(self.vehicle.time_us, 0), Severity.WARNING, reason),))

    # ------------------------------------------------------------------ output to people
    def say_at_boot(self, text: str, ok: bool) -> None:
        """A start-up statement (the real-time report) as a STATUSTEXT and a log line."""
        self.publish((Event(max(self.vehicle.time_us, 0), Severity.INFO if ok else Severity.ERROR, text),))

    def publish(self, events: tuple[Event, ...], heartbeat_due: bool = False) -> None:
        """STATUSTEXT (and a flight-log line) for each event; a HEARTBEAT at once when arming or mode changed."""
        for ev in events:
            for st in self.texts.messages(ev.severity, ev.text):
                for link in self.gcs:
                    link.send(st)
            if self.log is not None:
                self.log.event(ev.time_us, ev.text)
            if self.recorder is not None:
                self.recorder.on_event(ev.time_us, ev.severity, ev.text)
            log.info("statustext: %s", ev.text)
        if heartbeat_due:
            snap = self.vehicle.snapshot()
            for msg in (telemetry.heartbeat(snap, self.ident), telemetry.build(M.MAVLINK_MSG_ID_CURRENT_MODE, snap,
                                                                               self.ident)):
                for link in self.gcs:
                    link.send(msg)

    def service_gcs(self) -> None:
        """Telemetry due now, queued parameter values, and the FTP and log transfers' next packets."""
        t = time.monotonic()
        for link in self.gcs:
            for server in (link.ftp, link.logs):
                if server is not None:
                    for reply in server.tick(t):
                        link.send(reply)
        for pv in self.param_proto.pending(20):
            for link in self.gcs:
                link.send(pv)
        now = time.monotonic()
        for out in self.mission.tick(now):
            self.gcs[out.link].send(out.msg)
        self._mission_events()
        snap = self.vehicle.snapshot()
        extra = self.reporter.changes(snap)
        if now - self._tick_s >= 1.0:
            self._tick_s = now
            extra += self.reporter.tick()
            extra += self._loop_timing_tick()
            why = self.recorder.pop_error() if self.recorder is not None else None
            if why:  # a full disk: logging stops, the flight goes on, and people are told
                self.publish((Event(max(self.vehicle.time_us, 0), Severity.CRITICAL, f"flight log stopped: {why}"),))
        for msg in extra:
            for link in self.gcs:
                link.send(msg)
        unix_us = int(time.time() * 1e6)
        built: dict[int, object] = {}  # one message per id per pass, shared by the links it is due on
        for link in self.gcs:
            for mid in link.scheduler.due(now):
                if mid not in built:
                    built[mid] = telemetry.build(mid, snap, self.ident, unix_us)
                due = built[mid]
                if due is not None:
                    link.send(due)

    def _loop_timing_tick(self) -> list:
        """Once a second: the loop's timing to the vehicle (the jitter arming check, with --realtime), the ULog
        (``loop_timing``) and the ground links (DEBUG_FLOAT_ARRAY "LOOP_TIME", docs/hardware.md §4)."""
        s = self.timing.summary()
        if self.realtime is not None:
            self.vehicle.set_loop_timing(s.latency_p99_us if s is not None else None, self.realtime)
        if s is None:
            return []
        t = max(self.vehicle.time_us, 0)
        if self.recorder is not None:
            self.recorder.write_records([loop_timing_record(t, s)])
        data = [float(s.count), float(s.misses), s.latency_p50_us, s.latency_p99_us, s.latency_p999_us,
                s.latency_max_us, s.compute_p99_us, float(s.total_misses), *map(float, s.latency_hist)]
        return [M.MAVLink_debug_float_array_message(t, b"LOOP_TIME", 0, data + [0.0] * (58 - len(data)))]

    def timing_stats(self) -> dict:
        s: TimingSummary | None = self.timing.summary()
        return {} if s is None else {f"timing_{k}": v for k, v in s._asdict().items()}

    def close(self) -> None:
        if self.param_file is not None:
            self.param_file.close()
        if self.recorder is not None:
            self.recorder.close()
        if self.tlog is not None:
            self.tlog.close()
        if self.log is not None:
            self.log.close()
        if self.args.stats_file:
            s = sorted(self.loop_us)
            stats = {"steps": len(s), "loop_p50_us": s[len(s) // 2] if s else None,
                     "loop_p99_us": s[min(len(s) - 1, int(0.99 * len(s)))] if s else None,
                     "counts": dict(self.counts), "drops": dict(self.decoder.drops),
                     "gcs": {l.url: dict(l.counts) for l in self.gcs}, "commands": self.commands.counts,
                     "parser_exceptions": self._sim_parser.exceptions + sum(l.parser_exceptions for l in self.gcs),
                     "signing_rejected": dict(self.verifier.rejected) if self.verifier else {},
                     "ulog_records": self.recorder.records_written if self.recorder else None,
                     "ulog_dropped": self.recorder.records_dropped if self.recorder else None,
                     "tlog_dropped": self.tlog.dropped if self.tlog else None,
                     "cpu_process_s": time.process_time(), "cpu_main_thread_s": time.thread_time(),
                     "realtime": self.realtime, **self.timing_stats(),
                     "board": None if self.board is None else {"errors": self.board.errors(),
                                                               "counts": dict(self.board.counts),
                                                               "bus": dict(self.bus.counts) if self.bus else {}}}
            Path(self.args.stats_file).write_text(json.dumps(stats))
        if self.board is not None:
            self.board.stop()  # every output off before the process goes (the one-write stop)
        if self.guard is not None:
            self.guard.close()  # the guard stops the outputs and exits
        self.sim.close()
        for link in self.gcs:
            link.close()






def _load_offboard_script(args: argparse.Namespace) -> OffboardScript | None:
    if not args.offboard_script:
        return None
    if not args.auto_takeoff > 0.0:
        raise SystemExit("--offboard-script needs --auto-takeoff ALT (the script starts once the takeoff is complete)")
    try:
        return OffboardScript.parse(json.loads(Path(args.offboard_script).read_text()))
    except (OSError, UnicodeDecodeError, ValueError) as e:  # json.JSONDecodeError is a ValueError
        raise SystemExit(f"--offboard-script {args.offboard_script}: {e}") from None


