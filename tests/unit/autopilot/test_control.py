"""Flight-control library: NDO, pole placement, gain bounds, NaN guards (GIVEN / WHEN / THEN)."""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.linalg import expm

from autopilot.control.attitude import NdoPid, Pid
from autopilot.control.attitude_model import EulerModel
from autopilot.control.gains import AltitudeGains, BksGains, CascadeGains, GainError, NdoGains, PidGains, PositionGains
from autopilot.control.model import table1
from autopilot.control.ndo import DisturbanceObserver
from autopilot.control.registry import NAMES as CONTROLLERS
from autopilot.control.registry import default_values, make_attitude_controller, make_flight_controller, retune
from autopilot.core.cycle import HEALTH_ALL_OK, FlightSetpoint, VehicleEstimate
from autopilot.core.rotation import wrap_pi
from autopilot.navigation.trajectory import Limits, LineTrajectory


def test_ndo_converges_to_constant_disturbance_at_its_gain_rate():
    # GIVEN an NDO with L = 25 rad/s on a double integrator ẍ = d with a constant unknown d
    L, dt = 25.0, 0.002
    ndo = DisturbanceObserver(NdoGains(L, L, L))
    d = (1.5, -0.7, 0.3)
    x2 = [0.2, 0.0, -0.1]
    errors = []
    # WHEN the observer runs for 0.4 s
    for k in range(200):
        dh = ndo.estimate(tuple(x2))
        errors.append([d[i] - dh[i] for i in range(3)])
        ndo.update(tuple(x2), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), dt)
        x2 = [x2[i] + dt * d[i] for i in range(3)]
    e = np.array(errors)
    # THEN the estimate starts at 0 and the error decays exactly as the forward-Euler image (1 − L dt)^k of e^{−L t}
    assert np.allclose(e[0], d)
    k = np.arange(200)[:, None]
    assert np.allclose(e, np.array(d) * (1 - L * dt) ** k, atol=1e-12)
    # AND within 15 % of the continuous rate e^{−L t} after one time constant 1/L
    k_tau = round(1 / (L * dt))
    assert e[k_tau, 0] / d[0] == pytest.approx(math.exp(-1.0), rel=0.15)


def test_ndo_tracks_sinusoid_within_its_ISS_bound():
    # GIVEN a sinusoidal disturbance d = A sin(w t), so |ḋ|max = A w
    L, dt, A, w = 25.0, 0.001, 1.0, math.pi
    ndo = DisturbanceObserver(NdoGains(L, L, L))
    x2 = 0.0
    worst = 0.0
    # WHEN the observer runs 10 s (transient over after ~1 s = 25 time constants)
    for k in range(10_000):
        t = k * dt
        d = A * math.sin(w * t)
        dh = ndo.estimate((x2, 0.0, 0.0))[0]
        if t > 1.0:
            worst = max(worst, abs(d - dh))
        ndo.update((x2, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), dt)
        x2 += dt * d
    # THEN the error stays below sup|ḋ| / L, and is close to the exact steady amplitude A w / sqrt(L² + w²)
    assert worst <= A * w / L
    assert worst == pytest.approx(A * w / math.hypot(L, w), rel=0.05)


def test_pid_gains_place_the_requested_poles():
    # GIVEN the pole-placement gains for ω_n = 6, ζ = 1, p_I = 2
    g = PidGains(omega_n=6.0, zeta=1.0, p_i=2.0)
    # THEN the gains are the spec's and s³ + K_D s² + K_P s + K_I has roots −6, −6, −2
    assert (g.kp, g.ki, g.kd) == pytest.approx((60.0, 72.0, 14.0))
    roots = np.sort(np.roots([1.0, g.kd, g.kp, g.ki]).real)
    assert roots == pytest.approx([-6.0, -6.0, -2.0], abs=1e-4)


def test_pid_closed_loop_on_double_integrator_matches_placed_poles():
    # GIVEN the attitude PID (no NDO) on the nominal hover model η̈ = g M with a roll step of 0.1 rad
    model = table1()
    ctrl = Pid(model)
    dt = 0.0005
    eta, rate = [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]
    ref = (0.1, 0.0, 0.0)
    g = ctrl.gains
    # continuous closed loop state [∫e, η, η̇]: d/dt ∫e = r − η, η̈ = K_P (r − η) + K_I ∫e − K_D η̇
    A = np.array([[0, -1, 0], [0, 0, 1], [g.ki, -g.kp, -g.kd]])
    B = np.array([1.0, 0.0, g.kp])
    worst = 0.0
    # WHEN the loop runs 3 s with the plant integrated exactly over each zero-order-hold step
    for k in range(6000):
        t = k * dt
        m = ctrl.update(ref, (1.0, 0.0, 0.0, 0.0), tuple(eta), tuple(rate), dt)
        ctrl.feedback(m, False, dt)
        acc = m[0] / model.ixx
        eta[0] += rate[0] * dt + 0.5 * acc * dt * dt
        rate[0] += acc * dt
        xc = np.linalg.solve(A, (expm(A * (t + dt)) - np.eye(3)) @ B) * ref[0]
        worst = max(worst, abs(xc[1] - eta[0]))
    # THEN the response follows the continuous pole-placed loop within 1 % of the step (discretisation only)
    assert worst < 1e-3
    assert eta[0] == pytest.approx(0.1, abs=1e-3)


@pytest.mark.parametrize("kwargs,needle", [
    ({"omega_n": -6.0}, "omega_n"), ({"zeta": 0.0}, "zeta"), ({"p_i": -1.0}, "p_i"), ({"omega_n": math.nan}, "omega_n"),
])
def test_unstable_pid_gains_are_refused_naming_the_parameter(kwargs, needle):
    with pytest.raises(GainError, match=needle):
        PidGains(**kwargs)


def test_ndo_gain_breaking_the_rule_is_refused():
    # GIVEN ω_n = 6 rad/s and τ_m = 0.03 s, the rule needs 18 <= L <= 33.3 rad/s
    model = table1()
    # WHEN / THEN too slow an observer, too fast an observer and a non-positive one are refused with a reason
    with pytest.raises(GainError, match="l_roll.*3 \\* omega_n"):
        NdoPid(model, PidGains(), NdoGains(10.0, 25.0, 25.0))
    with pytest.raises(GainError, match="l_pitch.*1 / tau_motor"):
        NdoPid(model, PidGains(), NdoGains(25.0, 40.0, 25.0))
    with pytest.raises(GainError, match="l_yaw"):
        NdoGains(25.0, 25.0, -1.0)
    # AND the spec's L = 25 is accepted
    NdoPid(model, PidGains(), NdoGains())


def test_other_unstable_gains_are_refused():
    with pytest.raises(GainError, match="c1"):
        BksGains(c1=0.0)
    with pytest.raises(GainError, match="Routh"):
        CascadeGains(k_att=5.0, k_rate=0.1, ki_rate=50.0)
    with pytest.raises(GainError, match="kd"):
        AltitudeGains(kd=-1.0)
    with pytest.raises(GainError, match="kd_vel"):
        PositionGains(kd_vel=-0.2)


@pytest.mark.parametrize("name", CONTROLLERS)
def test_non_finite_input_never_reaches_the_output(name):
    # GIVEN a controller that produced a valid moment
    ctrl = make_attitude_controller(name, table1())
    good = ctrl.update((0.0, 0.1, 0.0), (1.0, 0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), 0.002)
    ctrl.feedback(good, False, 0.002)
    # WHEN it is fed NaN and inf in turn
    bad1 = ctrl.update((0.0, 0.1, 0.0), (1.0, 0.0, 0.0, 0.0), (0.0, math.nan, 0.0), (0.0, 0.0, 0.0), 0.002)
    ctrl.feedback(bad1, False, 0.002)
    bad2 = ctrl.update((0.0, 0.1, 0.0), (1.0, 0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (math.inf, 0.0, 0.0), 0.002)
    # THEN it holds its last safe output and counts the faults, and its state was not corrupted
    assert bad1 == good and bad2 == good and ctrl.faults == 2
    after = ctrl.update((0.0, 0.1, 0.0), (1.0, 0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), 0.002)
    assert all(math.isfinite(v) for v in after)


def _estimate(pos_ned) -> VehicleEstimate:
    z = (0.0, 0.0, 0.0)
    return VehicleEstimate(0, pos_ned, z, (1.0, 0.0, 0.0, 0.0), z, z, z, math.nan, math.nan, math.nan, HEALTH_ALL_OK)


def test_flight_controller_holds_on_nan_state():
    # GIVEN a flight controller after one valid step
    fc = make_flight_controller("ndo_pid", table1())
    ok = _estimate((0.0, 0.0, -1.0))
    sp = FlightSetpoint(pos_ned=(0.0, 0.0, -1.0))
    first = fc.update(ok, sp, 0.002)
    # WHEN the estimate turns NaN
    bad = _estimate((0.0, math.nan, -1.0))
    out = fc.update(bad, sp, 0.002)
    # THEN the actuators keep the last safe command and the fault is counted
    assert out.rotor_speed_cmd == first.rotor_speed_cmd and out.tilt_cmd == first.tilt_cmd and fc.faults == 1


def _climb_and_stop(drag_ff: float) -> tuple[float, float]:
    """A vertical point mass with the SITL's linear drag (0.3 N s/m on 0.81 kg: 0.37 /s) flown by the flight
    controller up the takeoff's jerk-limited 1.5 m/s trajectory to 10 m and held there 15 s: (peak above 10 m [m],
    the climb-rate integral at the end of the climb [m/s²])."""
    k, dt = 0.3 / 0.81, 0.004
    model = table1()
    fc = make_flight_controller("ndo_pid", model)
    fc.set_drag(drag_ff)
    traj = LineTrajectory((0.0, 0.0, 0.0), (0.0, 0.0, -10.0), Limits(v_up=1.5, a_z=3.0, j=4.0))  # the takeoff's
    h = hd = 0.0
    peak, i_climb = 0.0, math.nan
    z = (0.0, 0.0, 0.0)
    for n in range(round(25.0 / dt)):
        p = traj.step(dt)
        if p.done and math.isnan(i_climb):
            i_climb = fc.altitude._int
        est = VehicleEstimate(n * 4000, (0.0, 0.0, -h), (0.0, 0.0, -hd), (1.0, 0.0, 0.0, 0.0), z, z, z, math.nan,
                              math.nan, math.nan, HEALTH_ALL_OK)
        out = fc.update(est, FlightSetpoint(pos_ned=p.pos_ned, vel_ned=p.vel_ned, accel_ned=p.accel_ned), dt)
        # level: the rotors' vertical force is the thrust demand (the law's tilt factor is cos β, as the force's)
        hd += (out.thrust_demand / model.mass - model.gravity - k * hd) * dt
        h += hd * dt
        peak = max(peak, h - 10.0)
    return peak, i_climb


def test_the_drag_feed_forward_keeps_a_climb_from_overshooting_its_end():
    # GIVEN the takeoff's 1.5 m/s climb to 10 m against the SITL's linear drag, PX4's climb-rate integral on
    # WHEN it is flown without the drag feed-forward (EKF2_MCOEF 0) and with it (EKF2_MCOEF 0.37 /s, the drag)
    peak_without, integral_without = _climb_and_stop(0.0)
    peak_with, integral_with = _climb_and_stop(0.3 / 0.81)
    # THEN without it the integral has learnt most of the drag k ḣ_r = 0.56 m/s² by the end of the climb, still
    # holds it when the climb stops, and lifts the vehicle 7 cm above 10 m while it unwinds (issue 22) ...
    assert integral_without > 0.6 * 0.3 / 0.81 * 1.5 and peak_without > 0.05, (peak_without, integral_without)
    # ... and with it the integral has nothing to learn and the vehicle stops within 5 mm of 10 m
    assert abs(integral_with) < 0.02 and peak_with < 0.005, (peak_with, integral_with)


def test_the_drag_feed_forward_is_the_drag_of_the_reference_climb_rate_and_follows_ekf2_mcoef():
    # GIVEN two flight controllers from the same parameters but EKF2_MCOEF (0.37 /s and 0) and a level estimate
    v = default_values()
    with_drag, without = make_flight_controller("ndo_pid", table1(), v), \
        make_flight_controller("ndo_pid", table1(), {**v, "EKF2_MCOEF": 0.0})
    m, z = table1().mass, (0.0, 0.0, 0.0)
    for climb in (1.5, -0.7):
        est = VehicleEstimate(0, (0.0, 0.0, -5.0), (0.0, 0.0, -climb), (1.0, 0.0, 0.0, 0.0), z, z, z, math.nan,
                              math.nan, math.nan, HEALTH_ALL_OK)  # on the reference: the feedback terms are 0
        sp = FlightSetpoint(pos_ned=(0.0, 0.0, -5.0), vel_ned=(0.0, 0.0, -climb))
        # WHEN each flies one step of a climb (or a descent) at the reference rate
        t_with = with_drag.update(est, sp, 0.004).thrust_demand
        t_without = without.update(est, sp, 0.004).thrust_demand
        with_drag.reset()
        without.reset()
        # THEN the thrusts differ by the drag m k ḣ_r the reference climb rate meets (up climbing, down descending)
        assert t_with - t_without == pytest.approx(m * 0.37 * climb, rel=1e-9)
    # AND EKF2_MCOEF retunes it in flight; a negative value is refused
    retune(with_drag, "ndo_pid", {**v, "EKF2_MCOEF": 0.2})
    assert with_drag.drag_per_mass == 0.2
    with pytest.raises(ValueError, match="drag_per_mass"):
        with_drag.set_drag(-0.1)


def test_euler_model_inversion_is_exact(rng):
    # GIVEN random attitudes and rates away from θ = ±90°
    m = EulerModel(0.012, 0.015, 0.027)
    for _ in range(200):
        eta = (rng.uniform(-1, 1), rng.uniform(-1.2, 1.2), rng.uniform(-3, 3))
        m.evaluate(eta, tuple(rng.normal(size=3)))
        a = tuple(rng.normal(size=3))
        # WHEN g⁻¹ then g are applied THEN the input comes back
        back = m.g_times(m.g_inverse_times(a))
        assert np.allclose(back, a, atol=1e-12)


def test_euler_model_f_matches_finite_difference_of_euler_rates(rng):
    # GIVEN a torque-free rigid body, η̈ must equal f(x) (g M = 0): compare with a finite difference of η̇ = E ω
    from simulator.dynamics import Trirotor  # test-only use of the simulator as an independent rigid body
    from simulator.airframe import table1 as sim_table1
    from simulator.environment import Environment
    from simulator.rotation import euler_from_quat, quat_from_euler
    plant = Trirotor(sim_table1(), Environment(ground_contact=False))
    plant.reset(pos_ned=(0, 0, -100), q_ned_frd=quat_from_euler(0.3, -0.4, 0.5), omega_frd=(0.5, -0.8, 1.1))
    plant.on_ground = False
    model = EulerModel(0.012, 0.012, 0.027)
    h = 1e-5

    def eta_dot_of(x):
        model.evaluate(euler_from_quat(tuple(x[6:10])), tuple(x[10:13]))
        return np.array(model.eta_dot), np.array(model.f)

    ed0, f0 = eta_dot_of(plant.x)
    plant.step((0, 0, 0, 0), h, 0.0)
    ed1, _ = eta_dot_of(plant.x)
    # THEN (η̇(t+h) − η̇(t)) / h ≈ f
    assert np.allclose((ed1 - ed0) / h, f0, atol=1e-3)


def test_wrap_pi():
    assert wrap_pi(math.pi + 0.1) == pytest.approx(-math.pi + 0.1)
    assert wrap_pi(-math.pi) == pytest.approx(math.pi)
    assert wrap_pi(0.3) == pytest.approx(0.3)



# ------------------------------------------------------------------------------------------------ the tilt limit
TRIM = math.radians(-7.5)  # [rad] a trim roll of the size the tail's side force needs
LIM = math.radians(45.0)


def _tilt_demand(whole: bool, east_error_m_s: float, north_error_m_s: float = 0.0) -> tuple[float, float]:
    """(roll, pitch) [rad] of one position-loop step at yaw 0 for a velocity error [m/s] (velocity control)."""
    from autopilot.control.outer import PositionLoop
    loop = PositionLoop(9.81, TRIM, PositionGains(tilt_max=LIM, tilt_whole=whole))
    nan = math.nan
    return loop.update((nan, nan), (0.0, 0.0), (0.0, 0.0), 0.0, 0.004, (north_error_m_s, east_error_m_s))


@pytest.mark.parametrize("east,north", [(-100.0, 0.0), (100.0, 0.0), (-60.0, 80.0), (0.0, -100.0)])
def test_mpc_tiltmax_air_bounds_the_whole_tilt_trim_included(east, north):
    # GIVEN a trim roll of -7.5° and a 45° limit on the whole tilt (PX4's MPC_TILTMAX_AIR)
    # WHEN the velocity error asks for far more than the limit, in any direction
    roll, pitch = _tilt_demand(True, east, north)
    # THEN the tilt (trim included) is at the limit, not past it, and the demand about trim keeps its direction
    assert math.hypot(roll, pitch) == pytest.approx(LIM, abs=1e-9)
    free_roll, free_pitch = _tilt_demand(True, east * 1e-3, north * 1e-3)  # unsaturated: the direction
    cross = (roll - TRIM) * free_pitch - pitch * (free_roll - TRIM)
    assert abs(cross) < 1e-9 and (roll - TRIM) * (free_roll - TRIM) + pitch * free_pitch > 0.0


def test_the_papers_law_limits_the_demand_about_trim_and_small_demands_are_the_same_both_ways():
    # GIVEN the same demand toward negative roll WHEN limited about trim (the paper's eq. 33) THEN the whole tilt is
    # the limit plus the trim (52.5°), the case that flew 57° in MAVSDK's follow-me example before the limit counted
    # the trim
    roll, pitch = _tilt_demand(False, -100.0)
    assert math.hypot(roll - TRIM, pitch) == pytest.approx(LIM, abs=1e-9)
    assert math.degrees(math.hypot(roll, pitch)) == pytest.approx(52.5, abs=1e-6)
    # AND a demand well inside the limit is not touched by either
    assert _tilt_demand(False, -1.0, 0.5) == _tilt_demand(True, -1.0, 0.5)
