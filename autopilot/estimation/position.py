"""Per-axis third-order complementary position filters (AP_InertialNav style) with delayed-measurement fusion.

Each NED axis has position p, velocity v and an accelerometer-bias correction b [m/s²], driven at every IMU
sample by the kinematic acceleration a = R f + g e3 [m/s², NED]::

    v ← v + (a + b) dt,   p ← p + (v + ½ (a + b) dt) dt

A measurement arriving at t_a describes the vehicle at t_m = t_a − delay. Its innovation is taken against the
estimate at t_m, read from a bounded ring buffer of past estimates (linear interpolation between IMU samples,
"base" positions plus the position corrections applied since, as AP_InertialNav does), and corrects the current
state by gain × innovation × Δt, Δt the time covered by that measurement::

    position error e_p:  p += k1 e_p Δt,  v += k2 e_p Δt,  b += k3 e_p Δt,   k1 = 3/τ, k2 = 3/τ², k3 = 1/τ³
    velocity error e_v:  v += kv e_v Δt,  b += kvb e_v Δt

With position aiding only, the error dynamics have the triple pole −1/τ; the velocity gains add damping
(characteristic polynomial s³ + (k1 + kv) s² + (k1 kv + k2 + kvb) s + (k1 kvb + k3)). Applying each correction
once, at arrival, keeps the next innovation consistent with it (the stored history already contains it) as
long as the delay is shorter than the measurement period; longer delays are covered by the correction offset.

Horizontal axes are aided by GPS position and velocity; the vertical axis by barometric height and GPS vertical
velocity (GPS altitude is not used: its slowly drifting bias, metres on real receivers, would pull the height
away from the barometer, which is the better short-to-medium-term height reference).

The measurement models that compute these innovations are :mod:`~autopilot.estimation.fuse_gps` and
:mod:`~autopilot.estimation.fuse_baro`; :class:`~autopilot.core.geo.FlatEarth` maps GPS fixes to the local frame. Frames: world NED,
local origin chosen by the caller. Units SI.
"""
# trirotor-native: compile  (the per-step path: compiled with mypyc, docs/performance.md)
from __future__ import annotations

from collections import deque

from autopilot.core.rotation import Vec3, clamp_abs



class PositionFilter:
    """Three per-axis third-order complementary filters (N, E, D) and the history of their estimates.

    tau_xy, tau_z [s] position time constants; kv_xy, kv_z [1/s] and kvb_xy, kvb_z [1/s²] velocity-error gains;
    accel_bias_limit [m/s²] clamp on b; history_s [s] depth of the estimate history; history_len [-] its bound.
    Pure: stepped by the caller; no clock, no I/O.
    """

    __slots__ = ("_k", "accel_bias_limit", "history_s_us", "p", "v", "b", "pc", "accel_ned", "_hist", "time_us")

    def __init__(self, *, tau_xy: float, tau_z: float, kv_xy: float, kvb_xy: float, kv_z: float, kvb_z: float,
                 accel_bias_limit: float, history_s: float, history_len: int) -> None:
        self._k = ((3.0 / tau_xy, 3.0 / tau_xy ** 2, 1.0 / tau_xy ** 3, kv_xy, kvb_xy),
                   (3.0 / tau_z, 3.0 / tau_z ** 2, 1.0 / tau_z ** 3, kv_z, kvb_z))
        self.accel_bias_limit = accel_bias_limit
        self.history_s_us = round(history_s * 1e6)
        self._hist: deque[tuple[int, float, float, float, float, float, float]] = deque(maxlen=history_len)
        self.reset()

    def reset(self) -> None:
        """All states to zero, history cleared."""
        self.p = [0.0, 0.0, 0.0]  # [m] NED position
        self.v = [0.0, 0.0, 0.0]  # [m/s] NED velocity
        self.b = [0.0, 0.0, 0.0]  # [m/s²] accelerometer-bias correction, NED
        self.pc = [0.0, 0.0, 0.0]  # [m] position corrections applied so far (history holds p − pc)
        self.accel_ned: Vec3 = (0.0, 0.0, 0.0)  # [m/s²] last corrected kinematic acceleration a + b
        self._hist.clear()
        self.time_us = 0  # [µs] time of the state

    # ------------------------------------------------------------------ prediction
    def propagate(self, time_us: int, an: float, ae: float, ad: float, dt: float) -> None:
        """Integrate the kinematic acceleration (an, ae, ad) [m/s², NED] over dt [s]; the state is then at time_us."""
        p, v, b = self.p, self.v, self.b
        an += b[0]
        ae += b[1]
        ad += b[2]
        h = 0.5 * dt
        p0 = p[0] + (v[0] + an * h) * dt
        p1 = p[1] + (v[1] + ae * h) * dt
        p2 = p[2] + (v[2] + ad * h) * dt
        v0, v1, v2 = v[0] + an * dt, v[1] + ae * dt, v[2] + ad * dt
        p[0], p[1], p[2] = p0, p1, p2
        v[0], v[1], v[2] = v0, v1, v2
        self.accel_ned = (an, ae, ad)
        self.time_us = time_us
        pc = self.pc
        hist = self._hist
        hist.append((time_us, p0 - pc[0], p1 - pc[1], p2 - pc[2], v0, v1, v2))
        if hist[0][0] < time_us - self.history_s_us:
            hist.popleft()

    # ------------------------------------------------------------------ delayed estimates
    def delayed(self, time_us: int) -> tuple[float, float, float, float, float, float]:
        """Estimate (pn, pe, pd [m], vn, ve, vd [m/s]) at a past time_us [µs], with the corrections made since.

        Linear interpolation in the history; clamped to its oldest / newest entry (the current state if empty).
        """
        hist = self._hist
        pc = self.pc
        n = len(hist)
        if n == 0 or time_us >= hist[-1][0]:
            p, v = self.p, self.v
            return (p[0], p[1], p[2], v[0], v[1], v[2])
        i = n - 1
        while i > 0 and hist[i - 1][0] > time_us:
            i -= 1
        if i == 0:
            h = hist[0]
            return (h[1] + pc[0], h[2] + pc[1], h[3] + pc[2], h[4], h[5], h[6])
        a, c = hist[i - 1], hist[i]
        w = (time_us - a[0]) / (c[0] - a[0])
        u = 1.0 - w
        return (u * a[1] + w * c[1] + pc[0], u * a[2] + w * c[2] + pc[1], u * a[3] + w * c[3] + pc[2],
                u * a[4] + w * c[4], u * a[5] + w * c[5], u * a[6] + w * c[6])

    # ------------------------------------------------------------------ corrections
    def correct_position(self, axis: int, err: float, dt: float) -> None:
        """Apply a position innovation err [m] (measured − estimated at the measurement time) covering dt [s]."""
        k1, k2, k3 = self._k[0 if axis < 2 else 1][:3]
        dp = k1 * err * dt
        self.p[axis] += dp
        self.pc[axis] += dp
        self.v[axis] += k2 * err * dt
        self._add_bias(axis, k3 * err * dt)

    def correct_velocity(self, axis: int, err: float, dt: float) -> None:
        """Apply a velocity innovation err [m/s] covering dt [s]."""
        k = self._k[0 if axis < 2 else 1]
        self.v[axis] += k[3] * err * dt
        self._add_bias(axis, k[4] * err * dt)

    def shift(self, axis: int, dp: float, dv: float | None = None) -> None:
        """Move the position of one axis by dp [m] (a reset); set its velocity change dv [m/s] if given."""
        self.p[axis] += dp
        self.pc[axis] += dp
        if dv is not None:
            self.v[axis] += dv

    def reset_axis(self, axis: int, pos: float, vel: float) -> None:
        """Reset one axis to pos [m], vel [m/s] now, with zero bias correction (history kept, offset by pc)."""
        self.pc[axis] += pos - self.p[axis]
        self.p[axis] = pos
        self.v[axis] = vel
        self.b[axis] = 0.0

    def _add_bias(self, axis: int, db: float) -> None:
        self.b[axis] = clamp_abs(self.b[axis] + db, self.accel_bias_limit)
