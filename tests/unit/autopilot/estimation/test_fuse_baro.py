"""Barometer fusion on its own: ISA altitude, the height reference, the vertical correction, gating, resets and
outages, on synthetic pressures (GIVEN / WHEN / THEN)."""
from __future__ import annotations

import math

import pytest

from autopilot.core.cycle import BaroSample
from autopilot.estimation.fuse_baro import BaroFusion, baro_altitude_m
from tests.unit.autopilot.estimation.support import initialised_core, make_core

BARO_DT_US = 20_000  # 50 Hz
HOME_M = 488.0  # [m] AMSL


def isa_pressure_pa(h_m: float) -> float:
    """ISA static pressure at h [m] AMSL (the troposphere formula the model inverts)."""
    return 101325.0 * (1.0 - 0.0065 * h_m / 288.15) ** 5.25588


def sample(k: int, h_m: float) -> BaroSample:
    return BaroSample(k * BARO_DT_US, isa_pressure_pa(h_m), 15.0)


def test_isa_altitude_inverts_the_standard_atmosphere():
    # GIVEN pressures of the ISA troposphere / THEN the altitude is recovered, and 0 at the standard pressure
    for h in (-200.0, 0.0, 488.0, 3000.0):
        assert baro_altitude_m(isa_pressure_pa(h)) == pytest.approx(h, abs=1e-9)
    # AND at sea level 1 Pa is 1/(ρ0 g0) = 1/(1.225 · 9.80665) ≈ 8.3 cm (the noise-to-height figure of the docs)
    assert baro_altitude_m(101325.0 - 1.0) == pytest.approx(1.0 / (1.225 * 9.80665), rel=0.005)


def test_reference_is_the_mean_of_the_first_samples_and_sets_z_to_zero():
    # GIVEN a core whose vertical filter has drifted, and alternating ±0.1 m readings around home
    core = make_core(baro_init_samples=25)
    core.pos.reset_axis(2, -3.0, 0.4)
    baro = BaroFusion(core)
    for k in range(24):
        baro.fuse(sample(k + 1, HOME_M + (0.1 if k % 2 else -0.1)))
    # WHEN the 25th sample arrives / THEN the reference is their mean, z = 0 and v_z = 0, counted as a reset
    assert core.height_ref_m is None and not baro.ok(24 * BARO_DT_US)
    baro.fuse(sample(25, HOME_M - 0.1))
    assert core.height_ref_m == pytest.approx(HOME_M - 0.1 / 25, abs=1e-9)
    assert core.pos.p[2] == 0.0 and core.pos.v[2] == 0.0 and core.resets["baro_init"] == 1
    assert baro.ok(25 * BARO_DT_US) and baro.height_valid(25 * BARO_DT_US)


def reference_core(aligning: bool = False, **kw):
    """A core with its height reference at HOME_M (25 samples in, the last at k = 25)."""
    core = initialised_core(aligning=aligning, **kw) if aligning else make_core(**kw)
    baro = BaroFusion(core)
    for k in range(25):
        baro.fuse(sample(k + 1, HOME_M))
    return core, baro


def test_while_aligning_the_reference_keeps_averaging_and_z_stays_zero():
    # GIVEN a reference at home while the attitude is aligning on the ground
    core, baro = reference_core(aligning=True)
    # WHEN 25 more samples read 0.2 m higher / THEN the reference is the mean of all 50, z stays 0
    for k in range(25):
        baro.fuse(sample(26 + k, HOME_M + 0.2))
    assert core.height_ref_m == pytest.approx(HOME_M + 0.1, abs=1e-9)
    assert core.pos.p[2] == 0.0 and core.resets["baro"] == 0


def test_a_height_innovation_corrects_the_vertical_filter_by_the_third_order_gains():
    # GIVEN a reference at home, z = 0, tau_z = 1 s (k1 = 3/τ, k2 = 3/τ², k3 = 1/τ³)
    core, baro = reference_core()
    # WHEN one sample 20 ms later reads 1 m higher (z_meas = −1 m: NED down)
    baro.fuse(sample(26, HOME_M + 1.0))
    # THEN p_z += k1 e dt, v_z += k2 e dt, b_z += k3 e dt with e = −1 m, dt = 0.02 s
    assert core.pos.p[2] == pytest.approx(-0.06, abs=1e-9)
    assert core.pos.v[2] == pytest.approx(-0.06, abs=1e-9) and core.pos.b[2] == pytest.approx(-0.02, abs=1e-9)
    assert baro.ok(26 * BARO_DT_US)


def test_outliers_are_gated_then_adopted_after_the_reset_time():
    # GIVEN a reference at home, the gate at 5 σ = 2.5 m, reject_reset_s = 1 s
    core, baro = reference_core(reject_reset_s=1.0)
    # WHEN every sample reads 3 m higher
    k = 25
    for _ in range(51):
        k += 1
        baro.fuse(sample(k, HOME_M + 3.0))
        if k == 26:  # THEN the first is rejected: z unchanged, not ok, but the height stays valid for a while
            assert core.pos.p[2] == 0.0 and not baro.ok(k * BARO_DT_US) and baro.height_valid(k * BARO_DT_US)
        if k == 75:  # 0.98 s after the first rejection: still rejecting
            assert core.resets["baro"] == 0
    # AND the sample 1 s after the first rejection (the 51st at 50 Hz) makes the height jump to the measurement
    assert core.rejected["baro_gate"] == 51 and core.resets["baro"] == 1
    assert core.pos.p[2] == pytest.approx(-3.0, abs=1e-6) and baro.ok(k * BARO_DT_US)


def test_after_an_outage_the_height_jumps_to_the_measurement():
    # GIVEN a reference at home (last sample at 0.5 s)
    core, baro = reference_core()
    t_last = 25 * BARO_DT_US
    # WHEN no sample comes for 0.6 s (> baro_timeout 0.5 s) / THEN not ok, the height no longer valid
    assert not baro.ok(t_last + 600_000) and not baro.height_valid(t_last + 600_000)
    # WHEN samples resume 1 m higher (within the gate) / THEN the first jumps to it: a reset, not a correction
    baro.fuse(BaroSample(t_last + 600_000, isa_pressure_pa(HOME_M + 1.0), 15.0))
    assert core.pos.p[2] == pytest.approx(-1.0, abs=1e-6) and core.resets["baro"] == 1


def test_bad_samples_are_ignored_and_counted():
    # GIVEN a reference / WHEN a sample repeats its time, or has a NaN, zero or negative pressure
    core, baro = reference_core()
    for s in (sample(25, HOME_M), BaroSample(600_000, math.nan, 15.0), BaroSample(600_000, 0.0, 15.0),
              BaroSample(600_000, -5.0, 15.0)):
        baro.fuse(s)
    # THEN none is used
    assert core.rejected["baro_time"] == 1 and core.rejected["baro_nan"] == 3 and baro.baro_us == 25 * BARO_DT_US


def test_a_frozen_pressure_while_the_height_estimate_moves_is_stuck_and_treated_as_lost():
    # GIVEN a reference at home, the barometer then frozen at home (bit-identical pressures) and baro_stuck_m 0.5 m
    core, baro = reference_core()
    frozen = isa_pressure_pa(HOME_M)
    k = 25
    # WHEN the vehicle climbs at 1.1 m/s (the velocity estimate, from the IMU and the GPS velocity, says so) for 2 s
    # while the pressure stays frozen
    core.pos.reset_axis(2, 0.0, -1.1)
    stuck_after = None
    for n in range(100):
        k += 1
        core.pos.shift(2, -0.022, -1.1 - core.pos.v[2])  # the climb, as the prediction and the GPS velocity keep it
        baro.fuse(BaroSample(k * BARO_DT_US, frozen, 15.0))
        if baro.stuck and stuck_after is None:
            stuck_after = n + 1
    # THEN it is found stuck once 0.5 m of climb has been integrated (the 23rd sample: 0.506 m), and from there
    # nothing of it is used: the barometer is not ok and its height no longer valid (the GPS height takes over, as
    # when the barometer is lost); before, every frozen sample inside the gate pulled the height towards where it
    # froze
    assert stuck_after == 23 and core.rejected["baro_stuck"] == 78
    z_stuck = core.pos.p[2]
    assert z_stuck < -1.5
    t = k * BARO_DT_US
    assert not baro.ok(t) and not baro.height_valid(t)
    # AND when the vehicle comes back down to the frozen height it stays stuck (it "agrees" by coincidence only)
    core.pos.reset_axis(2, 0.0, 0.0)
    k += 1
    baro.fuse(BaroSample(k * BARO_DT_US, frozen, 15.0))
    assert baro.stuck and not baro.ok(k * BARO_DT_US)
    # AND once the pressure moves again the barometer resumes as after an outage: the height jumps to it
    k += 1
    baro.fuse(BaroSample(k * BARO_DT_US, isa_pressure_pa(HOME_M + 1.0), 15.0))
    assert not baro.stuck and baro.ok(k * BARO_DT_US) and core.pos.p[2] == pytest.approx(-1.0, abs=1e-6)


def test_a_constant_pressure_at_rest_is_not_stuck():
    # GIVEN a reference at home and a noise-free barometer (the simulator's --no-noise): the same pressure at rest
    core, baro = reference_core()
    p = isa_pressure_pa(HOME_M)
    # WHEN 10 s of identical samples arrive while the vehicle wanders ±0.1 m at 0.2 m/s (hovering on the spot)
    for k in range(26, 526):
        core.pos.v[2] = 0.2 if k % 50 < 25 else -0.2
        baro.fuse(BaroSample(k * BARO_DT_US, p, 15.0))
    # THEN it is never found stuck, and stays the height source
    assert core.rejected["baro_stuck"] == 0 and baro.ok(525 * BARO_DT_US) and baro.height_valid(525 * BARO_DT_US)
