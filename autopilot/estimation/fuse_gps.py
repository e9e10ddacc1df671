"""GPS fusion: the local origin, delayed position and velocity fusion, gating, resets, and the GPS-aided tilt
error.

Only fixes with fix_type ≥ gps_min_fix_type, satellites ≥ gps_min_satellites and eph ≤ gps_max_eph_m are used.
A fix arriving at t_a measures the vehicle at t_m = t_a − gps_delay_s; its innovations are taken against the
estimate at t_m (:meth:`~autopilot.estimation.position.PositionFilter.delayed`). The first usable fix sets the local
origin (flat-earth map around it; local N, E = 0 at t_m, velocity from the fix; the origin's AMSL altitude is the
fix altitude plus the local z at t_m — the only use of the GPS altitude). Later ones correct horizontal position
(gate gate_sigma · max(eph, gps_min_sigma_m)), horizontal velocity and vertical velocity (gate gate_sigma ·
gps_vel_sigma_mps; the vertical one only once the barometer has set the height reference) over the time since the
previous usable fix, bounded by max_fusion_dt_s.

Height (EKF2_HGT_REF): with the barometer as the reference (``hgt_ref`` 0, the default here) the GPS altitude is
checked against the estimate at every fix (z_gps = origin_alt − alt − offset, gate gate_sigma · max(epv,
gps_min_sigma_m)), where the offset between the GPS and barometric heights is learnt with gps_hgt_offset_tau_s
while the barometer is valid; it corrects the height only once the barometer has no accepted sample for
baro_timeout_us (lost, stuck beyond its gate), as PX4's EKF2 falls back to another height source, and without a
jump, the offset being known; a GPS height further than hgt_disagree_m from the estimate (offset removed) for
hgt_disagree_s while the barometer is the reference puts the barometer at fault (``core.baro_fault``: stuck,
drifting), and the GPS height takes over at once, the height jumping to it (the estimate had followed the faulty
barometer). With GPS as the reference (``hgt_ref`` 1, PX4's default) the offset stays 0 and the GPS height corrects
at every fix; the barometer then only checks. Either way a GPS height inside its gate keeps the height valid.
While the GPS height is the one height source it is reset to like any channel: rejected for reject_reset_s, or at
the first fix after an outage, the height jumps to it (before, a height that had left the GPS gate stayed invalid
for the rest of the flight and the failsafe landing flew on it).

A channel (position, velocity, vertical velocity included) rejected for reject_reset_s, or any fix after more than
gps_timeout_us without a usable one, jumps to the measurement (a reset, counted). Consecutive accepted GPS velocities also give the
specific force the vehicle had over that interval of measurement time (Δv/Δt − g e3, clamped to ±2 g, independent
of the attitude estimate); the IMU's R̂ f averaged over the same delayed interval is what the attitude estimate
says it was. Both are low-passed alike (accel_comp_tau_s) and the rotation between their directions is the tilt
error the IMU model corrects while GPS velocity is fresh. Comparing at the measurement time matters: against the
latest (late) GPS acceleration, a 30° bank held for a second tilted the estimate by 6°. Pure: no I/O, no clock,
no globals.
"""
# trirotor-native: compile  (the per-step path: compiled with mypyc, docs/performance.md)
from __future__ import annotations

import math
from typing import Final

from autopilot.core.rotation import Vec3, clamp_abs, finite
from autopilot.core.topics import GpsSample
from autopilot.estimation.core import EstimatorCore
from autopilot.estimation.health import fresh
from autopilot.core.geo import FlatEarth


CLIP_GUARD_US: Final = 200_000  # [µs] how far before an interval a clipped sample still spoils it (the low-pass)


class GpsFusion:
    """The GPS model: sets the origin, then corrects the core's horizontal position and velocity and its vertical
    velocity, and feeds the core's GPS-derived acceleration.

    ``origin`` (None until the first usable fix) and ``origin_alt_m`` [m AMSL] describe local (0, 0, 0).
    """

    __slots__ = ("core", "_delay_us", "_reject_reset_us", "gps_us", "good_us", "pos_us", "innov_ok",
                 "_pos_reject_since", "_vel_reject_since", "origin", "origin_alt_m", "_vel_prev", "_sf_lp",
                 "hgt_offset_m", "hgt_us", "_disagree_since", "_hgt_reject_since")

    def __init__(self, core: EstimatorCore) -> None:
        self.core = core
        self._delay_us = round(core.params.gps_delay_s * 1e6)
        self._reject_reset_us = round(core.params.reject_reset_s * 1e6)
        self.reset()

    def reset(self) -> None:
        """Forget the origin, the sample times, the reject timers and the last velocity."""
        self.gps_us: int | None = None  # [µs] last sample of any quality
        self.good_us: int | None = None  # [µs] last fix of sufficient quality
        self.pos_us: int | None = None  # [µs] last accepted horizontal position
        self.innov_ok = False  # every innovation of the last usable fix within its gate
        self._pos_reject_since: int | None = None
        self._vel_reject_since: int | None = None
        self.origin: FlatEarth | None = None
        self.origin_alt_m = math.nan
        self._vel_prev: tuple[int, float, float, float] | None = None  # (time, vn, ve, vd) of the last velocity
        self._sf_lp: tuple[list[float], list[float]] | None = None  # low-passed (IMU, GPS) specific force, NED
        self.hgt_offset_m = 0.0  # [m] GPS height − barometric height (learnt while the barometer is the reference)
        self.hgt_us: int | None = None  # [µs] last GPS height within its gate
        self._disagree_since: int | None = None  # [µs] GPS and barometric heights apart since then
        self._hgt_reject_since: int | None = None  # [µs] the GPS height (the height source) rejected since then

    def ok(self, now_us: int) -> bool:
        """gps_ok: the last usable fix passed every gate and usable fixes are fresh."""
        return self.innov_ok and fresh(self.good_us, now_us, self.core.params.gps_timeout_us)

    def height_valid(self, now_us: int) -> bool:
        """A height reference exists and a GPS height passed its gate within gps_timeout_us before now_us [µs]."""
        return self.core.height_ref_m is not None and fresh(self.hgt_us, now_us, self.core.params.gps_timeout_us)

    def position_valid(self, now_us: int) -> bool:
        """An origin exists and a position was accepted within gps_timeout_us before now_us [µs]."""
        return self.origin is not None and fresh(self.pos_us, now_us, self.core.params.gps_timeout_us)

    def fuse(self, s: GpsSample) -> None:
        """One GPS fix (arrival time s.time_us; it measures the vehicle gps_delay_s earlier). Samples with
        non-increasing time or non-finite values are ignored and counted in the core."""
        core = self.core
        t = s.time_us
        if self.gps_us is not None and t <= self.gps_us:
            core.rejected["gps_time"] += 1
            return
        vel = s.vel_ned
        if not finite(s.lat_deg + s.lon_deg + s.alt_m + vel[0] + vel[1] + vel[2] + s.eph_m + s.epv_m):
            core.rejected["gps_nan"] += 1
            return
        self.gps_us = t
        p = core.params
        if s.fix_type < p.gps_min_fix_type or s.satellites < p.gps_min_satellites or s.eph_m > p.gps_max_eph_m:
            core.rejected["gps_fix"] += 1
            self.innov_ok = False
            return
        prev_good = self.good_us
        self.good_us = t
        pos = core.pos
        d = pos.delayed(t - self._delay_us)
        if self.origin is None:
            self.origin = FlatEarth(s.lat_deg, s.lon_deg)
            self.origin_alt_m = s.alt_m + d[2]  # AMSL of local z = 0 (the GPS altitude is used only here)
            for i in (0, 1):  # local N, E = 0 at the measurement time; velocity from the GPS
                pos.reset_axis(i, pos.p[i] - d[i], vel[i] + (pos.v[i] - d[3 + i]))
            core.resets["gps_origin"] += 1
            self._accept_pos(t)
            self._accept_vel(t, vel)
            self.innov_ok = True
            return
        dt = min((t - prev_good) * 1e-6, p.max_fusion_dt_s) if prev_good is not None else p.max_fusion_dt_s
        north, east = self.origin.to_ne(s.lat_deg, s.lon_deg)
        outage = prev_good is None or t - prev_good > p.gps_timeout_us  # no usable fix for a while
        ok_pos = self._fuse_pos(t, north - d[0], east - d[1], dt, max(s.eph_m, p.gps_min_sigma_m), outage)
        ok_vel = self._fuse_vel(t, vel, vel[0] - d[3], vel[1] - d[4], vel[2] - d[5], dt, outage)
        self._fuse_height(t, (self.origin_alt_m - s.alt_m) - d[2], dt, max(s.epv_m, p.gps_min_sigma_m), outage)
        self.innov_ok = ok_pos and ok_vel

    def _fuse_height(self, t: int, raw: float, dt: float, sigma: float, outage: bool) -> None:
        """The GPS height innovation ``raw`` [m, down: GPS z − estimated z at the measurement time] covering dt
        [s], gate sigma [m], ``outage``: the first usable fix after gps_timeout_us (see the module docstring)."""
        core = self.core
        p = core.params
        if core.height_ref_m is None or core.aligning:
            return
        baro_ref = p.hgt_ref == 0 and not core.baro_fault and fresh(core.baro_hgt_us, t, p.baro_timeout_us)
        err = raw - self.hgt_offset_m
        if baro_ref:
            if abs(err) <= p.hgt_disagree_m:  # agreeing: learn the offset to the barometric height; check only
                self._disagree_since = None
                self.hgt_offset_m += dt / (p.gps_hgt_offset_tau_s + dt) * (raw - self.hgt_offset_m)
            elif self._disagree_since is None:
                self._disagree_since = t
            elif t - self._disagree_since >= round(p.hgt_disagree_s * 1e6):
                core.baro_fault = True  # the barometer is wrong (stuck, drifting): GPS height from now on,
                self._disagree_since = None  # from the GPS height (the estimate followed the barometer)
                self._reset_height(t, err)
                return
        elif p.hgt_ref == 1:
            self.hgt_offset_m = 0.0
            err = raw
        if abs(err) > p.gate_sigma * sigma:
            core.rejected["gps_hgt_gate"] += 1
            if baro_ref:
                return
            # the GPS height is the one height source: rejected for reject_reset_s, or after an outage of its own,
            # the height jumps to it (else nothing would ever bring the estimate back: the height stays invalid)
            if self._hgt_reject_since is None:
                self._hgt_reject_since = t
            if outage or t - self._hgt_reject_since >= self._reject_reset_us:
                self._reset_height(t, err)
            return
        self._accept_height(t)
        if not baro_ref:
            core.pos.correct_position(2, err, dt)

    def _reset_height(self, t: int, err: float) -> None:
        """Jump the height by the GPS height innovation err [m, down] (a reset, counted) and accept it."""
        self.core.pos.shift(2, err)
        self.core.resets["gps_hgt"] += 1
        self._accept_height(t)

    def _accept_height(self, t: int) -> None:
        self.hgt_us = t
        self.core.gps_hgt_us = t
        self._hgt_reject_since = None

    def _fuse_pos(self, t: int, en: float, ee: float, dt: float, sigma: float, outage: bool) -> bool:
        """Horizontal position innovation (en, ee) [m] covering dt [s], gate sigma [m]; True if accepted."""
        core = self.core
        pos = core.pos
        if outage:
            pos.shift(0, en)  # aiding resumes after an outage: jump to the measurement
            pos.shift(1, ee)
            core.resets["gps_pos"] += 1
            self._accept_pos(t)
            return True
        if en * en + ee * ee <= (core.params.gate_sigma * sigma) ** 2:
            pos.correct_position(0, en, dt)
            pos.correct_position(1, ee, dt)
            self._accept_pos(t)
            return True
        core.rejected["gps_pos_gate"] += 1
        if self._pos_reject_since is None:
            self._pos_reject_since = t
        elif t - self._pos_reject_since >= self._reject_reset_us:
            pos.shift(0, en)
            pos.shift(1, ee)
            core.resets["gps_pos"] += 1
            self._accept_pos(t)
        return False

    def _fuse_vel(self, t: int, vel: Vec3, evn: float, eve: float, evd: float, dt: float, outage: bool) -> bool:
        """Velocity innovation (evn, eve, evd) [m/s] of the measured vel [m/s, NED] covering dt [s]; True if every
        component was accepted."""
        core = self.core
        p, pos = core.params, core.pos
        gate = p.gate_sigma * p.gps_vel_sigma_mps
        if outage:
            self._reset_vel(t, vel, evn, eve, evd)
            return True
        ok = True
        if evn * evn + eve * eve <= gate * gate:
            pos.correct_velocity(0, evn, dt)
            pos.correct_velocity(1, eve, dt)
        else:
            core.rejected["gps_vel_gate"] += 1
            ok = False
        if abs(evd) <= gate:
            if core.height_ref_m is not None:
                pos.correct_velocity(2, evd, dt)
        else:
            core.rejected["gps_vd_gate"] += 1
            ok = False
        if ok:
            self._accept_vel(t, vel)
        elif self._vel_reject_since is None:
            self._vel_reject_since = t
        elif t - self._vel_reject_since >= self._reject_reset_us:
            self._reset_vel(t, vel, evn, eve, evd)
        return ok

    def _reset_vel(self, t: int, vel: Vec3, evn: float, eve: float, evd: float) -> None:
        """Jump the velocity to the measurement (the vertical one too once a height reference exists); the
        acceleration estimate restarts from it. Without the vertical reset a vertical velocity pushed beyond its
        gate (an accelerometer-bias correction at its limit while no height is fused) was never corrected again:
        it ran away at the bias (1 m/s² in the failsafe case of issue 22: 78 m/s) while the truth climbed."""
        pos = self.core.pos
        pos.shift(0, 0.0, evn)
        pos.shift(1, 0.0, eve)
        if self.core.height_ref_m is not None:
            pos.shift(2, 0.0, evd)
        self.core.resets["gps_vel"] += 1
        self._vel_prev = None
        self._accept_vel(t, vel)

    def _accept_pos(self, t: int) -> None:
        self.pos_us = t
        self._pos_reject_since = None

    def _accept_vel(self, t: int, vel: Vec3) -> None:
        """An accepted velocity vel [m/s, NED] arriving at t [µs]: compare the GPS velocity change since the
        previous one with the IMU's specific force integrated over the same interval of measurement time (both
        gps_delay_s earlier), both low-passed alike (accel_comp_tau_s), and hand the tilt error between the two
        specific-force directions to the core. Across gaps longer than 0.5 s the comparison restarts."""
        core = self.core
        p = core.params
        core.gps_vel_us = t
        self._vel_reject_since = None
        prev = self._vel_prev
        self._vel_prev = (t, vel[0], vel[1], vel[2])
        if prev is None:
            return
        dt = (t - prev[0]) * 1e-6
        if not 0.0 < dt <= 0.5 or not p.accel_comp:
            self._sf_lp = None
            core.gps_tilt_err_ned = None
            return
        t0, t1 = prev[0] - self._delay_us, t - self._delay_us
        if core.clip_us is not None and core.clip_us >= t0 - CLIP_GUARD_US:  # a clipped accelerometer (an impact)
            self._sf_lp = None  # in or near this interval: its integral is wrong; restart the comparison
            core.gps_tilt_err_ned = None
            core.rejected["accel_clip"] += 1
            return
        imu = core.mean_specific_force_ned(t0, t1)
        if imu is None:
            return
        lim, g = 2.0 * p.gravity, p.gravity
        gps = [clamp_abs((vel[i] - prev[i + 1]) / dt, lim) for i in range(3)]
        gps[2] -= g  # specific force = kinematic acceleration − gravity
        if self._sf_lp is None:
            self._sf_lp = (list(imu), gps)
        else:
            k = dt / (p.accel_comp_tau_s + dt)
            fi, fg = self._sf_lp
            for i in range(3):
                fi[i] += k * (imu[i] - fi[i])
                fg[i] += k * (gps[i] - fg[i])
        fi, fg = self._sf_lp
        ni, ng = math.sqrt(fi[0] ** 2 + fi[1] ** 2 + fi[2] ** 2), math.sqrt(fg[0] ** 2 + fg[1] ** 2 + fg[2] ** 2)
        if not (ni > 1e-3 and ng > 1e-3):
            core.gps_tilt_err_ned = None
            return
        s = 1.0 / (ni * ng)
        e = ((fi[1] * fg[2] - fi[2] * fg[1]) * s, (fi[2] * fg[0] - fi[0] * fg[2]) * s,
             (fi[0] * fg[1] - fi[1] * fg[0]) * s)
        n = math.sqrt(e[0] * e[0] + e[1] * e[1] + e[2] * e[2])
        k = min(1.0, p.tilt_err_max_rad / n) if n > 0.0 else 1.0
        core.gps_tilt_err_ned = (e[0] * k, e[1] * k, e[2] * k)
