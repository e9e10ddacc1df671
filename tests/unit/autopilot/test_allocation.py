"""Control allocation of docs/model.md §5: exact inverse, saturation priorities, limits (GIVEN / WHEN / THEN)."""
from __future__ import annotations

import math

import numpy as np
import pytest

from autopilot.control.allocation import Allocator, wrench_from_actuators
from autopilot.control.model import realistic_c, table1


def _hover_thrust(alloc: Allocator) -> float:
    """T* [N] from the force balance |F_B| = mg with Y = (Y/T) T (docs/model.md §4)."""
    m = alloc.model
    return m.mass * m.gravity / math.hypot(1.0, alloc.hover_side_force_ratio())


def _within_limits(model, r) -> bool:
    w = r.rotor_speed_cmd
    vals = (*w, r.tilt_cmd, r.thrust, r.side_force, *r.moment_frd, r.yaw_scale, r.rp_scale)
    return (all(math.isfinite(v) for v in vals)
            and all(model.omega_min <= wi <= model.omega_max for wi in w)
            and abs(r.tilt_cmd) <= model.tilt_max
            and 0.0 <= r.yaw_scale <= 1.0 and 0.0 <= r.rp_scale <= 1.0)


@pytest.mark.parametrize("make", [table1, realistic_c])
def test_round_trip_is_exact_when_unsaturated(make):
    # GIVEN an allocator and 2000 random wrenches around hover (seeded)
    model = make()
    alloc = Allocator(model)
    t_star = _hover_thrust(alloc)
    rng = np.random.default_rng(20240611)
    unsaturated = 0
    for _ in range(2000):
        t = float(t_star * rng.uniform(0.5, 1.5))
        m = tuple(float(v) for v in rng.uniform(-1.0, 1.0, 3) * (0.6, 0.6, 0.6))
        # WHEN it is allocated and the commands are pushed through the forward map of docs/model.md §3.2
        r = alloc.allocate(t, m)
        if r.saturated:
            continue
        unsaturated += 1
        thrust, side, moment = wrench_from_actuators(model, r.rotor_speed_cmd, r.tilt_cmd)
        # THEN the demanded wrench comes back to 1e-9 (N, N m), and the reported achieved wrench equals it
        assert thrust == pytest.approx(t, abs=1e-9)
        assert moment == pytest.approx(m, abs=1e-9)
        assert (r.thrust, *r.moment_frd, r.side_force) == pytest.approx((thrust, *moment, side), abs=1e-12)
        assert r.yaw_scale == 1.0 and r.rp_scale == 1.0 and not r.thrust_clamped
        assert alloc.is_feasible(t, m)
    # AND the test is not vacuous: most demands were inside the envelope
    assert unsaturated > 1400


def test_hover_table1_matches_spec_trim():
    # GIVEN the Table-1 vehicle
    model = table1()
    alloc = Allocator(model)
    t_star = _hover_thrust(alloc)
    # WHEN the hover wrench (T*, 0) is allocated
    r = alloc.allocate(t_star, (0.0, 0.0, 0.0))
    # THEN the trim of docs/model.md §4 is reproduced
    assert not r.saturated
    assert t_star == pytest.approx(7.8766, rel=1e-3)
    assert r.rotor_speed_cmd == pytest.approx((15.487, 11.695, 11.695), rel=1e-3)
    assert r.tilt_cmd == pytest.approx(0.26644, rel=1e-3)
    assert alloc.hover_side_force_ratio() == pytest.approx(0.125, rel=1e-3)
    assert r.side_force == pytest.approx(0.98516, rel=1e-3)
    assert r.side_force / r.thrust == pytest.approx(alloc.hover_side_force_ratio(), rel=1e-12)
    # AND the closed form tan α* = c l / (l² + 2c²) holds
    l, c = model.arm_length, model.c
    assert math.tan(r.tilt_cmd) == pytest.approx(c * l / (l * l + 2 * c * c), rel=1e-12)
    # AND the trim roll φ* = −atan(Y/T) is −7.13°
    assert -math.atan(alloc.hover_side_force_ratio()) == pytest.approx(-0.12443, rel=1e-3)


def test_hover_realistic_c_tilt():
    # GIVEN the realistic-c vehicle, WHEN hover is allocated, THEN α* ≈ 3.04° (docs/model.md §4)
    alloc = Allocator(realistic_c())
    r = alloc.allocate(_hover_thrust(alloc), (0.0, 0.0, 0.0))
    assert not r.saturated
    assert math.degrees(r.tilt_cmd) == pytest.approx(3.04, rel=1e-3)


@pytest.mark.parametrize("mz", [6.0, -8.0])
def test_yaw_is_shed_first(mz):
    # GIVEN hover thrust with a small roll/pitch demand and a yaw demand beyond authority
    model = table1()
    alloc = Allocator(model)
    t, mx, my = _hover_thrust(alloc), 0.2, -0.3
    assert not alloc.is_feasible(t, (mx, my, mz)) and alloc.is_feasible(t, (mx, my, 0.0))
    # WHEN it is allocated
    r = alloc.allocate(t, (mx, my, mz))
    # THEN T, M_x, M_y are exact and only M_z is scaled
    assert r.saturated and not r.thrust_clamped and r.rp_scale == 1.0
    assert 0.0 <= r.yaw_scale < 1.0
    assert r.thrust == pytest.approx(t, abs=1e-9)
    assert r.moment_frd[:2] == pytest.approx((mx, my), abs=1e-9)
    assert r.moment_frd[2] == pytest.approx(r.yaw_scale * mz, abs=1e-9)
    # AND the result lies on the boundary: λ is feasible, λ (1 + 1e-6) is not
    lam = r.yaw_scale
    assert alloc.is_feasible(t, (mx, my, lam * mz))
    assert not alloc.is_feasible(t, (mx, my, lam * (1 + 1e-6) * mz))
    assert _within_limits(model, r)


def test_large_roll_pitch_drops_yaw_and_scales_roll_pitch():
    # GIVEN hover thrust with a roll/pitch demand far beyond authority, plus some yaw
    model = table1()
    alloc = Allocator(model)
    t, mx, my, mz = _hover_thrust(alloc), 3.0, 2.0, 0.5
    # WHEN it is allocated
    r = alloc.allocate(t, (mx, my, mz))
    # THEN yaw is dropped, roll/pitch are scaled together (direction kept), at the demanded thrust or the
    # mid-range one (T_auth), whichever fits more of it
    assert r.saturated
    assert 0.0 < r.rp_scale < 1.0 and r.yaw_scale == 0.0
    t_used = r.thrust
    assert t_used == pytest.approx(t, abs=1e-9) or t_used == pytest.approx(alloc.t_auth, abs=1e-9)
    assert r.moment_frd == pytest.approx((r.rp_scale * mx, r.rp_scale * my, 0.0), abs=1e-9)
    # AND k is on the boundary, and no less than the share that fits at the demanded thrust
    k = r.rp_scale
    assert alloc.is_feasible(t_used, (k * mx, k * my, 0.0))
    assert not alloc.is_feasible(t_used, (k * (1 + 1e-6) * mx, k * (1 + 1e-6) * my, 0.0))
    assert not alloc.is_feasible(t, (k * (1 + 1e-6) * mx, k * (1 + 1e-6) * my, 0.0)) or t_used == t


def test_at_full_thrust_roll_pitch_come_before_thrust():
    # GIVEN table1 asked for far more than its thrust with a large pitch moment (a steep brake, climbing)
    alloc = Allocator(table1())
    for my in (0.3, -0.3, 1.0, -1.0):
        r = alloc.allocate(30.0, (0.0, my, 0.0))
        # THEN the moment is kept as far as any thrust allows it (PX4's mixer priority), the thrust giving way:
        # the full moment when it fits at some thrust, else more of it than at full thrust
        assert r.thrust_clamped and r.thrust <= alloc.t_max0
        if alloc.is_feasible(alloc.t_max0, (0.0, my, 0.0)):
            assert r.rp_scale == 1.0 and r.thrust == pytest.approx(alloc.t_max0)
        elif alloc.is_feasible(alloc.t_auth, (0.0, my, 0.0)):
            assert r.rp_scale == 1.0 and r.moment_frd[1] == pytest.approx(my, abs=1e-9)
            # AND the thrust is the largest that fits it (within the bisection's resolution)
            assert not alloc.is_feasible(r.thrust * (1 + 1e-4), (0.0, my, 0.0))
        else:
            k_full = 0.0 if not alloc.is_feasible(alloc.t_max0, (0.0, 0.0, 0.0)) else \
                max((k / 100 for k in range(101) if alloc.is_feasible(alloc.t_max0, (0.0, k / 100 * my, 0.0))))
            assert r.rp_scale > k_full


def test_thrust_is_clamped_to_zero_moment_capacity():
    # GIVEN table1, whose zero-moment capacity is f_max T*/f1* = 15.9 N (docs/model.md §3.4; f1* = 3.7416 N,
    # T* = 7.8766 N, docs/model.md §4)
    model = table1()
    alloc = Allocator(model)
    expected = model.f_max * 7.8766 / 3.7416
    assert expected == pytest.approx(15.9, abs=0.05)
    # WHEN 30 N is demanded (with and without a moment)
    for m in ((0.0, 0.0, 0.0), (0.1, -0.1, 0.3)):
        r = alloc.allocate(30.0, m)
        # THEN T is clamped to T_max0 (a little below it with a roll/pitch moment, which comes first), and the
        # tail rotor is at (within rounding of) full speed
        assert r.saturated and r.thrust_clamped
        assert r.thrust == pytest.approx(expected, rel=1e-3 if m[0] == 0.0 else 2e-2)
        assert r.thrust <= alloc.t_max0 * (1 + 1e-12)
        assert _within_limits(model, r)
    assert alloc.allocate(30.0, (0.0, 0.0, 0.0)).rotor_speed_cmd[0] == pytest.approx(model.omega_max, rel=1e-9)
    # AND a negative thrust demand is clamped to T_min0 = 0 with everything off
    r = alloc.allocate(-5.0, (0.5, 0.5, 0.5))
    assert r.thrust_clamped and r.thrust == pytest.approx(0.0, abs=1e-12)
    assert r.rotor_speed_cmd == pytest.approx((0.0, 0.0, 0.0), abs=1e-9)


@pytest.mark.parametrize("axis, plus, minus", [(0, 1.11, -1.11), (1, 0.96, -3.34), (2, 2.61, -3.44)])
def test_authority_at_hover_matches_spec(axis, plus, minus):
    # GIVEN table1 at T*
    alloc = Allocator(table1())
    t = _hover_thrust(alloc)

    def largest(sign: float) -> float:
        lo, hi = 0.0, 100.0
        for _ in range(60):
            mid = 0.5 * (lo + hi)
            m = [0.0, 0.0, 0.0]
            m[axis] = sign * mid
            lo, hi = (mid, hi) if alloc.is_feasible(t, tuple(m)) else (lo, mid)
        return sign * lo

    # WHEN the largest feasible pure-axis moment is found by bisection
    # THEN it matches the authority figures of docs/model.md §5.2
    assert largest(1.0) == pytest.approx(plus, abs=0.02)
    assert largest(-1.0) == pytest.approx(minus, abs=0.02)


@pytest.mark.parametrize("make", [table1, realistic_c])
def test_outputs_always_within_limits(make):
    # GIVEN 2000 wild demands: negative and huge thrust, huge moments
    model = make()
    alloc = Allocator(model)
    rng = np.random.default_rng(7)
    for i in range(2000):
        scale = 10.0 ** rng.uniform(-2, 3)
        t = float(rng.uniform(-20.0, 60.0))
        m = tuple(float(v) for v in rng.normal(0.0, 1.0, 3) * scale)
        # WHEN allocated
        r = alloc.allocate(t, m)
        # THEN every command is finite and inside the hardware limits
        assert _within_limits(model, r), (t, m, r)
        # AND the reported achieved wrench is what the commands produce
        thrust, side, moment = wrench_from_actuators(model, r.rotor_speed_cmd, r.tilt_cmd)
        assert (r.thrust, r.side_force, *r.moment_frd) == pytest.approx((thrust, side, *moment), abs=1e-12)
        # AND the achieved thrust lies within the zero-moment range or equals an unsaturated demand
        assert -1e-9 <= r.thrust
        if not r.saturated:
            assert r.thrust == pytest.approx(t, abs=1e-9)


@pytest.mark.parametrize("t, m", [
    (math.nan, (0.0, 0.0, 0.0)), (7.0, (math.nan, 0.1, 0.1)), (math.inf, (0.0, 0.0, 0.0)),
    (-math.inf, (0.0, 0.0, 0.0)), (7.0, (0.0, math.inf, -math.inf)), (math.nan, (math.nan, math.nan, math.nan)),
])
def test_non_finite_inputs_give_finite_saturated_outputs(t, m):
    # GIVEN a demand with NaN or inf components
    model = table1()
    alloc = Allocator(model)
    # WHEN allocated
    r = alloc.allocate(t, m)
    # THEN nothing raises, outputs are finite and within limits, and the result is flagged saturated
    assert r.saturated
    assert _within_limits(model, r)
    assert not alloc.is_feasible(t, m)
