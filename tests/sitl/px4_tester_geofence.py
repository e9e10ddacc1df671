"""PX4's ``AutopilotTesterGeofence`` (test/mavsdk_tests/autopilot_tester_geofence.py, 2026, with what it takes from
``autopilot_tester_loiter.py`` and ``geofence_geometry.py``) on our ``Px4Tester``: the fence upload (polygons and
circles, inclusion and exclusion), Position-mode flight until a failsafe takes over, the Go-to recovery, the Hold
monitor, STATUSTEXT observers, the extremes of the flight measured on the ground truth, and the refusals the
contingency geofence makes.

PX4's tester reads the ground truth from MAVSDK's telemetry; here it is the simulator's truth.csv (the run's own
file, read incrementally while it is written), in the simulator's local frame whose origin is where the vehicle
started. The fence is uploaded relative to MAVSDK's home (the autopilot's first position estimate), so both frames
agree up to the error of that first estimate (well under the 2 m PX4 allows between estimate and truth). Clearances
are signed, positive on the permitted side: the clearance of a point from the fence is the smallest over its shapes
(PX4's ``fence_distance_m``). PX4 observes events; this vehicle says the same in STATUSTEXT, so ``observe_event``
matches STATUSTEXT on the passthrough link.
"""
from __future__ import annotations

import asyncio
import contextlib
import enum
import math
import threading
import time
from collections.abc import AsyncIterator, Callable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from mavsdk.asyncio.plugins.mission_raw import MissionItem as RawItem
from mavsdk.asyncio.plugins.mission_raw import MissionRawError, MissionRawResult
from mavsdk.asyncio.plugins.telemetry import FlightMode
from pymavlink.dialects.v20 import common as m

from tests.sitl.px4_tester import Local, MissionOptions, Px4Tester

# GF_ACTION and GF_CONT_ACTION values (PX4's)
ACTION_WARNING, ACTION_HOLD, ACTION_RETURN, ACTION_LAND = 1, 2, 3, 5
MANUAL_CONTROL_RATE_HZ = 50.0  # the sticks, in vehicle time (px4_tester.send_manual's rate)
PX4_CUSTOM_MAIN_MODE_AUTO, PX4_CUSTOM_SUB_MODE_AUTO_MISSION = 4, 4
# PX4's: "How far inside the fence a recovered vehicle must be on the ground truth, beyond any error of the estimate
# it navigates with."
RECOVERED_DEPTH_M = 10.0
HOLD_CENTRE_MATCH_M = 1.0  # [m] an expected Hold centre is the first target this close to it (PX4's monitor)


class FenceKind(enum.IntEnum):
    """The fence item kinds, by their MAV_CMD (PX4's FenceKind)."""

    POLYGON_INCLUSION = m.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION  # 5001
    POLYGON_EXCLUSION = m.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION  # 5002
    CIRCLE_INCLUSION = m.MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION  # 5003
    CIRCLE_EXCLUSION = m.MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION  # 5004

    @property
    def is_polygon(self) -> bool:
        return self in (FenceKind.POLYGON_INCLUSION, FenceKind.POLYGON_EXCLUSION)

    @property
    def is_inclusion(self) -> bool:
        return self in (FenceKind.POLYGON_INCLUSION, FenceKind.CIRCLE_INCLUSION)


def rectangle(north_min_m: float, north_max_m: float, east_min_m: float,
              east_max_m: float) -> list[tuple[float, float]]:
    """The (north, east) [m] corners of a rectangle along north and east, in PX4's order (SW, NW, NE, SE)."""
    return [(north_min_m, east_min_m), (north_max_m, east_min_m), (north_max_m, east_max_m),
            (north_min_m, east_max_m)]


@dataclass(frozen=True)
class FenceItem:
    """One fence item as PX4's fence-upload tests compare them: command, param1 (vertex count or radius), param3
    (the fence level) and the position in degE7."""

    command: int
    param1: float
    latitude: int
    longitude: int
    level: float = 0.0


@dataclass(frozen=True)
class FenceShape:
    """One fence shape in home-relative (north, east) [m]: a polygon's vertices, or a circle's centre and radius;
    ``contingency``: a contingency geofence area (fence level 1), not part of the emergency geofence whose
    clearance the tester measures (PX4's ``FenceShape(..., contingency=True)``)."""

    kind: FenceKind
    vertices: Sequence[tuple[float, float]] = ()
    center: tuple[float, float] = (0.0, 0.0)
    radius_m: float = 0.0
    contingency: bool = False

    def clearance_m(self, north_m, east_m):
        """[m] signed distance of (north, east) (floats or arrays) from the shape's boundary: positive on the
        permitted side (inside an inclusion, outside an exclusion), negative on the breached side."""
        n, e = np.asarray(north_m, dtype=float), np.asarray(east_m, dtype=float)
        if not self.kind.is_polygon:
            from_centre = np.hypot(n - self.center[0], e - self.center[1])
            out = self.radius_m - from_centre if self.kind.is_inclusion else from_centre - self.radius_m
        else:
            assert len(self.vertices) >= 3, "a polygon needs at least three vertices"
            edge_m = np.full(n.shape, np.inf)
            inside = np.zeros(n.shape, dtype=bool)
            pts = list(self.vertices)
            for (an, ae), (bn, be) in zip(pts, pts[1:] + pts[:1], strict=True):
                dn, de = bn - an, be - ae
                length2 = dn * dn + de * de
                k = np.clip(((n - an) * dn + (e - ae) * de) / length2, 0.0, 1.0) if length2 > 0.0 else 0.0
                edge_m = np.minimum(edge_m, np.hypot(n - an - k * dn, e - ae - k * de))
                # ray cast along +north: the edge straddles this east and lies north of the point
                if ae != be:
                    straddles = (ae > e) != (be > e)
                    north_at = an + (e - ae) * dn / de
                    inside ^= straddles & (n < north_at)
            permitted = inside if self.kind.is_inclusion else ~inside
            out = np.where(permitted, edge_m, -edge_m)
        return float(out) if np.ndim(out) == 0 else out


def fence_clearance_m(shapes: Sequence[FenceShape], north_m, east_m):
    """[m] the clearance from the whole fence: the smallest over its shapes (PX4's fence_distance_m)."""
    out = shapes[0].clearance_m(north_m, east_m)
    for shape in shapes[1:]:
        out = np.minimum(out, shape.clearance_m(north_m, east_m))
    return float(out) if np.ndim(out) == 0 else out


def lat_lon_to_offset(lat0_deg: float, lon0_deg: float, lat_deg: float, lon_deg: float) -> tuple[float, float]:
    """[m] (north, east) of (lat, lon) from (lat0, lon0): the inverse of ground.common.offset_to_lat_lon (the same
    flat-earth map on the WGS84 radii of curvature)."""
    a, e2 = 6378137.0, 6.69437999014e-3
    s = math.sin(math.radians(lat0_deg))
    den = math.sqrt(1.0 - e2 * s * s)
    r_north = a * (1.0 - e2) / den ** 3
    r_east = a / den * math.cos(math.radians(lat0_deg))
    return math.radians(lat_deg - lat0_deg) * r_north, math.radians(lon_deg - lon0_deg) * r_east


class _TruthTail:
    """truth.csv read incrementally (only the rows written since the last read): time [s] and the true north /
    east [m] from where the vehicle started."""

    def __init__(self, path: Path) -> None:
        self.path = path
        self._offset = 0
        self._cols: tuple[int, int, int] | None = None
        self._t: list[float] = []
        self._n: list[float] = []
        self._e: list[float] = []
        self._origin: tuple[float, float] | None = None

    def read(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        with open(self.path, "rb") as f:
            f.seek(self._offset)
            chunk = f.read()
        end = chunk.rfind(b"\n")
        if end >= 0:
            self._offset += end + 1
            for line in chunk[:end].decode().split("\n"):
                if not line or line.startswith("#"):
                    continue
                fields = line.split(",")
                if self._cols is None:
                    self._cols = (fields.index("time_us"), fields.index("pos_n"), fields.index("pos_e"))
                    continue
                i_t, i_n, i_e = self._cols
                north, east = float(fields[i_n]), float(fields[i_e])
                if self._origin is None:
                    self._origin = (north, east)
                self._t.append(float(fields[i_t]) * 1e-6)
                self._n.append(north - self._origin[0])
                self._e.append(east - self._origin[1])
        return np.array(self._t), np.array(self._n), np.array(self._e)


class EventObserver:
    """Set once a STATUSTEXT containing all of ``substrings`` (in any case) has arrived (PX4's observe_event gives an
    event, whose message has PX4's capitals; the STATUSTEXT is ours)."""

    def __init__(self, substrings: tuple[str, ...]) -> None:
        self.substrings = substrings
        self.text: str | None = None  # the first matching text
        self.texts: list[str] = []  # every matching text, in order
        self._set = threading.Event()
        self._chunks: dict[int, list[str]] = {}

    def is_set(self) -> bool:
        return self._set.is_set()

    def on_message(self, x) -> None:
        """Called in the passthrough's reader thread: STATUSTEXT reassembled (MAVLink 2 id / chunk_seq)."""
        if x.get_type() != "STATUSTEXT":
            return
        text = x.text
        if x.id != 0:
            parts = self._chunks.setdefault(x.id, [])
            parts.append(text)
            if len(text) >= 50:
                return
            text = "".join(self._chunks.pop(x.id))
        if all(s.lower() in text.lower() for s in self.substrings):  # PX4's wording, our capitals
            self.texts.append(text)
            if self.text is None:
                self.text = text
            self._set.set()


class Px4TesterGeofence(Px4Tester):
    """The geofence tester: the uploaded fence shapes, and the truth tracked from ``start_tracking``."""

    def __init__(self, sitl) -> None:
        super().__init__(sitl)
        self.fence_shapes: list[FenceShape] = []
        self._track_from_s: float | None = None
        self._manual_task: asyncio.Task | None = None
        self._truth_tail = _TruthTail(self.sitl.log_dir / "truth.csv")
        self._listeners: list[Callable] = []
        self._listeners_lock = threading.Lock()

    # ------------------------------------------------------------------ parameters, fence, missions
    async def set_param_float(self, name: str, value: float) -> None:
        await self.param.set_param_float(name, value)

    async def set_rtl_altitude(self, altitude_m: float) -> None:
        """PX4's set_rtl_altitude: RTL_RETURN_ALT."""
        await self.set_param_float("RTL_RETURN_ALT", altitude_m)

    async def upload_fence(self, shapes: Sequence[FenceShape]) -> None:
        """PX4's upload_fence: the shapes as the fence plan, relative to home (GLOBAL_INT; a polygon's vertices
        with param1 = its vertex count, a circle's centre with param1 = its radius; param3 the fence level, 1 for a
        contingency geofence area (the encoding of PX4's param3 version of test_fence_levels.py); the first item
        current)."""
        if self.home is None:
            await self.store_home()
        items = []
        for shape in shapes:
            points = list(shape.vertices) if shape.kind.is_polygon else [shape.center]
            param1 = float(len(points)) if shape.kind.is_polygon else shape.radius_m
            for n, e in points:
                lat, lon = self._global_ne(n, e)
                items.append(RawItem(len(items), m.MAV_FRAME_GLOBAL_INT, int(shape.kind), 1 if not items else 0, 0,
                                     param1, 0.0, 1.0 if shape.contingency else 0.0, 0.0, round(lat * 1e7),
                                     round(lon * 1e7), 0.0,
                                     m.MAV_MISSION_TYPE_FENCE))
        await self.mission_raw.upload_geofence(items)
        self.fence_shapes = [s for s in shapes if not s.contingency]  # the emergency geofence's, measured
        await self.sleep_for(1.0)  # "PX4 needs time to load the fence"

    async def upload_fence_items(self, items: Sequence[FenceItem]) -> MissionRawResult:
        """PX4's upload_fence_items: the items as the fence plan (GLOBAL_INT, autocontinue 0, the first current,
        as MAVSDK requires); MAVSDK's result (SUCCESS, or the refusal's)."""
        raw = [RawItem(seq=i, frame=m.MAV_FRAME_GLOBAL_INT, command=it.command, current=1 if i == 0 else 0,
                       autocontinue=0, param1=it.param1, param2=0.0, param3=it.level, param4=0.0, x=it.latitude,
                       y=it.longitude, z=0.0, mission_type=m.MAV_MISSION_TYPE_FENCE) for i, it in enumerate(items)]
        try:
            await self.mission_raw.upload_geofence(raw)
            return MissionRawResult.SUCCESS
        except MissionRawError as e:
            return e.result

    async def download_fence_items(self) -> list[FenceItem]:
        """PX4's download_fence_items: the fence plan in force, as FenceItems."""
        return [FenceItem(i.command, i.param1, i.x, i.y, i.param3) for i in await self.mission_raw.download_geofence()]

    async def upload_inclusion_rectangle(self, north_min_m: float, north_max_m: float, east_min_m: float,
                                         east_max_m: float) -> None:
        """One inclusion polygon, the rectangle's 4 corners, as the fence plan."""
        await self.upload_fence([FenceShape(FenceKind.POLYGON_INCLUSION,
                                            rectangle(north_min_m, north_max_m, east_min_m, east_max_m))])

    async def upload_mission_to(self, north_m: float, o: MissionOptions, from_home: bool = False) -> None:
        """A mission of one waypoint north_m north of home (the vehicle takes off to it), at o's altitude;
        ``from_home``: PX4's 2026 form, a waypoint above home first, then the one north of it."""
        await self._upload_mission(([(0.0, 0.0)] if from_home else []) + [(north_m, 0.0)], o)

    async def arm_and_take_off(self, altitude_m: float) -> None:
        await self.set_takeoff_altitude(altitude_m)
        await self.arm()
        await self.takeoff()
        await self.wait_until_altitude(altitude_m, 30.0, 0.5)

    # ------------------------------------------------------------------ commands sent raw (PX4's MAVLink direct)
    async def _command_long(self, command: int, *params: float, timeout_s: float = 3.0) -> int | None:
        """One COMMAND_LONG (no retries), its ACK's result (None: none within timeout_s of wall time)."""
        p = self._pass()
        with p._lock:
            p.acks.clear()
        p.send(m.MAVLink_command_long_message(1, 1, command, 0, *(tuple(params) + (0.0,) * (7 - len(params)))))
        end = time.monotonic() + timeout_s
        while time.monotonic() < end:
            with p._lock:
                hit = [a for a in p.acks if a.command == command]
            if hit:
                return hit[0].result
            await asyncio.sleep(0.01)
        return None

    async def check_arming_is_denied(self) -> None:
        """PX4's check_arming_is_denied: one arming attempt, answered TEMPORARILY_REJECTED."""
        r = await self._command_long(m.MAV_CMD_COMPONENT_ARM_DISARM, 1.0)
        assert r == m.MAV_RESULT_TEMPORARILY_REJECTED, f"arming answered {r}, expected denied"
        assert not await self.tel.armed(), "armed"

    async def select_mission_mode(self) -> None:
        """DO_SET_MODE AUTO.MISSION (selects the mode without starting or arming, as PX4's tester does)."""
        r = await self._command_long(m.MAV_CMD_DO_SET_MODE, float(m.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED),
                                     float(PX4_CUSTOM_MAIN_MODE_AUTO), float(PX4_CUSTOM_SUB_MODE_AUTO_MISSION))
        assert r == m.MAV_RESULT_ACCEPTED, f"mission mode answered {r}"

    async def check_reposition_rejected(self, target: Local, rel_alt_m: float,
                                        reason: str = "Reposition is outside contingency geofence") -> str:
        """PX4's check_reposition_rejected: the Go-to is ACCEPTED by the Commander (command_reposition checks that)
        and Navigator then rejects it. PX4 names the event (navigator_reposition_outside_cont_geofence); ours is
        the STATUSTEXT containing ``reason`` (observe_event), which must come within 5 s (vehicle time). Returns
        its text."""
        with self.observe_event(reason) as rejected:
            await self.command_reposition(target, rel_alt_m)
            await self.poll(rejected.is_set, 5.0, f"STATUSTEXT {reason!r}")
        return rejected.text

    async def command_reposition(self, target: Local, rel_alt_m: float, change_mode: bool = True) -> None:
        """PX4's command_reposition (a Go-to, DO_REPOSITION as COMMAND_INT): its ACK must be ACCEPTED (a REQUIRE;
        PX4's send_command_int asserts it)."""
        lat, lon = self._global(Local(*target))
        flags = float(m.MAV_DO_REPOSITION_FLAGS_CHANGE_MODE) if change_mode else 0.0
        r = await asyncio.to_thread(self._pass().command_int, m.MAV_CMD_DO_REPOSITION, (-1.0, flags, 0.0, math.nan),
                                    round(lat * 1e7), round(lon * 1e7), self.home.absolute_altitude_m + rel_alt_m)
        assert r == m.MAV_RESULT_ACCEPTED, f"DO_REPOSITION to {tuple(target)} answered {r}, expected ACCEPTED"

    async def hold(self) -> None:
        """PX4's hold: MAVSDK's Action.hold."""
        await self.action.hold()

    async def poll_condition_with_timeout(self, pred: Callable[[], object], timeout_s: float) -> bool:
        """PX4's poll_condition_with_timeout: ``pred`` (sync or async) every 20 ms until true or ``timeout_s`` of
        vehicle time passed; whether it became true."""
        try:
            await self.poll(pred, timeout_s, "condition")
            return True
        except AssertionError:
            return False

    # ------------------------------------------------------------------ messages from the vehicle (passthrough)
    def _dispatch(self, x) -> None:
        with self._listeners_lock:
            listeners = list(self._listeners)
        for listener in listeners:
            listener(x)

    @contextlib.contextmanager
    def _listening(self, listener: Callable) -> Iterator[None]:
        """``listener(message)`` is called in the passthrough's reader thread with every message from the vehicle
        while inside."""
        p = self._pass()
        p.on_message = self._dispatch
        with self._listeners_lock:
            self._listeners.append(listener)
        try:
            yield
        finally:
            with self._listeners_lock:
                self._listeners.remove(listener)

    @contextlib.contextmanager
    def observe_event(self, *substrings: str) -> Iterator[EventObserver]:
        """PX4's observe_event: an observer whose ``is_set()`` becomes true once a message containing all of
        ``substrings`` arrives while inside (PX4: an event; here: a STATUSTEXT)."""
        observer = EventObserver(substrings)
        with self._listening(observer.on_message):
            yield observer

    @contextlib.asynccontextmanager
    async def monitor_hold_position(self, expected_center: Local | tuple[float, float] | None = None
                                    ) -> AsyncIterator[tuple[float, float]]:
        """PX4's monitor_hold_position: flight mode HOLD throughout the block, and one unchanged Hold centre, read
        from POSITION_TARGET_GLOBAL_INT (requested with MAV_CMD_REQUEST_MESSAGE at the start, then the stream at
        10 Hz of wall-clock time).
        With ``expected_center`` (north, east of home [m]) targets elsewhere are skipped until one within 1 m of it
        arrives. Yields the first Hold centre (lat, lon) [deg]; afterwards more than one target must have come."""
        centres: list[tuple[int, int]] = []
        failures: list[str] = []
        count = [0]
        lock = threading.Lock()

        def on_target(x) -> None:
            if x.get_type() != "POSITION_TARGET_GLOBAL_INT":
                return
            centre = (int(x.lat_int), int(x.lon_int))
            with lock:
                if not centres:
                    if expected_center is not None:
                        n, e = lat_lon_to_offset(self.home.latitude_deg, self.home.longitude_deg,
                                                 centre[0] * 1e-7, centre[1] * 1e-7)
                        if math.hypot(n - expected_center[0], e - expected_center[1]) > HOLD_CENTRE_MATCH_M:
                            return
                    centres.append(centre)
                count[0] += 1
                if centre != centres[0]:
                    failures.append(f"Hold centre changed from {centres[0]} to {centre} at t={self.now_s():.1f} s")

        def check_mode(mode: FlightMode) -> None:
            if mode != FlightMode.HOLD:
                failures.append(f"flight mode {mode.name} at t={self.now_s():.1f} s, expected HOLD")

        async def follow_mode() -> None:
            async for mode in self.tel.subscribe_flight_mode():
                check_mode(mode)

        assert self.home is not None, "store_home() first"
        mode_task = asyncio.ensure_future(follow_mode())
        try:
            with self._listening(on_target):
                check_mode(await self.tel.flight_mode())
                # PX4's monitor reads MAVSDK's own link, the API port, whose profile streams the target at
                # 10 Hz; this one reads the ground-station port (1 Hz), so it asks that link for the same rate
                await self.send_command_long(m.MAV_CMD_SET_MESSAGE_INTERVAL,
                                             float(m.MAVLINK_MSG_ID_POSITION_TARGET_GLOBAL_INT), 1e5)
                await self.send_command_long(m.MAV_CMD_REQUEST_MESSAGE,
                                             float(m.MAVLINK_MSG_ID_POSITION_TARGET_GLOBAL_INT))
                got = await self.poll_condition_with_timeout(lambda: bool(centres), 5.0)
                assert got, "no Hold position target received" + (
                    f" near {tuple(expected_center)}" if expected_center is not None else "")
                yield centres[0][0] * 1e-7, centres[0][1] * 1e-7
        finally:
            mode_task.cancel()
            with contextlib.suppress(asyncio.CancelledError):
                await mode_task
        assert not failures, f"{len(failures)} Hold checks failed, first: {failures[0]}"
        assert count[0] > 1, "no further Hold position targets received"

    async def check_holds_altitude(self, rel_alt_m: float, tol_m: float, duration_s: float) -> float:
        """PX4's check_holds_altitude: every position sample (10 Hz) for duration_s of vehicle time within
        ``tol_m`` of ``rel_alt_m`` above home (a REQUIRE at the end); the worst deviation [m]."""
        errors: list[str] = []
        worst = [0.0]

        async def follow() -> None:
            await self.tel.set_rate_position_velocity_ned(10.0)
            async for pv in self.tel.subscribe_position_velocity_ned():
                alt_m = -pv.position.down_m
                worst[0] = max(worst[0], abs(alt_m - rel_alt_m))
                if abs(alt_m - rel_alt_m) > tol_m:
                    errors.append(f"relative altitude {alt_m:.1f} m, expected {rel_alt_m:.1f} ± {tol_m:g} m")

        task = asyncio.ensure_future(follow())
        try:
            await self.sleep_for(duration_s)
        finally:
            task.cancel()
            with contextlib.suppress(asyncio.CancelledError):
                await task
        assert not errors, f"{len(errors)} altitude checks failed, first: {errors[0]}"
        return worst[0]

    async def recover_with_reposition(self, target: Local | tuple[float, float], rel_alt_m: float) -> None:
        """PX4's recover_with_reposition: a multicopter outside the fence sent back inside with a Go-to; Hold keeps
        the Go-to target, also once the vehicle is back inside; then it is RECOVERED_DEPTH_M inside (truth)."""
        start_m = self.current_fence_distance_m()
        assert start_m < 0.0, f"Recovery must start outside the fence (truth clearance {start_m:+.2f} m at " \
                              f"t={self.now_s():.2f} s)"
        async with self.keep_manual_control_alive():
            await self.command_reposition(Local(*target), rel_alt_m)
            await self.wait_for_flight_mode(FlightMode.HOLD, 5.0)
            async with self.monitor_hold_position(expected_center=target):
                await self.wait_for_position_ned(
                    lambda pv: math.hypot(pv.position.north_m - target[0], pv.position.east_m - target[1]) < 3.0,
                    45.0)
        self.check_inside_fence(RECOVERED_DEPTH_M)

    # ------------------------------------------------------------------ flight modes and the sticks
    async def wait_for_flight_mode(self, mode: FlightMode, timeout_s: float) -> None:
        async def there() -> bool:
            return await self.tel.flight_mode() == mode
        await self.poll(there, timeout_s, f"flight mode {mode.name}")

    async def check_flight_mode_for(self, mode: FlightMode, seconds: float) -> None:
        """The flight mode stays ``mode`` for ``seconds`` of vehicle time (a REQUIRE)."""
        end = self.now_s() + seconds
        while self.now_s() < end:
            got = await self.tel.flight_mode()
            assert got == mode, f"flight mode {got} at t={self.now_s():.1f} s, expected {mode} for {seconds:g} s"
            await asyncio.sleep(0.02)

    async def fly_in_position_mode_until(self, condition: Callable, forward: float = 0.5, throttle: float = 0.5,
                                         timeout_s: float = 60.0) -> None:
        """Centred sticks, Position mode, then ``forward`` / ``throttle`` at 50 Hz until ``condition()`` (async)
        holds; then the sticks are centred (one message)."""
        await self.manual.set_manual_control_input(0.0, 0.0, 0.5, 0.0)
        await self.manual.start_position_control()
        await self.manual.set_manual_control_input(0.0, 0.0, 0.5, 0.0)
        assert await self.tel.flight_mode() == FlightMode.POSCTL or await self._eventually_posctl(), \
            "not in Position mode"
        start = self.now_s()
        while not await condition():
            assert self.now_s() - start < timeout_s, f"pilot flight condition not met within {timeout_s:g} s"
            await self.manual.set_manual_control_input(forward, 0.0, throttle, 0.0)
            await self.sleep_for(1.0 / MANUAL_CONTROL_RATE_HZ)
        await self.manual.set_manual_control_input(0.0, 0.0, 0.5, 0.0)

    async def _eventually_posctl(self) -> bool:
        try:
            await self.wait_for_flight_mode(FlightMode.POSCTL, 2.0)
            return True
        except AssertionError:
            return False

    async def fly_in_position_mode_until_failsafe(self, mode: FlightMode, forward: float = 0.5,
                                                  throttle: float = 0.5, timeout_s: float = 60.0) -> None:
        """PX4's: the sticks held in Position mode until a failsafe takes over, then its flight mode within 5 s.
        The wait has the sticks centred at 50 Hz: at a speed factor, the wall-clock latency of that wait is long
        enough in vehicle time for COM_RC_LOSS_T (0.5 s) to take the pilot for lost before the case's own
        keep_manual_control_alive begins (PX4's harness, at real time, has the same gap, a few ms long)."""
        async def left() -> bool:
            return await self.tel.flight_mode() != FlightMode.POSCTL
        await self.fly_in_position_mode_until(left, forward, throttle, timeout_s)
        async with self.keep_manual_control_alive():
            await self.wait_for_flight_mode(mode, 5.0)

    @contextlib.asynccontextmanager
    async def keep_manual_control_alive(self) -> AsyncIterator[None]:
        """Centred sticks at 50 Hz (vehicle time) while inside, as a pilot who holds still: the vehicle does not
        take the pilot for lost (NAV_RCL_ACT) while a failsafe mode flies."""
        async def send() -> None:
            while True:
                await self.manual.set_manual_control_input(0.0, 0.0, 0.5, 0.0)
                await self.sleep_for(1.0 / MANUAL_CONTROL_RATE_HZ)
        task = asyncio.ensure_future(send())
        try:
            yield
        finally:
            task.cancel()
            with contextlib.suppress(asyncio.CancelledError):
                await task

    async def wait_until_speed_lower_than(self, speed_m_s: float, timeout_s: float) -> None:
        async def slow() -> bool:
            v = (await self.tel.position_velocity_ned()).velocity
            return math.hypot(v.north_m_s, v.east_m_s) < speed_m_s
        await self.poll(slow, timeout_s, f"horizontal speed below {speed_m_s:g} m/s")

    async def wait_for_position_ned(self, pred: Callable, timeout_s: float) -> None:
        """``pred(position_velocity_ned)`` holds on the estimate within timeout_s."""
        async def ok() -> bool:
            return pred(await self.tel.position_velocity_ned())
        await self.poll(ok, timeout_s, "position condition")

    # ------------------------------------------------------------------ the truth
    def _truth(self, since_s: float | None = None) -> tuple[np.ndarray, np.ndarray]:
        """[m] the true north and east of the vehicle (from where it started), from vehicle time since_s."""
        t, n, e = self._truth_tail.read()
        assert len(t) > 0, "no truth yet"
        if since_s is not None:
            k = int(np.searchsorted(t, since_s))
            n, e = n[k:], e[k:]
        return n, e

    def start_tracking(self) -> None:
        """Record the extremes of the truth from now on."""
        self._track_from_s = self.now_s()

    def reset_tracking_extremes(self) -> None:
        """PX4's: a new observation window from now."""
        self._track_from_s = self.now_s()

    def min_fence_distance_m(self) -> float:
        """[m] the closest the vehicle came to the fence since start_tracking, on the truth (negative: outside)."""
        assert self.fence_shapes and self._track_from_s is not None
        n, e = self._truth(self._track_from_s)
        assert len(n) > 0, "no truth since tracking started"
        return float(np.min(fence_clearance_m(self.fence_shapes, n, e)))

    def max_home_distance_m(self) -> float:
        assert self._track_from_s is not None
        n, e = self._truth(self._track_from_s)
        return float(np.max(np.hypot(n, e)))

    def fence_distance_m(self, lat_deg: float, lon_deg: float) -> float:
        """[m] PX4's fence_distance_m: the signed clearance of a global position (such as a Hold centre) from the
        uploaded fence, in the frame the fence was uploaded in (home)."""
        assert self.fence_shapes and self.home is not None, "no fence uploaded"
        n, e = lat_lon_to_offset(self.home.latitude_deg, self.home.longitude_deg, lat_deg, lon_deg)
        return float(fence_clearance_m(self.fence_shapes, n, e))

    def current_fence_distance_m(self) -> float:
        """[m] the signed clearance of the true position now from the uploaded fence."""
        assert self.fence_shapes, "no fence uploaded"
        n, e = self._truth()
        return float(fence_clearance_m(self.fence_shapes, float(n[-1]), float(e[-1])))

    def check_inside_fence(self, depth_m: float) -> None:
        """PX4's check_inside_fence: more than depth_m inside the fence now (truth)."""
        d = self.current_fence_distance_m()
        assert d > depth_m, f"{d:.1f} m from the fence, expected more than {depth_m:g} m inside"

    def home_distance_m(self) -> float:
        n, e = self._truth()
        return float(math.hypot(n[-1], e[-1]))

    def check_home_within(self, radius_m: float) -> None:
        d = self.home_distance_m()
        assert d < radius_m, f"{d:.1f} m from home (truth), expected within {radius_m:g} m"
