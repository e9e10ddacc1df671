"""PX4's ``AutopilotTester`` (test/mavsdk_tests/autopilot_tester*.cpp) in Python over MAVSDK, for the ported PX4
cases (tests/sitl/test_px4_*.py, docs/testing.md): the same steps, the same limits, the same clock.

PX4's tester measures its timeouts and sleeps in the autopilot's time once connected (``poll_condition_with_timeout``
and ``sleep_for`` read the attitude timestamps), so its cases pass unchanged at a simulation speed factor; here the
simulated clock of the run (``SitlRun.sim_time_s``, the same clock in lockstep) plays that part, so the ported cases
fly at a speed factor too. Catch2's REQUIRE is an ``assert`` (the case stops); its CHECK is ``check`` (the case goes
on and fails at its end: ``finish``). What MAVSDK-Python cannot send (PX4 uses MavlinkPassthrough for COMMAND_INT
DO_REPOSITION and reads HEARTBEAT custom_mode) goes through a pymavlink link on the run's ground-station port, which
the vehicle serves like any ground station's.
"""
from __future__ import annotations

import asyncio
import contextlib
import math
import socket
import threading
import time
from collections.abc import Callable
from typing import NamedTuple

import numpy as np
from mavsdk.asyncio.plugins.action import ActionAsync, ActionError
from mavsdk.asyncio.plugins.failure import FailureAsync, FailureError, FailureResult
from mavsdk.asyncio.plugins.follow_me import FollowMeAsync
from mavsdk.asyncio.plugins.manual_control import ManualControlAsync
from mavsdk.asyncio.plugins.mission import MissionAsync, MissionError, MissionItem, MissionPlan
from mavsdk.asyncio.plugins.mission_raw import MissionItem as RawItem
from mavsdk.asyncio.plugins.mission_raw import MissionRawAsync, MissionRawError
from mavsdk.asyncio.plugins.offboard import OffboardAsync, OffboardError, PositionNedYaw, VelocityNedYaw
from mavsdk.asyncio.plugins.param import ParamAsync
from mavsdk.asyncio.plugins.telemetry import FlightMode, LandedState, TelemetryAsync
from pymavlink.dialects.v20 import common as m

from ground.common import connect, offset_to_lat_lon
from trirotor_sitl.logs import read_csv
from trirotor_sitl.pytest_plugin import SitlRun

PX4_CUSTOM_MAIN_MODE_AUTO, PX4_CUSTOM_SUB_MODE_AUTO_LOITER, PX4_CUSTOM_SUB_MODE_GOTO = 4, 3, 21
POSITION_RATE_HZ = 10.0  # the goto / loiter testers' trajectory monitor rate


class Local(NamedTuple):
    """PX4's LocalCoordinate: north / east of home [m]."""

    north_m: float
    east_m: float


class MissionOptions(NamedTuple):
    """PX4's AutopilotTester::MissionOptions (its defaults)."""

    leg_length_m: float = 20.0
    relative_altitude_m: float = 10.0
    rtl_at_end: bool = False
    fly_through: bool = False


def point_to_line_distance(p: tuple[float, float, float], a: tuple[float, float, float],
                           b: tuple[float, float, float]) -> float:
    """[m] distance of p from the line through a and b (PX4's geometry.point_to_line_distance); |p − a| if a = b."""
    ab = [b[i] - a[i] for i in range(3)]
    ap = [p[i] - a[i] for i in range(3)]
    n2 = sum(x * x for x in ab)
    if n2 == 0.0:
        return math.sqrt(sum(x * x for x in ap))
    k = sum(ap[i] * ab[i] for i in range(3)) / n2
    return math.sqrt(sum((ap[i] - k * ab[i]) ** 2 for i in range(3)))


class Passthrough:
    """MAVSDK's MavlinkPassthrough as PX4's tester uses it: COMMAND_INT out, HEARTBEAT custom_mode in, on a
    pymavlink socket bound to the run's ground-station port (a reader thread; blocking calls run in a thread)."""

    def __init__(self, port: int) -> None:
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", port))
        self.sock.settimeout(0.05)
        self.mav = m.MAVLink(None, srcSystem=245, srcComponent=190)
        self.vehicle: tuple[str, int] | None = None
        self.custom_mode = -1
        self.acks: list = []
        self.on_message: Callable | None = None  # called (in the reader thread) with every message from sysid 1
        self._stop = threading.Event()
        self._lock = threading.Lock()
        self._thread = threading.Thread(target=self._read, name="px4-passthrough", daemon=True)
        self._thread.start()

    def _read(self) -> None:
        parser = m.MAVLink(None)
        parser.robust_parsing = True
        while not self._stop.is_set():
            try:
                data, addr = self.sock.recvfrom(65535)
            except (TimeoutError, OSError):
                continue
            self.vehicle = addr
            for x in parser.parse_buffer(data) or []:
                if self.on_message is not None and x.get_srcSystem() == 1:
                    self.on_message(x)
                if x.get_type() == "HEARTBEAT" and x.get_srcSystem() == 1 and x.get_srcComponent() == 1:
                    self.custom_mode = x.custom_mode
                elif x.get_type() == "COMMAND_ACK":
                    with self._lock:
                        self.acks.append(x)

    def command_int(self, cmd: int, params: tuple[float, float, float, float], x: int, y: int, z: float,
                    timeout_s: float = 3.0) -> int | None:
        """Send COMMAND_INT (MAV_FRAME_GLOBAL_INT, as PX4's tester) and return its ACK's result (None: no ACK within
        timeout_s of wall time; MAVSDK would retry, this does not need to on 127.0.0.1)."""
        end = time.monotonic() + 5.0
        while self.vehicle is None and time.monotonic() < end:
            time.sleep(0.02)
        assert self.vehicle is not None, "no HEARTBEAT from the vehicle on the ground-station port"
        with self._lock:
            self.acks.clear()
        msg = m.MAVLink_command_int_message(1, 1, m.MAV_FRAME_GLOBAL_INT, cmd, 0, 0, *params, x, y, z)
        self.sock.sendto(msg.pack(self.mav), self.vehicle)
        return self._ack_of(cmd, timeout_s)

    def _ack_of(self, cmd: int, timeout_s: float) -> int | None:
        """The result of the first COMMAND_ACK for ``cmd`` within timeout_s of wall time (None: none came)."""
        end = time.monotonic() + timeout_s
        while time.monotonic() < end:
            with self._lock:
                hit = [a for a in self.acks if a.command == cmd]
            if hit:
                return hit[0].result
            time.sleep(0.01)
        return None

    def command_long(self, cmd: int, params: tuple[float, ...], timeout_s: float = 3.0) -> int | None:
        """Send COMMAND_LONG (param1..7, missing ones 0) and return its ACK's result (None: no ACK within
        timeout_s of wall time)."""
        with self._lock:
            self.acks.clear()
        p = (tuple(params) + (0.0,) * 7)[:7]
        self.send(m.MAVLink_command_long_message(1, 1, cmd, 0, *p))
        return self._ack_of(cmd, timeout_s)

    def send(self, msg) -> None:
        """Send one message to the vehicle (once it has been heard)."""
        end = time.monotonic() + 5.0
        while self.vehicle is None and time.monotonic() < end:
            time.sleep(0.02)
        assert self.vehicle is not None, "no HEARTBEAT from the vehicle on the ground-station port"
        self.sock.sendto(msg.pack(self.mav), self.vehicle)

    def close(self) -> None:
        self._stop.set()
        self._thread.join(1.0)
        self.sock.close()


class Px4Tester:
    """One PX4 test case's tester against a started SITL (``SitlRun``)."""

    def __init__(self, sitl: SitlRun) -> None:
        self.sitl = sitl
        self.failures: list[str] = []  # failed CHECKs
        self.arm_refusals: list[str] = []
        self.waypoints_ned: list[tuple[float, float, float]] = []  # the uploaded mission's items, local NED [m]
        self._tasks: list[asyncio.Future] = []
        self.home = None
        self._mavsdk = None
        self.passthrough: Passthrough | None = None

    # ------------------------------------------------------------------ PX4's clock and Catch2's CHECK
    def now_s(self) -> float:
        """[s] the vehicle's (simulated) time."""
        return self.sitl.sim_time_s()

    async def sleep_for(self, seconds: float) -> None:
        """PX4's sleep_for: ``seconds`` of the vehicle's time."""
        await self.sitl.async_wait_until(lambda: False, seconds)

    async def poll(self, pred: Callable[[], object], timeout_s: float, what: str) -> None:
        """PX4's REQUIRE(poll_condition_with_timeout(pred, timeout)): ``pred`` (sync or async) every 20 ms until
        true, else fail after ``timeout_s`` of vehicle time."""
        end = self.now_s() + timeout_s
        while True:
            r = pred()
            if asyncio.iscoroutine(r):
                r = await r
            if r:
                return
            assert self.now_s() < end, f"timed out after {timeout_s:g} s (vehicle time): {what}"
            await asyncio.sleep(0.02)

    def check(self, ok: bool, what: str) -> None:
        """Catch2's CHECK: record a failure and go on."""
        if not ok:
            self.failures.append(what)

    def truth_distance_from_home(self, at_s: float | None = None) -> float:
        """[m] the true horizontal distance from where the vehicle started (PX4's check_home_within /
        check_home_not_within read MAVSDK's ground truth; here the simulator's truth.csv), at vehicle time at_s
        (None: the last sample)."""
        cols, _ = read_csv(self.sitl.log_dir / "truth.csv")
        t = cols["time_us"]
        i = len(t) - 1 if at_s is None else min(int(np.searchsorted(t, at_s * 1e6)), len(t) - 1)
        return math.hypot(cols["pos_n"][i] - cols["pos_n"][0], cols["pos_e"][i] - cols["pos_e"][0])

    def finish(self) -> None:
        """The end of the case: every CHECK must have held."""
        assert not self.failures, f"{len(self.failures)} CHECK(s) failed, first: {self.failures[:3]}"

    # ------------------------------------------------------------------ connection and readiness
    async def connect(self) -> None:
        self._mavsdk, system = await connect(self.sitl.api_url, timeout_s=25.0)
        self.system = system  # for plugins a case makes itself (PX4's get_system())
        self.tel, self.action = TelemetryAsync(system), ActionAsync(system)
        self.mission, self.param = MissionAsync(system), ParamAsync(system)
        self.mission_raw = MissionRawAsync(system)
        self.offboard, self.manual = OffboardAsync(system), ManualControlAsync(system)
        self.failure = FailureAsync(system)
        self.follow_me = FollowMeAsync(system)

    async def close(self) -> None:
        for task in self._tasks:
            task.cancel()
        if self.passthrough is not None:
            self.passthrough.close()
        if self._mavsdk is not None:
            self._mavsdk.destroy()

    async def wait_until_ready(self) -> None:
        """health_all_ok within 30 s, then is_armable within 45 s (PX4's tester, 2026)."""
        await self.poll(self.tel.health_all_ok, 30.0, "health all ok")

        async def armable() -> bool:
            return (await self.tel.health()).is_armable
        await self.poll(armable, 45.0, "armable")

    async def store_home(self) -> None:
        async def valid() -> bool:
            h = await self.tel.home()
            self.home = h
            return math.isfinite(h.latitude_deg) and math.isfinite(h.longitude_deg)
        await self.poll(valid, 10.0, "home position")

    async def set_takeoff_altitude(self, altitude_m: float) -> None:
        await self.action.set_takeoff_altitude(altitude_m)
        self.check(abs(await self.action.get_takeoff_altitude() - altitude_m) < 1e-3, "takeoff altitude read back")

    async def set_param_int(self, name: str, value: int) -> None:
        await self.param.set_param_int(name, value)

    async def set_param_float(self, name: str, value: float) -> None:
        await self.param.set_param_float(name, value)

    async def set_height_source(self, source: int) -> None:
        """PX4's set_height_source: EKF2_HGT_REF (0 baro, 1 GNSS)."""
        await self.set_param_int("EKF2_HGT_REF", source)

    async def set_rc_loss_exception(self, bit: int) -> None:
        """PX4's set_rc_loss_exception: COM_RCL_EXCEPT = 1 << bit (0 mission, 1 hold, 2 offboard)."""
        await self.set_param_int("COM_RCL_EXCEPT", 1 << bit)

    # ------------------------------------------------------------------ offboard, manual control, failures
    async def _start_offboard_with_retry(self, resend) -> None:
        """Up to 10 tries of Offboard.start, resending the setpoint between them (20 ms of wall time)."""
        for _ in range(10):
            try:
                await self.offboard.start()
                return
            except OffboardError:
                await resend()
                await asyncio.sleep(0.02)
        await self.offboard.start()  # the last try: its error fails the case (REQUIRE)

    async def offboard_goto(self, target: PositionNedYaw, acceptance_radius_m: float, timeout_s: float) -> None:
        """PX4's offboard_goto: position setpoint, offboard started, then (a CHECK) within the radius (3D, estimate)
        inside the timeout."""
        await self.offboard.set_position_ned(target)
        await self._start_offboard_with_retry(lambda: self.offboard.set_position_ned(target))
        end = self.now_s() + timeout_s
        while True:
            p = (await self.tel.position_velocity_ned()).position
            d = math.dist((p.north_m, p.east_m, p.down_m), (target.north_m, target.east_m, target.down_m))
            if d < acceptance_radius_m:
                return
            if self.now_s() >= end:
                self.check(False, f"offboard goto {target}: {d:.2f} m away after {timeout_s:g} s")
                return
            await asyncio.sleep(0.02)

    async def offboard_land(self) -> None:
        """PX4's offboard_land: velocity setpoint 1 m/s down, yaw 0; the vehicle stays in offboard."""
        await self.offboard.set_velocity_ned(VelocityNedYaw(0.0, 0.0, 1.0, 0.0))

    async def send_manual(self, x: float, y: float, z: float, r: float, seconds: float,
                          until: Callable | None = None) -> None:
        """MANUAL_CONTROL at 50 Hz for ``seconds`` of vehicle time (PX4's loops of set_manual_control_input and
        sleep_for(20 ms)); ``until`` (async) ends it early."""
        for _ in range(round(seconds * 50)):
            await self.manual.set_manual_control_input(x, y, z, r)
            await self.sleep_for(0.02)
            if until is not None and await until():
                return

    @contextlib.asynccontextmanager
    async def manual_control_stream(self, x: float, y: float, z: float, r: float):
        """PX4's manual_control_stream: MANUAL_CONTROL sent continuously (50 Hz of vehicle time, paced on the
        wall clock at the run's speed factor) from a background task while the block runs; it yields the setter
        for new stick values."""
        sticks = [x, y, z, r]
        period_s = 0.02 / max(self.sitl.speed, 1.0)

        async def stream() -> None:
            while True:
                await self.manual.set_manual_control_input(*sticks)
                await asyncio.sleep(period_s)

        def set_sticks(x: float, y: float, z: float, r: float) -> None:
            sticks[:] = [x, y, z, r]
        task = asyncio.ensure_future(stream())
        try:
            yield set_sticks
        finally:
            task.cancel()

    async def send_command_long(self, cmd: int, *params: float,
                                expected_result: int = m.MAV_RESULT_ACCEPTED) -> None:
        """PX4's send_command_long: COMMAND_LONG through MAVLink direct; REQUIRE the ACK's result."""
        r = await asyncio.to_thread(self._pass().command_long, cmd, params)
        assert r == expected_result, f"command {cmd} answered {r}, expected {expected_result}"

    async def wait_for_flight_mode(self, mode: FlightMode, timeout_s: float) -> None:
        async def there() -> bool:
            return await self.tel.flight_mode() == mode
        await self.poll(there, timeout_s, f"flight mode {mode.name}")

    async def inject_failure(self, unit, ftype, instance: int) -> FailureResult:
        try:
            await self.failure.inject(unit, ftype, instance)
            return FailureResult.SUCCESS
        except FailureError as e:
            return e.result

    # ------------------------------------------------------------------ actions
    async def arm(self) -> None:
        """PX4's tester retries arming for 30 s ("is_armable can briefly flicker"); every refusal is kept in
        ``arm_refusals`` (tests/sitl/test_readiness.py holds this vehicle to arming at the first try)."""
        async def try_arm() -> bool:
            try:
                await self.action.arm()
                return True
            except ActionError as e:
                self.arm_refusals.append(str(e))
                return False
        await self.poll(try_arm, 30.0, "armed")

    async def takeoff(self) -> None:
        await self.action.takeoff()

    async def land(self) -> None:
        await self.action.land()

    async def execute_rtl(self) -> None:
        await self.action.return_to_launch()

    async def change_speed(self, speed_m_s: float) -> None:
        await self.action.set_current_speed(speed_m_s)

    async def wait_until_hovering(self) -> None:
        async def in_air() -> bool:
            return await self.tel.landed_state() == LandedState.IN_AIR
        await self.poll(in_air, 45.0, "landed state IN_AIR")

    async def wait_until_altitude(self, rel_altitude_m: float, timeout_s: float, delta_m: float) -> None:
        async def there() -> bool:
            return abs(rel_altitude_m + (await self.tel.position_velocity_ned()).position.down_m) <= delta_m
        await self.poll(there, timeout_s, f"altitude {rel_altitude_m:g} ± {delta_m:g} m")

    async def wait_until_disarmed(self, timeout_s: float = 60.0) -> None:
        async def disarmed() -> bool:
            return not await self.tel.armed()
        await self.poll(disarmed, timeout_s, "disarmed")

    # ------------------------------------------------------------------ missions
    def _global_ne(self, north_m: float, east_m: float) -> tuple[float, float]:
        return self._global(Local(north_m, east_m))

    def _global(self, c: Local) -> tuple[float, float]:
        assert self.home is not None, "store_home() first"
        return offset_to_lat_lon(self.home.latitude_deg, self.home.longitude_deg, c.north_m, c.east_m)

    async def _upload_mission(self, local: list[tuple[float, float]], o: MissionOptions) -> None:
        if self.home is None:
            await self.store_home()
        items = []
        for n, e in local:
            lat, lon = self._global(Local(n, e))
            items.append(MissionItem(latitude_deg=lat, longitude_deg=lon, relative_altitude_m=o.relative_altitude_m,
                                     is_fly_through=o.fly_through))
        await self.mission.set_return_to_launch_after_mission(o.rtl_at_end)
        await self.mission.upload_mission(MissionPlan(items))
        self.waypoints_ned = [(n, e, -o.relative_altitude_m) for n, e in local]
        await self.sleep_for(1.0)  # "PX4 needs time to realize that it now has a mission available"

    async def prepare_square_mission(self, o: MissionOptions) -> None:
        leg = o.leg_length_m
        await self._upload_mission([(leg, 0.0), (leg, leg), (0.0, leg)], o)

    async def prepare_straight_mission(self, o: MissionOptions) -> None:
        await self._upload_mission([(i * o.leg_length_m, 0.0) for i in range(5)], o)

    async def prepare_multicopter_mission_with_do_jump(self, o: MissionOptions, jump_repeats: int) -> int:
        """PX4's mission with a DO_JUMP (item 3) back to waypoint 1, landing at the end: take-off, (leg, 0),
        (leg, leg), DO_JUMP 1 × jump_repeats, (0, leg), land at home, all GLOBAL_RELATIVE_ALT; the jump's index."""
        if self.home is None:
            await self.store_home()
        alt, leg, jump_index = o.relative_altitude_m, o.leg_length_m, 3

        def position_item(seq: int, command: int, n: float, e: float, z: float, current: int = 0) -> RawItem:
            lat, lon = self._global(Local(n, e))
            return RawItem(seq, m.MAV_FRAME_GLOBAL_RELATIVE_ALT, command, current, 1, 0.0, 0.0, 0.0, 0.0,
                           round(lat * 1e7), round(lon * 1e7), z, m.MAV_MISSION_TYPE_MISSION)
        items = [position_item(0, m.MAV_CMD_NAV_TAKEOFF, 0.0, 0.0, alt, current=1),
                 position_item(1, m.MAV_CMD_NAV_WAYPOINT, leg, 0.0, alt),
                 position_item(2, m.MAV_CMD_NAV_WAYPOINT, leg, leg, alt),
                 RawItem(jump_index, m.MAV_FRAME_MISSION, m.MAV_CMD_DO_JUMP, 0, 1, 1.0, float(jump_repeats), 0.0,
                         0.0, 0, 0, 0.0, m.MAV_MISSION_TYPE_MISSION),
                 position_item(4, m.MAV_CMD_NAV_WAYPOINT, 0.0, leg, alt),
                 position_item(5, m.MAV_CMD_NAV_LAND, 0.0, 0.0, 0.0)]
        await self.mission_raw.upload_mission(items)
        self.waypoints_ned = [(0.0, 0.0, -alt), (leg, 0.0, -alt), (leg, leg, -alt), (0.0, leg, -alt)]
        await self.sleep_for(1.0)  # "PX4 needs time to realize that it now has a mission available"
        return jump_index

    async def start_mission_raw_and_wait_for_sequence(self, sequence_number: int, timeout_s: float = 180) -> None:
        await self.mission_raw.start_mission()

        async def reached() -> bool:
            return (await self.mission_raw.mission_progress()).current >= sequence_number
        await self.poll(reached, timeout_s, f"mission item {sequence_number} reached")

    async def start_and_wait_for_mission_sequence(self, sequence_number: int) -> None:
        """PX4's start_and_wait_for_mission_sequence: start the mission, then its progress reaches
        ``sequence_number`` within 60 s."""
        await self.mission.start_mission()

        async def reached() -> bool:
            return (await self.mission.mission_progress()).current >= sequence_number
        await self.poll(reached, 60.0, f"mission sequence {sequence_number}")

    async def execute_mission_and_fail(self, unit, ftype, must_finish: bool) -> dict:
        """PX4's execute_mission_and_lose_gps / _lose_mag / _lose_baro / _get_mag_stuck / _get_baro_stuck:
        SYS_FAILURE_EN 1, start and wait for sequence 1, inject the failure (a CHECK that it succeeded); for the
        continue cases the mission then finishes within 90 s. Returns when the failure went in and how long the
        mission took after it [s, vehicle time]."""
        await self.set_param_int("SYS_FAILURE_EN", 1)
        await self.start_and_wait_for_mission_sequence(1)
        result = await self.inject_failure(unit, ftype, 0)
        self.check(result == FailureResult.SUCCESS, f"failure injection returned {result}")
        out = {"inject_s": self.now_s()}
        if must_finish:  # "We except the mission to continue without ... just fine."
            async def finished() -> bool:
                try:
                    return await self.mission.is_mission_finished()
                except MissionError:
                    return False
            await self.poll(finished, 90.0, "mission finished")
            out["finished_s"] = self.now_s() - out["inject_s"]
        return out

    def send_set_current_mission_item(self, index: int) -> None:
        """One MISSION_SET_CURRENT, as PX4's tester sends it through MAVLink direct (MAVSDK's own would re-send
        until MISSION_CURRENT echoes a DO_JUMP's index, which a navigator that resolves the jump never does)."""
        if self.passthrough is None:
            self.passthrough = Passthrough(self.sitl.gcs_port)
        self.passthrough.send(m.MAVLink_mission_set_current_message(1, 1, index))

    async def execute_mission_raw(self) -> None:
        await self.mission_raw.start_mission()

        async def finished() -> bool:
            try:
                return await self.mission_raw.is_mission_finished()
            except MissionRawError:
                return False
        await self.poll(finished, 300.0, "mission finished")

    async def execute_mission(self) -> None:
        """Start (retried for 3 s), then finished within 500 s (PX4's tester)."""
        async def start() -> bool:
            try:
                await self.mission.start_mission()
                return True
            except MissionError:
                return False
        await self.poll(start, 3.0, "mission started")

        async def finished() -> bool:
            try:
                return await self.mission.is_mission_finished()
            except MissionError:
                return False
        await self.poll(finished, 500.0, "mission finished")

    def check_tracks_mission(self, corridor_radius_m: float) -> Callable[[], float]:
        """PX4's check_tracks_mission: while flying to item i (0 < i < total) the vehicle's position stays within
        ``corridor_radius_m`` of the line through items i−1 and i (5 Hz samples); returns the stop function."""
        wps = self.waypoints_ned
        progress = [0, 0]

        async def follow_progress() -> None:
            async for p in self.mission.subscribe_mission_progress():
                progress[0], progress[1] = p.current, p.total
        self._tasks.append(asyncio.ensure_future(follow_progress()))

        def distance(pv) -> float:
            i, total = progress
            if not 0 < i < total:
                return 0.0
            return point_to_line_distance((pv.position.north_m, pv.position.east_m, pv.position.down_m),
                                          wps[i - 1], wps[i])
        return self._monitor(distance, corridor_radius_m, "distance to the mission track", strict=True)

    def check_mission_item_speed_above(self, item_index: int, min_speed_m_s: float) -> Callable[[], float]:
        """PX4's check_mission_item_speed_above: every horizontal speed sample while flying to ``item_index`` is
        above ``min_speed_m_s``; returns the stop function (it gives the slowest such sample)."""
        progress = [0]

        async def follow_progress() -> None:
            async for p in self.mission.subscribe_mission_progress():
                progress[0] = p.current
        self._tasks.append(asyncio.ensure_future(follow_progress()))

        def speed(pv) -> float:
            if progress[0] != item_index:
                return math.inf
            return math.hypot(pv.velocity.north_m_s, pv.velocity.east_m_s)
        return self._monitor(speed, min_speed_m_s, f"speed to item {item_index}", at_least=True, strict=True)

    # ------------------------------------------------------------------ trajectory monitors (PX4's checks)
    async def start_checking_altitude(self, max_deviation_m: float) -> Callable[[], float]:
        """PX4's start_checking_altitude: CHECK |down − down at the start| ≤ max_deviation_m on every
        position_velocity_ned sample until stopped; returns the stop function (it gives the worst deviation)."""
        target = (await self.tel.position_velocity_ned()).position.down_m
        return self._monitor(lambda pv: abs(target - pv.position.down_m), max_deviation_m, "altitude deviation")

    def _monitor(self, value: Callable, limit: float, what: str, at_least: bool = False,
                 strict: bool = False) -> Callable[[], float]:
        """CHECK ``value(sample)`` against ``limit`` on every position_velocity_ned sample (10 Hz) until the
        returned stop function is called (it gives the worst value); ``strict``: < / > (PX4's speed and track
        checks), else ≤ / ≥."""
        worst = [math.inf if at_least else 0.0]

        def ok(v: float) -> bool:
            if at_least:
                return v > limit if strict else v >= limit
            return v < limit if strict else v <= limit

        async def follow() -> None:
            await self.tel.set_rate_position_velocity_ned(POSITION_RATE_HZ)
            async for pv in self.tel.subscribe_position_velocity_ned():
                v = value(pv)
                worst[0] = min(worst[0], v) if at_least else max(worst[0], v)
                self.check(ok(v), f"{what} {v:.3f} vs limit {limit:g} at t={self.now_s():.2f} s")

        task = asyncio.ensure_future(follow())
        self._tasks.append(task)

        def stop() -> float:
            task.cancel()
            return worst[0]
        return stop

    async def _monitor_for(self, value: Callable, limit: float, seconds: float, what: str,
                           at_least: bool = False) -> float:
        stop = self._monitor(value, limit, what, at_least)
        await self.sleep_for(seconds)
        return stop()

    @staticmethod
    def horizontal_distance(pv, c: Local) -> float:
        return math.hypot(pv.position.north_m - c.north_m, pv.position.east_m - c.east_m)

    async def current_local_position(self) -> Local:
        p = (await self.tel.position_velocity_ned()).position
        return Local(p.north_m, p.east_m)

    async def check_stays_within(self, centre: Local, max_radius_m: float, seconds: float) -> float:
        return await self._monitor_for(lambda pv: self.horizontal_distance(pv, centre), max_radius_m, seconds,
                                       "distance from the centre")

    async def check_never_reaches(self, point: Local, min_dist_m: float, seconds: float) -> float:
        return await self._monitor_for(lambda pv: self.horizontal_distance(pv, point), min_dist_m, seconds,
                                       "distance from the point", at_least=True)

    async def check_max_horizontal_speed(self, max_speed_m_s: float, seconds: float) -> float:
        return await self._monitor_for(lambda pv: math.hypot(pv.velocity.north_m_s, pv.velocity.east_m_s),
                                       max_speed_m_s, seconds, "horizontal speed")

    async def wait_until_reaches(self, target: Local, acceptance_radius_m: float, timeout_s: float) -> None:
        async def there() -> bool:
            return self.horizontal_distance(await self.tel.position_velocity_ned(), target) <= acceptance_radius_m
        await self.poll(there, timeout_s, f"within {acceptance_radius_m:g} m of {target}")

    # ------------------------------------------------------------------ DO_REPOSITION and nav state (passthrough)
    def _pass(self) -> Passthrough:
        if self.passthrough is None:
            self.passthrough = Passthrough(self.sitl.gcs_port)
        return self.passthrough

    async def _reposition(self, x: int, y: int, z: float, change_mode: bool) -> None:
        flags = float(m.MAV_DO_REPOSITION_FLAGS_CHANGE_MODE) if change_mode else 0.0
        r = await asyncio.to_thread(self._pass().command_int, m.MAV_CMD_DO_REPOSITION,
                                    (-1.0, flags, 0.0, math.nan), x, y, z)
        self.check(r == m.MAV_RESULT_ACCEPTED, f"DO_REPOSITION answered {r}")

    async def command_reposition(self, target: Local, rel_alt_m: float, change_mode: bool = True) -> None:
        lat, lon = self._global(target)
        await self._reposition(round(lat * 1e7), round(lon * 1e7), self.home.absolute_altitude_m + rel_alt_m,
                               change_mode)

    async def command_hold_here(self) -> None:
        """DO_REPOSITION with lat/lon INT32_MAX and alt NaN: QGroundControl's Pause."""
        await self._reposition(2 ** 31 - 1, 2 ** 31 - 1, math.nan, True)

    async def wait_until_nav_state(self, main: int, sub: int, timeout_s: float) -> None:
        p = self._pass()

        def matches() -> bool:
            c = p.custom_mode
            return c >= 0 and (c >> 16) & 0xFF == main and (c >> 24) & 0xFF == sub
        await self.poll(matches, timeout_s, f"nav state {main}/{sub} (last custom_mode {p.custom_mode:#x})")


async def run_case(sitl: SitlRun, case: Callable, connect: bool = False, tester: type = Px4Tester) -> dict:
    """One PX4 case with its own tester (``tester``: Px4Tester or a subclass such as the geofence tester):
    ``await case(tester)`` (after ``connect`` when asked), the tester closed whatever happens, then every CHECK must
    have held (``finish``, PX4's end of a TEST_CASE). The case's result dict, with ``end_s``, the vehicle time [s]
    when the case ended."""
    t = tester(sitl)
    try:
        if connect:
            await t.connect()
        out = await case(t)
        out["end_s"] = t.now_s()
    finally:
        await t.close()
    t.finish()
    return out
