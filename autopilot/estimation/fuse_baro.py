"""Barometer fusion: the height reference, the height correction of the vertical filter, gating and resets.

Each static pressure becomes an ISA altitude AMSL. The mean of the first ``baro_init_samples`` altitudes is the
height reference (the vehicle starts on the ground: local z = 0 there, v_z = 0), refined with every sample while
the vehicle is still aligning on the ground (1 Pa noise ≈ 8 cm per sample: 25 samples leave a 1.7 cm reference
error, 150 samples 0.7 cm; z stays 0 meanwhile). Then the height innovation z_meas − ẑ(t), z_meas = reference −
altitude, corrects the vertical filter (:meth:`~autopilot.estimation.position.PositionFilter.correct_position`
over the time since the previous sample, bounded by max_fusion_dt_s).

Innovations beyond gate_sigma · baro_sigma_m are rejected and counted; after reject_reset_s of continuous
rejection, or when samples resume after more than baro_timeout_us, the height jumps to the measurement (a reset,
counted). With EKF2_HGT_REF = GPS (``hgt_ref`` 1) the barometer is checked the same way but corrects nothing and
resets nothing while a GPS height is valid (:mod:`autopilot.estimation.fuse_gps`). A barometer the GPS height has found at
fault (``core.baro_fault``: stuck or drifting) is not fused and not accepted, so that the GPS height takes over,
until its height agrees with the estimate within hgt_disagree_m for reject_reset_s.

A stuck barometer (a frozen driver, a blocked port: the same reading again and again) is found as the
magnetometer's is: a pressure bit-identical to the previous sample although the height estimate has moved more than
baro_stuck_m since the pressure last changed, the distance being the estimated vertical velocity integrated over
the samples (the GPS velocity and the accelerometers move it; the height itself would not do: the frozen
barometer pins it). A real sensor's noise never repeats for long; a vehicle at rest, even noise-free, does not
move. Its samples are then not used at all, as if the barometer were lost (the GPS height
takes over), until the pressure moves again; it resumes as after an outage. Without this a frozen reading agreed
again whenever the vehicle passed through the height it froze at, and was fused again. Pure: no I/O, no clock, no
globals.
"""
# trirotor-native: compile  (the per-step path: compiled with mypyc, docs/performance.md)
from __future__ import annotations

from typing import Final

from autopilot.core.cycle import BaroSample
from autopilot.core.rotation import finite
from autopilot.estimation.core import EstimatorCore
from autopilot.estimation.health import fresh

# ISA troposphere.
ISA_T0_K: Final = 288.15  # [K]
ISA_LAPSE_K_PER_M: Final = 0.0065  # [K/m]
ISA_P0_PA: Final = 101325.0  # [Pa]
ISA_EXPONENT: Final = 5.25588  # [-] g M / (R L)


def baro_altitude_m(pressure_pa: float) -> float:
    """ISA pressure altitude AMSL [m] of a static pressure [Pa]: h = (T0/L)(1 − (p/p0)^(1/5.25588))."""
    return ISA_T0_K / ISA_LAPSE_K_PER_M * (1.0 - (pressure_pa / ISA_P0_PA) ** (1.0 / ISA_EXPONENT))


class BaroFusion:
    """The barometer model: builds the core's height reference, then corrects the vertical filter."""

    __slots__ = ("core", "_reject_reset_us", "baro_us", "_sum_m", "_n", "ok_last", "accept_us", "_reject_since",
                 "_agree_since", "_pa_last", "_moved_m", "_sample_us", "stuck")

    def __init__(self, core: EstimatorCore) -> None:
        self.core = core
        self._reject_reset_us = round(core.params.reject_reset_s * 1e6)
        self.reset()

    def reset(self) -> None:
        """Forget the sample times, the reference averages and the reject timer."""
        self.baro_us: int | None = None  # [µs] last sample
        self._sum_m = 0.0  # [m] sum of the altitudes averaged into the reference
        self._n = 0
        self.ok_last = False  # the last sample was accepted
        self.accept_us: int | None = None  # [µs] last accepted sample
        self._reject_since: int | None = None  # [µs] first of the current run of rejections
        self._agree_since: int | None = None  # [µs] a faulted barometer agrees with the estimate since then
        self._pa_last = -1.0  # [Pa] the previous pressure
        self._moved_m = 0.0  # [m, down] ∫ v_z dt over the samples since the pressure last changed
        self._sample_us: int | None = None  # [µs] the previous sample, stuck or not
        self.stuck = False  # bit-identical pressures while the vehicle moved: ignored until the pressure moves

    def ok(self, now_us: int) -> bool:
        """baro_ok: reference set, last innovation within the gate, samples fresh."""
        return (self.core.height_ref_m is not None and self.ok_last
                and fresh(self.baro_us, now_us, self.core.params.baro_timeout_us))

    def height_valid(self, now_us: int) -> bool:
        """Reference set and a height accepted within baro_timeout_us before now_us [µs]."""
        return self.core.height_ref_m is not None and fresh(self.accept_us, now_us,
                                                            self.core.params.baro_timeout_us)

    def fuse(self, s: BaroSample) -> None:
        """One barometer sample (see the module docstring). Samples with non-increasing time or a non-finite or
        non-positive pressure are ignored and counted in the core."""
        core = self.core
        t = s.time_us
        prev = self.baro_us
        if prev is not None and t <= prev:
            core.rejected["baro_time"] += 1
            return
        pa = s.pressure_pa
        if not (finite(pa) and pa > 0.0):
            core.rejected["baro_nan"] += 1
            return
        p = core.params
        pos = core.pos
        if self._sample_us is not None:
            self._moved_m += pos.v[2] * min((t - self._sample_us) * 1e-6, p.max_fusion_dt_s)
        self._sample_us = t
        if pa != self._pa_last:
            self._pa_last = pa
            self._moved_m = 0.0
            self.stuck = False
        elif self.stuck or abs(self._moved_m) > p.baro_stuck_m:
            self.stuck = True  # frozen: as if lost (no sample time kept, so it resumes as after an outage)
            self.ok_last = False
            core.rejected["baro_stuck"] += 1
            return
        self.baro_us = t
        h = baro_altitude_m(pa)
        if core.height_ref_m is None:
            self._sum_m += h
            self._n += 1
            if self._n >= p.baro_init_samples:
                core.height_ref_m = self._sum_m / self._n
                pos.reset_axis(2, 0.0, 0.0)  # starts at rest on the ground: z = 0, v_z = 0
                core.resets["baro_init"] += 1
                self._accept(t)
            return
        if core.aligning:  # still on the ground: keep averaging the reference (σ of the mean ∝ 1/√n), z stays 0
            self._sum_m += h
            self._n += 1
            core.height_ref_m = self._sum_m / self._n
            pos.reset_axis(2, 0.0, 0.0)
            self._accept(t)
            return
        err = (core.height_ref_m - h) - pos.delayed(t)[2]
        if core.baro_fault:
            if abs(err) > p.hgt_disagree_m:
                self._agree_since = None
            elif self._agree_since is None:
                self._agree_since = t
            if self._agree_since is None or t - self._agree_since < self._reject_reset_us:
                core.rejected["baro_gps"] += 1
                self.ok_last = False
                return
            core.baro_fault = False  # it agrees again: fused from here on
            self._agree_since = None
        # the GPS height is the reference and alive: the barometer is checked, never fused, and never resets the
        # height (a stuck barometer would otherwise pull it back to where it froze once its rejections time out)
        gps_ref = p.hgt_ref == 1 and fresh(core.gps_hgt_us, t, p.gps_timeout_us)
        if prev is None or t - prev > p.baro_timeout_us:
            if not gps_ref:
                pos.shift(2, err)  # aiding resumes after an outage: jump to the measurement
                core.resets["baro"] += 1
            self._accept(t)
            return
        if abs(err) <= p.gate_sigma * p.baro_sigma_m:
            if not gps_ref:
                pos.correct_position(2, err, min((t - prev) * 1e-6, p.max_fusion_dt_s))
            self._accept(t)
            return
        core.rejected["baro_gate"] += 1
        self.ok_last = False
        if self._reject_since is None:
            self._reject_since = t
        elif t - self._reject_since >= self._reject_reset_us and not gps_ref:
            pos.shift(2, err)
            core.resets["baro"] += 1
            self._accept(t)

    def _accept(self, t: int) -> None:
        self.ok_last = True
        self.accept_us = t
        self.core.baro_hgt_us = t
        self._reject_since = None
