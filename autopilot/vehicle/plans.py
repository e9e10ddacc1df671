"""The vehicle's three plans (pure): the mission, the geofence and the rally points, each as uploaded (never partly
replaced), and what they become in the local frame — the mission task the navigator flies, the ``Geofence`` the
failsafes and gotos respect, the rally points RTL may return to.

A plan is validated here, once, whoever brings it (a MAVLink upload, a stored plan, a QGroundControl file given
at start): ``commit`` answers with a MAV_MISSION_RESULT and the reason, and a refused plan leaves the old one in
force. The fence and the rally points are rebuilt when home moves or a GF_* parameter changes.
"""
from __future__ import annotations

import math

from autopilot.core.events import EventQueue
from autopilot.core.params import ParamStore
from autopilot.core.topics import Plan
from autopilot.core.types import Severity
from autopilot.navigation import plan as pl
from autopilot.navigation.fence_route import ROUTE_MARGIN_M, FenceRouter
from autopilot.navigation.geofence import Geofence
from autopilot.navigation.navigator import Navigator
from autopilot.navigation.tasks.mission import MissionTask
from autopilot.vehicle.home import HomeFrame


class PlanBook:
    def __init__(self, home: HomeFrame, navigator: Navigator, params: ParamStore, events: EventQueue) -> None:
        self._home = home
        self._navigator = navigator
        self._params = params
        self._events = events
        self._plans: dict[int, Plan] = {pl.MISSION: Plan(pl.MISSION), pl.FENCE: Plan(pl.FENCE),
                                        pl.RALLY: Plan(pl.RALLY)}
        self.fence: Geofence | None = None  # the fence in force (None: no origin yet, or none applies)
        self._fence_verdict: tuple[Geofence, Plan, str] | None = None  # mission_fence_problem's, for that pair

    def plan(self, mission_type: int) -> Plan:
        return self._plans[mission_type]

    def validate(self, plan: Plan) -> tuple[int, str]:
        """(MAV_MISSION_RESULT, reason) for ``plan``: ACCEPTED and "" when the vehicle can take it."""
        code, why = pl.validate_plan(plan)
        if code != pl.ACCEPTED:
            return code, why
        if plan.mission_type == pl.FENCE and self._home.origin is not None:
            try:
                Geofence(pl.normalised(plan), self._home.origin)
            except ValueError as e:
                return pl.ERROR, f"fence refused: {e}"
        return pl.ACCEPTED, ""

    def commit(self, plan: Plan) -> tuple[int, str]:
        """Make ``plan`` the vehicle's if it is valid (a complete upload, or a clear); (MAV_MISSION_RESULT,
        reason). Refused, the old plan stays."""
        code, why = self.validate(plan)
        if code != pl.ACCEPTED:
            return code, why
        plan = pl.normalised(plan)
        self._plans[plan.mission_type] = plan
        if plan.mission_type == pl.MISSION:
            self._navigator.set_mission(plan, MissionTask(plan.items, self._home.item_ned) if plan.items else None)
        elif plan.mission_type == pl.FENCE:
            self.rebuild_fence()
        else:
            self.rebuild_rally()
        return pl.ACCEPTED, ""

    def on_home_changed(self) -> None:
        self.rebuild_fence()
        self.rebuild_rally()

    def reset(self) -> None:
        """The local frame is gone (the simulator's reset): no fence until the next home."""
        self.fence = None
        self._navigator.set_return_router(None)

    def rebuild_fence(self) -> None:
        """The fence plan with home and GF_MAX_*_DIST as they are now (none without an origin yet)."""
        origin = self._home.origin
        if origin is None:
            return
        home = self._home.home_ned()
        try:
            self.fence = Geofence(self._plans[pl.FENCE], origin, (home[0], home[1]), self._home.home_alt(),
                                  self._params["GF_MAX_HOR_DIST"], self._params["GF_MAX_VER_DIST"],
                                  self._params["GF_CONT_H_MARGIN"])
        except ValueError as e:
            self.fence = None
            self._events.say(f"geofence not applied: {e}", Severity.WARNING)
        f = self.fence
        if f is None or not f.enabled:
            self._navigator.set_return_router(None)
            return
        # the route keeps its margin outside the contingency margin too, or GF_CONT_ACTION would stop the return
        margin_m = ROUTE_MARGIN_M + (f.cont_plan_margin_m if f.contingency_enabled else 0.0)
        self._navigator.set_return_router(FenceRouter(f, margin_m).route)

    def mission_cont_problem(self) -> str:
        """Why the uploaded mission leads into the contingency geofence margin ("mission item 2: within
        GF_CONT_H_MARGIN 10 m of inclusion polygon 0"), "" when every position item and every straight leg between
        them keeps the margin (or there is no contingency geofence). PX4's mission feasibility check against it;
        the caller asks when a mission is about to be flown, so a mission in flight keeps its verdict."""
        f = self.fence
        if f is None or not f.contingency_enabled:
            return ""
        prev: tuple[float, float] | None = None
        for it in self._plans[pl.MISSION].items:
            if not pl.is_positional(it) or it.command >= 100:  # NAV_* only: DO_SET_ROI / DO_SET_HOME aren't flown to
                continue
            p = self._home.item_ned(it)
            if not (math.isfinite(p[0]) and math.isfinite(p[1])):
                continue  # "here": where the vehicle is, checked by arming and by the failsafe
            why = f.contingency_path(prev, (p[0], p[1])) if prev is not None else f.contingency_breach(p[0], p[1])
            if why:
                return f"mission item {it.seq}: {why}"
            prev = (p[0], p[1])
        return ""

    def mission_fence_problem(self) -> str:
        """Why the uploaded mission leaves the (emergency) geofence ("mission item 2: inside exclusion polygon 0"),
        "" when every position item and every straight leg between them stays inside (or there is no fence). PX4's
        mission feasibility check: a leg across an exclusion is refused although both its waypoints are allowed."""
        f = self.fence
        if f is None or not f.enabled:
            return ""
        mission = self._plans[pl.MISSION]
        if self._fence_verdict is not None and self._fence_verdict[0] is f and self._fence_verdict[1] is mission:
            return self._fence_verdict[2]  # asked with every snapshot: walked once per fence and mission
        why = self._mission_fence_walk(f, mission)
        self._fence_verdict = (f, mission, why)
        return why

    def _mission_fence_walk(self, f: Geofence, mission: Plan) -> str:
        home_d = self._home.home_ned()[2]
        prev: tuple[float, float, float] | None = None
        for it in mission.items:
            if not pl.is_positional(it) or it.command >= 100:  # NAV_* only, as mission_cont_problem
                continue
            p = self._home.item_ned(it)
            if not (math.isfinite(p[0]) and math.isfinite(p[1])):
                continue
            here = (p[0], p[1], home_d - p[2] if math.isfinite(p[2]) else (prev[2] if prev is not None else 0.0))
            why = f.path_breach(prev, here) if prev is not None else (f.contains(*here)[1])
            if why:
                return f"mission item {it.seq}: {why}"
            prev = here
        return ""

    def rebuild_rally(self) -> None:
        if self._home.origin is None:
            return
        pts = []
        for it in self._plans[pl.RALLY].items:
            if it.command == pl.NAV_RALLY_POINT:
                p = self._home.item_ned(it)
                if all(math.isfinite(x) for x in p):
                    pts.append(p)
        self._navigator.set_rally(tuple(pts))
