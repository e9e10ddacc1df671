"""PX4's ``AutopilotTesterGeofence`` (test/mavsdk_tests/autopilot_tester_geofence.py, 2026) on our ``Px4Tester``:
the fence upload, Position-mode flight until a failsafe takes over, the extremes of the flight measured on the
ground truth, and the refusals the contingency geofence makes.

PX4's tester reads the ground truth from MAVSDK's telemetry; here it is the simulator's truth.csv (the run's own
file, read while it is written), in the simulator's local frame whose origin is where the vehicle started. The
fence is uploaded relative to MAVSDK's home (the autopilot's first position estimate), so both frames agree up to
the error of that first estimate (well under the 2 m PX4 allows between estimate and truth). Clearances are signed:
positive inside the uploaded inclusion rectangle, negative outside.
"""
from __future__ import annotations

import asyncio
import contextlib
import math
import time
from collections.abc import AsyncIterator, Callable

import numpy as np
from mavsdk.asyncio.plugins.mission_raw import MissionItem as RawItem
from mavsdk.asyncio.plugins.telemetry import FlightMode
from pymavlink.dialects.v20 import common as m

from tests.sitl.px4_tester import Local, MissionOptions, Px4Tester
from trirotor_sitl.logs import read_csv

# GF_ACTION and GF_CONT_ACTION values (PX4's)
ACTION_WARNING, ACTION_HOLD, ACTION_RETURN, ACTION_LAND = 1, 2, 3, 5
MANUAL_CONTROL_RATE_HZ = 50.0  # the sticks, in vehicle time (px4_tester.send_manual's rate)
PX4_CUSTOM_MAIN_MODE_AUTO, PX4_CUSTOM_SUB_MODE_AUTO_MISSION = 4, 4


def rectangle_clearance_m(rect: tuple[float, float, float, float], north_m: float, east_m: float) -> float:
    """[m] signed distance of (north, east) from the edge of rect = (north_min, north_max, east_min, east_max):
    positive inside, negative outside."""
    n0, n1, e0, e1 = rect
    inside = min(north_m - n0, n1 - north_m, east_m - e0, e1 - east_m)
    if inside >= 0.0:
        return inside
    dn = max(n0 - north_m, 0.0, north_m - n1)
    de = max(e0 - east_m, 0.0, east_m - e1)
    return -math.hypot(dn, de)


class Px4TesterGeofence(Px4Tester):
    """The geofence tester: one uploaded inclusion rectangle, and the truth tracked from ``start_tracking``."""

    def __init__(self, sitl) -> None:
        super().__init__(sitl)
        self.fence_rect: tuple[float, float, float, float] | None = None
        self._track_from_s: float | None = None
        self._manual_task: asyncio.Task | None = None

    # ------------------------------------------------------------------ parameters, fence, missions
    async def set_param_float(self, name: str, value: float) -> None:
        await self.param.set_param_float(name, value)

    async def set_rtl_altitude(self, altitude_m: float) -> None:
        """PX4's set_rtl_altitude: RTL_RETURN_ALT."""
        await self.set_param_float("RTL_RETURN_ALT", altitude_m)

    async def upload_inclusion_rectangle(self, north_min_m: float, north_max_m: float, east_min_m: float,
                                         east_max_m: float) -> None:
        """One inclusion polygon, the rectangle's 4 corners (GLOBAL_INT, param1 = 4), as the fence plan."""
        if self.home is None:
            await self.store_home()
        corners = [(north_min_m, east_min_m), (north_max_m, east_min_m), (north_max_m, east_max_m),
                   (north_min_m, east_max_m)]
        items = []
        for k, (n, e) in enumerate(corners):
            lat, lon = self._global_ne(n, e)
            items.append(RawItem(k, m.MAV_FRAME_GLOBAL_INT, m.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION,
                                 1 if k == 0 else 0, 0, 4.0, 0.0, 0.0, 0.0, round(lat * 1e7), round(lon * 1e7), 0.0,
                                 m.MAV_MISSION_TYPE_FENCE))
        await self.mission_raw.upload_geofence(items)
        self.fence_rect = (north_min_m, north_max_m, east_min_m, east_max_m)
        await self.sleep_for(1.0)  # "PX4 needs time to load the fence"

    async def upload_mission_to(self, north_m: float, o: MissionOptions) -> None:
        """A mission of one waypoint north_m north of home (the vehicle takes off to it), at o's altitude."""
        await self._upload_mission([(north_m, 0.0)], o)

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
        the STATUSTEXT starting with ``reason``, which must come within 5 s (vehicle time). Returns its text."""
        texts: list[str] = []
        p = self._pass()
        before = p.on_message

        def seen(x) -> None:
            if before is not None:
                before(x)
            if x.get_type() == "STATUSTEXT":
                texts.append(x.text)
        p.on_message = seen
        try:
            await self.command_reposition(target, rel_alt_m)
            await self.poll(lambda: any(t.startswith(reason) for t in texts), 5.0, f"STATUSTEXT {reason!r}")
        finally:
            p.on_message = before
        return next(t for t in texts if t.startswith(reason))

    # ------------------------------------------------------------------ flight modes and the sticks
    async def wait_for_flight_mode(self, mode: FlightMode, timeout_s: float) -> None:
        async def there() -> bool:
            return await self.tel.flight_mode() == mode
        await self.poll(there, timeout_s, f"flight mode {mode}")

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
        """PX4's: the sticks held in Position mode until a failsafe takes over, then its flight mode within 5 s."""
        async def left() -> bool:
            return await self.tel.flight_mode() != FlightMode.POSCTL
        await self.fly_in_position_mode_until(left, forward, throttle, timeout_s)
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
        cols, _ = read_csv(self.sitl.log_dir / "truth.csv")
        t, n, e = cols["time_us"], cols["pos_n"], cols["pos_e"]
        n, e = n - n[0], e - e[0]
        if since_s is not None:
            k = int(np.searchsorted(t, since_s * 1e6))
            n, e = n[k:], e[k:]
        return n, e

    def start_tracking(self) -> None:
        """Record the extremes of the truth from now on."""
        self._track_from_s = self.now_s()

    def reset_tracking_extremes(self) -> None:
        self._track_from_s = self.now_s()

    def min_fence_distance_m(self) -> float:
        """[m] the closest the vehicle came to the fence since start_tracking, on the truth (negative: outside)."""
        assert self.fence_rect is not None and self._track_from_s is not None
        n, e = self._truth(self._track_from_s)
        return min(rectangle_clearance_m(self.fence_rect, a, b) for a, b in zip(n, e, strict=True))

    def max_home_distance_m(self) -> float:
        assert self._track_from_s is not None
        n, e = self._truth(self._track_from_s)
        return float(np.max(np.hypot(n, e)))

    def current_fence_distance_m(self) -> float:
        assert self.fence_rect is not None
        n, e = self._truth()
        return rectangle_clearance_m(self.fence_rect, float(n[-1]), float(e[-1]))

    def home_distance_m(self) -> float:
        n, e = self._truth()
        return float(math.hypot(n[-1], e[-1]))

    def check_home_within(self, radius_m: float) -> None:
        d = self.home_distance_m()
        assert d < radius_m, f"{d:.1f} m from home (truth), expected within {radius_m:g} m"
