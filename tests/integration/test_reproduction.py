"""docs/model.md §9.2 metrics on synthetic traces with known answers, and the reproduction script end to end
(GIVEN / WHEN / THEN)."""
from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from autopilot.control.registry import NAMES
from trirotor_sitl.closed_loop import Scenario, Trace
from trirotor_sitl.metrics import (ATT_BAND_RAD, compute_metrics, hold_steps, integral_abs, ndo_check,
                                   settling_time, steady_mask, wrap_pi)
from trirotor_sitl.paper.spec import COLORS, LABELS

REPO_ROOT = Path(__file__).resolve().parents[2]
DT = 0.002  # [s] the 500 Hz control step of the paper's scenario
T = np.arange(15000) * DT  # 0 … 29.998 s, as closed_loop.run records it


def make_trace(t: np.ndarray = T, *, eta: np.ndarray | None = None, eta_ref: np.ndarray | None = None,
               h: np.ndarray | None = None, pos_xy: np.ndarray | None = None, vel: np.ndarray | None = None,
               rotor_cmd: np.ndarray | None = None, tilt_cmd: np.ndarray | None = None,
               saturated: np.ndarray | None = None, d_hat: np.ndarray | None = None,
               d_true: np.ndarray | None = None, scenario: Scenario | None = None) -> Trace:
    """A Trace of the paper's shape with everything at rest (η = η_r = 0, h = 1 m) unless given."""
    n = t.size
    z3 = np.zeros((n, 3))
    pos = np.zeros((n, 3))
    pos[:, 2] = -(np.ones(n) if h is None else h)
    if pos_xy is not None:
        pos[:, :2] = pos_xy
    return Trace(scenario=scenario or Scenario(), t=t,
                 eta=z3.copy() if eta is None else eta, eta_ref=z3.copy() if eta_ref is None else eta_ref,
                 pos_ned=pos, vel_ned=z3.copy() if vel is None else vel, omega_frd=z3.copy(),
                 rotor_cmd=np.full((n, 3), 12.0) if rotor_cmd is None else rotor_cmd,
                 tilt_cmd=np.full(n, 0.2) if tilt_cmd is None else tilt_cmd,
                 thrust=np.full(n, 7.9), moment=z3.copy(),
                 d_hat=z3.copy() if d_hat is None else d_hat, d_true=z3.copy() if d_true is None else d_true,
                 saturated=np.zeros(n, dtype=bool) if saturated is None else saturated, trim_roll=-0.12,
                 wall_s=1.5)


def _col(v: np.ndarray, axis: int) -> np.ndarray:
    out = np.zeros((v.size, 3))
    out[:, axis] = v
    return out


# --- steady window, integrals, RMS --------------------------------------------------------------------------------
def test_constant_errors_give_exact_rms_and_iae():
    # GIVEN a 30 s trace with constant attitude errors (0.01, −0.02, 0.005) rad and h 1 cm below its 1 m reference
    err = np.array([0.01, -0.02, 0.005])
    trace = make_trace(eta_ref=np.tile(err, (T.size, 1)), h=np.full(T.size, 0.99))
    # WHEN the metrics are computed
    m = compute_metrics(trace)
    # THEN the RMS errors are the constants' magnitudes
    assert (m["rms_e_phi"], m["rms_e_theta"], m["rms_e_psi"]) == pytest.approx(tuple(abs(err)), rel=1e-12)
    assert m["rms_h"] == pytest.approx(0.01, rel=1e-12)
    # AND the ZOH integrals cover exactly [0, 30] s: IAE = Σ|e|·30 s and 0.01 m·30 s
    assert m["iae_att"] == pytest.approx(float(np.sum(abs(err))) * 30.0, rel=1e-9)
    assert m["iae_h"] == pytest.approx(0.3, rel=1e-9)
    # AND OS_h follows the spec's formula literally: (max h − 1)·100 = −1 % (not clipped)
    assert m["os_h_pct"] == pytest.approx(-1.0, rel=1e-9)


def test_rms_uses_only_the_steady_window():
    # GIVEN an attitude error of 1 rad before t = 10 s and 0.001 rad from t = 10 s on
    e = np.where(T < 10.0, 1.0, 0.001)
    trace = make_trace(eta_ref=_col(e, 0))
    # WHEN the metrics are computed
    m = compute_metrics(trace)
    # THEN the RMS sees only W_ss = [10, 30] s, while the IAE integrates the whole run (10·1 + 20·0.001)
    assert m["rms_e_phi"] == pytest.approx(0.001, rel=1e-12)
    assert m["iae_att"] == pytest.approx(10.0 + 0.02, rel=1e-9)


def test_yaw_error_is_wrapped():
    # GIVEN a yaw reference of π − 0.01 rad and a yaw of −π + 0.01 rad (0.02 rad apart across the ±π seam)
    trace = make_trace(eta_ref=_col(np.full(T.size, math.pi - 0.01), 2),
                       eta=_col(np.full(T.size, -math.pi + 0.01), 2))
    # WHEN the metrics are computed
    m = compute_metrics(trace)
    # THEN the error is the short way round, 0.02 rad, not 2π − 0.02
    assert m["rms_e_psi"] == pytest.approx(0.02, abs=1e-12)
    assert float(wrap_pi(np.array([math.pi]))[0]) == pytest.approx(math.pi)
    assert float(wrap_pi(np.array([-math.pi]))[0]) == pytest.approx(math.pi)


def test_hold_steps_and_integral_of_a_ramp():
    # GIVEN e(t) = t sampled at 500 Hz
    # WHEN it is integrated by the left-rectangle (ZOH) rule
    val = integral_abs(T, T)
    # THEN the result is Σ t_k Δt = Δt² n(n−1)/2, close to ∫₀³⁰ t dt = 450 (lower by the rectangle bias 30·Δt/2)
    n = T.size
    assert val == pytest.approx(DT * DT * n * (n - 1) / 2.0, rel=1e-12)
    assert val == pytest.approx(450.0 - 30.0 * DT / 2.0, rel=1e-9)
    assert hold_steps(T).sum() == pytest.approx(30.0, rel=1e-12)


def test_too_short_trace_has_no_steady_window():
    # GIVEN a trace that ends at 5 s
    # WHEN the steady window is asked for
    # THEN it is an error, not an empty mean
    with pytest.raises(ValueError, match="steady window"):
        steady_mask(np.arange(0.0, 5.0, DT))


# --- settling times -------------------------------------------------------------------------------------------------
def test_exponential_decay_has_analytic_settling_time():
    # GIVEN θ(t) = 0.4 e^(−t/τ) with τ = 1 s, the other axes at rest
    tau = 1.0
    theta = 0.4 * np.exp(-T / tau)
    trace = make_trace(eta=_col(theta, 1))
    # WHEN the metrics are computed
    m = compute_metrics(trace)
    # THEN θ − θ̄ crosses the 0.008 rad band for the last time at t* = −τ ln((0.008 + θ̄)/0.4) ≈ ln 50 s, and the
    # reported time is the last sample still outside, i.e. within one step before t*
    theta_bar = float(theta[T >= 10.0].mean())  # ≈ 9e-7 rad, shifts t* by ≈ 1e-4 s
    t_star = -tau * math.log((ATT_BAND_RAD + theta_bar) / 0.4)
    assert t_star - DT < m["ts_th"] <= t_star
    assert m["ts_th"] == pytest.approx(math.log(50.0), abs=DT + 1e-3)
    # AND the axes that never left the band settle at t = 0, so ts_att = ts_th
    assert m["ts_phi"] == 0.0 and m["ts_psi"] == 0.0
    assert m["ts_att"] == m["ts_th"]
    # AND a monotonic decay only "undershoots" its W_ss mean by the tail: OS_th = (θ̄ − θ_end)/(0.4 − θ̄)·100 ≈ 2e-4 %
    assert m["os_th_pct"] == pytest.approx((theta_bar - theta[-1]) / (0.4 - theta_bar) * 100.0, rel=1e-9)
    assert m["os_th_pct"] < 1e-3


def test_signal_that_never_settles_is_none():
    # GIVEN θ(t) = 0.02 sin(πt) rad, a ±1.15° oscillation that outlasts the run
    theta = 0.02 * np.sin(np.pi * T)
    trace = make_trace(eta=_col(theta, 1))
    # WHEN the metrics are computed
    m = compute_metrics(trace)
    # THEN θ and hence the attitude never settle (None, the spec's "n/s")
    assert m["ts_th"] is None and m["ts_att"] is None
    # AND the amplitude is the half peak-to-peak, 0.02 rad in degrees
    assert m["amp_deg"] == pytest.approx(math.degrees(0.02), rel=1e-4)


@pytest.mark.parametrize("t_last, expect_none", [(28.5, False), (28.99, False), (29.2, True), (29.998, True)])
def test_last_second_rule(t_last, expect_none):
    # GIVEN a deviation that is outside a 0.1 band up to t_last and exactly zero after it
    dev = np.where(T <= t_last + 1e-9, 1.0, 0.0)
    # WHEN the settling time is computed (the run ends at 29.998 s)
    ts = settling_time(T, dev, 0.1)
    # THEN an exceedance in the final 1 s means "never settled", an earlier one is the settling time
    if expect_none:
        assert ts is None
    else:
        assert ts == pytest.approx(t_last, abs=DT)


def test_altitude_first_order_rise_settles_at_ln50_over_rate():
    # GIVEN h(t) = 1 − e^(−3t) m: a first-order rise to the 1 m reference with no overshoot
    h = 1.0 - np.exp(-3.0 * T)
    trace = make_trace(h=h)
    # WHEN the metrics are computed
    m = compute_metrics(trace)
    # THEN |h − h̄| > 0.02 m for the last time at ln(1/0.02)/3 s (h̄ = 1 to 1e-13), within one step
    t_star = math.log(1.0 / 0.02) / 3.0
    assert t_star - DT < m["ts_h"] <= t_star
    # AND OS_h = (max h − 1)·100 is zero to rounding, rms_h is e^(−30)-small
    assert m["os_h_pct"] == pytest.approx(0.0, abs=1e-9)
    assert m["rms_h"] < 1e-12


def test_altitude_bump_gives_overshoot_and_settling():
    # GIVEN h = 1 m plus a 5 cm Gaussian bump centred on t = 3 s (a sample instant)
    h = 1.0 + 0.05 * np.exp(-((T - 3.0) ** 2) / 0.02)
    trace = make_trace(h=h)
    # WHEN the metrics are computed
    m = compute_metrics(trace)
    # THEN OS_h = 5 % exactly, and h re-enters the ±0.02 m band for good at 3 + √(0.02 ln 2.5) s
    assert m["os_h_pct"] == pytest.approx(5.0, rel=1e-9)
    t_star = 3.0 + math.sqrt(0.02 * math.log(0.05 / 0.02))
    assert t_star - DT < m["ts_h"] <= t_star


def test_pitch_overshoot_percentage():
    # GIVEN θ falls from 0.4 rad through zero to −0.1 rad and returns to 0 (θ̄ = 0 over W_ss)
    theta = np.where(T < 2.0, 0.4 - 0.25 * T, np.maximum(-0.1 + 0.1 * (T - 2.0), -0.1))
    theta = np.where(T >= 3.0, 0.0, theta)
    trace = make_trace(eta=_col(theta, 1))
    # WHEN the metrics are computed
    m = compute_metrics(trace)
    # THEN OS_th = 0.1 / (0.4 − 0) · 100 = 25 %
    assert m["os_th_pct"] == pytest.approx(25.0, rel=1e-9)


# --- speed, position, actuators --------------------------------------------------------------------------------------
def test_speed_settling_and_horizontal_excursion():
    # GIVEN v_n = e^(−t) m/s, and a horizontal position of (3, 0) m before 5 s and (0.3, 0.4) m after
    vel = _col(np.exp(-T), 0)
    xy = np.where((T <= 5.0)[:, None], [3.0, 0.0], [0.3, 0.4])
    trace = make_trace(vel=vel, pos_xy=xy)
    # WHEN the metrics are computed
    m = compute_metrics(trace)
    # THEN |v| drops below 0.05 m/s for good at ln 20 s and max_xy only sees t > 5 s: √(0.3² + 0.4²) = 0.5 m
    assert m["t_v"] == pytest.approx(math.log(20.0), abs=DT)
    assert m["max_xy"] == pytest.approx(0.5, rel=1e-12)


def test_actuator_peaks_and_saturation_fraction():
    # GIVEN rotor commands that peak once at 21 rad/s, a tilt down to −0.5 rad, and 10 % of steps saturated
    rotor = np.full((T.size, 3), 12.0)
    rotor[1234, 2] = 21.0
    tilt = np.full(T.size, 0.2)
    tilt[500] = -0.5
    sat = np.zeros(T.size, dtype=bool)
    sat[::10] = True
    trace = make_trace(rotor_cmd=rotor, tilt_cmd=tilt, saturated=sat)
    # WHEN the metrics are computed
    m = compute_metrics(trace)
    # THEN the peaks and the saturation percentage are read off exactly
    assert m["peak_omega"] == 21.0
    assert m["peak_alpha_deg"] == pytest.approx(math.degrees(0.5))
    assert m["sat_pct"] == pytest.approx(10.0)
    assert m["mean_alpha_deg"] == pytest.approx(math.degrees(0.2))


# --- NDO check -------------------------------------------------------------------------------------------------------
def test_ndo_check_on_a_scaled_estimate():
    # GIVEN a true disturbance A sin(πt) per axis and an estimate that is 90 % of it
    amp = np.array([12.0, 13.0, 4.0])
    d_true = np.sin(np.pi * T)[:, None] * amp
    trace = make_trace(d_true=d_true, d_hat=0.9 * d_true)
    # WHEN the observer is checked over W_ss (exactly 10 periods)
    c = ndo_check(trace)
    # THEN the correlation is 1, RMS(d) = A/√2 and RMS(d̂ − d) = 0.1·A/√2 on every axis
    for i, ax in enumerate(("phi", "theta", "psi")):
        assert c[f"corr_{ax}"] == pytest.approx(1.0, abs=1e-12)
        assert c[f"rms_d_{ax}"] == pytest.approx(amp[i] / math.sqrt(2.0), rel=1e-9)
        assert c[f"rms_err_{ax}"] == pytest.approx(0.1 * amp[i] / math.sqrt(2.0), rel=1e-9)


def test_ndo_check_without_disturbance_has_undefined_correlation():
    # GIVEN no disturbance and a zero estimate
    # WHEN the observer is checked
    c = ndo_check(make_trace())
    # THEN the correlation is undefined (NaN), and both RMS values are zero
    assert math.isnan(c["corr_phi"])
    assert c["rms_d_phi"] == 0.0 and c["rms_err_phi"] == 0.0


# --- the controllers flown ------------------------------------------------------------------------------------
def test_every_registered_controller_has_a_label_and_a_colour():
    # GIVEN the controllers of the registry, which the reproduction flies
    # WHEN the report and the figures look up their label and colour
    # THEN every registered controller has both (a new registry entry needs them in trirotor_sitl/paper/spec.py)
    assert set(NAMES) <= set(LABELS), sorted(set(NAMES) - set(LABELS))
    assert set(NAMES) <= set(COLORS), sorted(set(NAMES) - set(COLORS))


# --- the script end to end -------------------------------------------------------------------------------------------
NUMERIC_KEYS = ("rms_e_phi", "rms_e_theta", "rms_e_psi", "rms_h", "os_th_pct", "os_h_pct", "amp_deg", "iae_att",
                "iae_h", "peak_omega", "peak_alpha_deg", "sat_pct", "max_xy", "mean_roll", "wall_s")
NULLABLE_KEYS = ("ts_th", "ts_att", "ts_h", "t_v")
FIGURES = ("fig3_attitude.png", "fig4_altitude.png", "fig5_control_inputs.png", "fig6_linear_velocity.png",
           "fig7_angular_velocity.png")


@pytest.mark.slow
def test_reproduce_paper_quick(tmp_path):
    # GIVEN the reproduction script run as a file from the repository root, primary scenario only
    cmd = [sys.executable, str(REPO_ROOT / "scripts" / "reproduce_paper.py"), "--quick", "--out", str(tmp_path)]
    # WHEN it runs
    proc = subprocess.run(cmd, cwd=REPO_ROOT, capture_output=True, text=True, timeout=300)
    # THEN it succeeds and writes the figures, the metrics and the report
    assert proc.returncode == 0, proc.stderr
    for name in (*FIGURES, "metrics.json", "report.md"):
        assert (tmp_path / name).stat().st_size > 0, name
    # AND metrics.json holds every controller's primary metrics as finite numbers (settling times may be null)
    doc = json.loads((tmp_path / "metrics.json").read_text())
    for ctrl in NAMES:
        m = doc[ctrl]
        for k in NUMERIC_KEYS:
            assert isinstance(m[k], (int, float)) and math.isfinite(m[k]), (ctrl, k, m[k])
        for k in NULLABLE_KEYS:
            assert m[k] is None or (isinstance(m[k], (int, float)) and math.isfinite(m[k])), (ctrl, k)
    # AND the NDO check and the run metadata are there
    for k in ("corr_phi", "corr_theta", "corr_psi", "rms_err_theta", "rms_d_theta"):
        assert math.isfinite(doc["ndo_check"][k])
    assert doc["meta"]["quick"] is True and math.isfinite(doc["meta"]["total_wall_s"])
    assert "scenarios" in doc
    # AND the NDO-PID beats PID on pitch in the primary scenario, as the report's acceptance check requires
    assert doc["pid"]["rms_e_theta"] > doc["ndo_pid"]["rms_e_theta"]
    assert "Project acceptance" in (tmp_path / "report.md").read_text()
