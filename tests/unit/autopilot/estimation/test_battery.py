"""Battery estimator: load compensation, coulomb counting, fusion, latched warnings, bad input (GIVEN / WHEN / THEN).

The discharge tests use a small LiPo open-circuit curve of their own (the autopilot never imports the simulator).
"""
from __future__ import annotations

import math

import pytest

from autopilot.core.params import ParamStore
from autopilot.estimation.battery import (NO_ESTIMATE, PARAMS, BatteryEstimator, BatteryParams, BatteryWarning,
                                          battery_params)

N, CAP_MAH, R_PACK = 3, 2200.0, 0.045  # the test pack: 3S, 2200 mAh, 0.045 Ω (0.015 Ω per cell)
V_EMPTY, V_CHARGED = 3.6, 4.05  # [V] per cell, the parameter defaults
THR = dict(low_thr=0.25, crit_thr=0.15, emergen_thr=0.07)  # the commander's BAT_*_THR defaults
DT_US = 100_000  # [µs] 10 Hz readings (the tests hold at the simulator's 2 Hz as well)
DT_S = DT_US * 1e-6
# a generic LiPo cell: open-circuit voltage [V] against state of charge [-]
_SOC = (0.0, 0.1, 0.2, 0.5, 0.8, 0.9, 1.0)
_OCV = (3.30, 3.60, 3.68, 3.80, 3.96, 4.05, 4.20)


def ocv_cell(soc: float) -> float:
    s = min(max(soc, 0.0), 1.0)
    k = next(k for k in range(1, len(_SOC)) if s <= _SOC[k])
    return _OCV[k - 1] + (s - _SOC[k - 1]) / (_SOC[k] - _SOC[k - 1]) * (_OCV[k] - _OCV[k - 1])


def map_error(soc: float) -> float:
    """[-] what the linear V_EMPTY..V_CHARGED map of this curve's open-circuit voltage reads minus the truth."""
    return min(max((ocv_cell(soc) - V_EMPTY) / (V_CHARGED - V_EMPTY), 0.0), 1.0) - soc


def make(**kw: float) -> BatteryEstimator:
    return BatteryEstimator(BatteryParams(**{**THR, **kw}))  # type: ignore[arg-type]


def cell_v_for(soc_v: float) -> float:
    """[V] the at-rest cell voltage the linear map reads as soc_v."""
    return V_EMPTY + soc_v * (V_CHARGED - V_EMPTY)


def hold(e: BatteryEstimator, volt: float, amp: float, seconds: float, t_us: int = 0):
    """Feed a constant reading for `seconds`; return (last estimate, next time [µs])."""
    est = NO_ESTIMATE
    for _ in range(round(seconds * 1e6 / DT_US)):
        est = e.update(volt, amp, t_us)
        t_us += DT_US
    return est, t_us


def test_params_are_declared_with_px4_names_and_build_a_store():
    # GIVEN the declarations and the commander's thresholds / WHEN a store is built from them
    store = ParamStore(PARAMS)
    values = {**store.values, "BAT_LOW_THR": 0.25, "BAT_CRIT_THR": 0.15, "BAT_EMERGEN_THR": 0.07}
    p = battery_params(values)
    # THEN the names are PX4's and the typed view carries this airframe's pack
    assert store.order == ["BAT1_N_CELLS", "BAT1_V_EMPTY", "BAT1_V_CHARGED", "BAT1_CAPACITY", "BAT1_R_INTERNAL"]
    assert (p.n_cells, p.v_empty, p.v_charged, p.capacity_mah, p.r_internal_ohm) == (3, 3.6, 4.05, 2200.0, 0.015)


def test_impossible_voltage_range_is_refused():
    with pytest.raises(ValueError, match="BAT1_V_EMPTY"):
        make(v_empty=4.1, v_charged=4.05)


def test_no_estimate_before_the_first_valid_reading():
    # GIVEN a new estimator / WHEN only a NaN reading arrives / THEN remaining is NaN and nothing is counted
    e = make()
    est = e.update(math.nan, 1.0, 0)
    assert math.isnan(est.remaining) and est.warning is BatteryWarning.NONE and est.discharged_mah == 0.0
    assert e.rejected["voltage"] == 1


def test_full_pack_at_rest_reads_full():
    # GIVEN a freshly charged pack (4.20 V per cell, above V_CHARGED) drawing the avionics' 0.5 A
    e = make()
    # WHEN 10 s of readings / THEN remaining is exactly 1: any cell voltage at or above V_CHARGED maps to 1, and the
    # 1.4 mAh counted in 10 s only bounds it from above (1 − 1.4/2200 > 0.999)
    est, _ = hold(e, N * 4.20 - 0.5 * R_PACK, 0.5, 10.0)
    assert est.remaining == pytest.approx(1.0, abs=1e-3)
    assert est.warning is BatteryWarning.NONE


def test_partly_charged_pack_at_rest_reads_the_linear_map():
    # GIVEN no capacity (voltage only) and a pack at rest at 3.90 V per cell / THEN (3.90 − 3.6) / 0.45
    e = make(capacity_mah=-1.0)
    est, _ = hold(e, N * 3.90, 0.0, 5.0)
    assert est.remaining == pytest.approx((3.90 - V_EMPTY) / (V_CHARGED - V_EMPTY), abs=1e-9)
    assert est.cell_voltage_v == pytest.approx(3.90, abs=1e-9)


def test_sag_under_load_is_compensated_with_a_known_resistance():
    # GIVEN a pack whose open-circuit voltage is 3.85 V per cell, voltage only, BAT1_R_INTERNAL = 0.015 Ω per cell
    ocv = 3.85
    at_rest, _ = hold(make(capacity_mah=-1.0), N * ocv, 0.0, 5.0)
    # WHEN it delivers 8 A: the terminals sag by 8 · 0.045 = 0.36 V
    loaded, _ = hold(make(capacity_mah=-1.0), N * ocv - 8.0 * R_PACK, 8.0, 5.0)
    uncompensated, _ = hold(make(capacity_mah=-1.0, r_internal_ohm=0.0), N * ocv - 8.0 * R_PACK, 8.0, 5.0)
    # THEN the estimate under load equals the one at rest, where ignoring the sag would read 0.27 less
    assert loaded.remaining == pytest.approx(at_rest.remaining, abs=1e-9)
    assert loaded.cell_voltage_v == pytest.approx(ocv, abs=1e-9)
    assert at_rest.remaining - uncompensated.remaining == pytest.approx(0.12 / 0.45, abs=1e-6)


def test_a_current_step_leaves_no_transient_in_the_voltage_estimate():
    # GIVEN a pack at rest / WHEN the current steps to 8 A (voltage and current are low-passed alike)
    e = make(capacity_mah=-1.0)
    before, t = hold(e, N * 3.85, 0.0, 2.0)
    during = [e.update(N * 3.85 - 8.0 * R_PACK, 8.0, t + k * DT_US).remaining for k in range(30)]
    # THEN the voltage-based estimate does not move while the filters settle
    assert max(abs(r - before.remaining) for r in during) < 1e-9


def test_resistance_is_estimated_online_when_unknown():
    # GIVEN BAT1_R_INTERNAL < 0 / WHEN the current varies between 4 and 12 A for 60 s at a slowly falling voltage
    e = make(r_internal_ohm=-1.0)
    t, est = 0, NO_ESTIMATE
    for k in range(600):
        amp = 4.0 if (k // 20) % 2 == 0 else 12.0
        est = e.update(N * (3.95 - 1e-4 * k) - amp * R_PACK, amp, t)
        t += DT_US
    # THEN the per-cell estimate is within 10 % of 0.015 Ω
    assert est.r_internal_ohm == pytest.approx(R_PACK / N, rel=0.1)


def test_coulomb_counting_matches_current_times_time():
    # GIVEN a full pack / WHEN 10 A is drawn for 360 s (the first and last readings 360 s apart)
    e = make()
    t, est = 0, NO_ESTIMATE
    for _ in range(round(360.0 / DT_S) + 1):
        est = e.update(N * 4.20, 10.0, t)
        t += DT_US
    # THEN 10 A · 360 s / 3.6 = 1000 mAh, and with the voltage still reading full, remaining follows the count
    assert est.discharged_mah == pytest.approx(1000.0, abs=1e-6)
    assert est.remaining == pytest.approx(1.0 - 1000.0 / CAP_MAH, abs=1e-6)
    # AND the time remaining is the remaining charge at that current
    assert est.time_remaining_s == pytest.approx(est.remaining * CAP_MAH * 3.6 / 10.0, rel=1e-6)


def test_coulomb_counting_integrates_a_ramp_exactly():
    # GIVEN a current ramping linearly from 0 to 20 A over 100 s / THEN ½ · 20 A · 100 s / 3.6 mAh
    e = make()
    est = NO_ESTIMATE
    n = round(100.0 / DT_S)
    for k in range(n + 1):
        est = e.update(N * 4.0, 20.0 * k / n, k * DT_US)
    assert est.discharged_mah == pytest.approx(0.5 * 20.0 * 100.0 / 3.6, rel=1e-9)


def test_time_remaining_is_unknown_without_capacity_or_current():
    assert math.isnan(hold(make(capacity_mah=-1.0), N * 3.9, 8.0, 2.0)[0].time_remaining_s)
    assert math.isnan(hold(make(), N * 3.9, 0.0, 2.0)[0].time_remaining_s)


def test_warnings_rise_at_the_thresholds_and_do_not_recover():
    # GIVEN a voltage-only estimator (remaining is the linear map) and the thresholds 0.25 / 0.15 / 0.07
    e = make(capacity_mah=-1.0)
    t = 0
    levels = []
    # WHEN the pack reads just above and just below each threshold in turn, then recovers to 0.9
    for soc_v in (0.30, 0.251, 0.249, 0.151, 0.149, 0.071, 0.069, 0.9):
        est, t = hold(e, N * cell_v_for(soc_v), 0.0, 10.0, t)
        levels.append(est.warning)
    # THEN each level starts strictly below its threshold, and EMERGENCY stays once reached
    W = BatteryWarning
    assert levels == [W.NONE, W.NONE, W.LOW, W.LOW, W.CRITICAL, W.CRITICAL, W.EMERGENCY, W.EMERGENCY]
    # AND reset() (a new pack) clears it
    e.reset()
    assert hold(e, N * cell_v_for(0.9), 0.0, 2.0, t)[0].warning is W.NONE


def test_a_low_voltage_glitch_under_load_does_not_raise_a_warning():
    # GIVEN a half-full pack under 8 A / WHEN one reading sags by 1 V for 0.1 s (a current spike not yet measured)
    e = make()
    est, t = hold(e, N * 3.8 - 8.0 * R_PACK, 8.0, 5.0)
    e.update(N * 3.8 - 8.0 * R_PACK - 1.0, 8.0, t)
    est, _ = hold(e, N * 3.8 - 8.0 * R_PACK, 8.0, 5.0, t + DT_US)
    # THEN the 1 s voltage filter keeps the estimate above the low threshold
    assert est.warning is BatteryWarning.NONE


@pytest.mark.parametrize("volt, amp, reason", [(math.nan, 8.0, "voltage"), (math.inf, 8.0, "voltage"),
                                               (-11.0, 8.0, "voltage"), (0.0, 8.0, "voltage"),
                                               (40.0, 8.0, "voltage"), (11.4, math.nan, "current"),
                                               (11.4, -math.inf, "current"), (11.4, -5.0, "current"),
                                               (11.4, 1e4, "current")])
def test_bad_readings_are_ignored_and_counted(volt, amp, reason):
    # GIVEN an estimator after 5 s of good readings
    e = make()
    good, t = hold(e, 11.4, 8.0, 5.0)
    # WHEN a bad reading arrives
    est = e.update(volt, amp, t)
    # THEN the estimate is the previous one, the reason is counted, and the next good reading continues the count
    assert est == good and e.rejected[reason] == 1
    nxt = e.update(11.4, 8.0, t + DT_US)
    assert nxt.discharged_mah == pytest.approx(good.discharged_mah + 8.0 * 2 * DT_S / 3.6, rel=1e-9)


def test_a_reading_without_increasing_time_is_ignored():
    e = make()
    good, t = hold(e, 11.4, 8.0, 1.0)
    assert e.update(11.4, 8.0, t - DT_US) == good and e.update(11.4, 8.0, t - DT_US) == good
    assert e.rejected["time"] == 2


def test_not_measured_current_counts_as_zero():
    # GIVEN PX4's -1 A "not measured" / THEN the voltage is still used and nothing is discharged
    est, _ = hold(make(), N * 3.9, -1.0, 2.0)
    assert est.discharged_mah == 0.0 and est.current_a == 0.0 and not math.isnan(est.remaining)


def discharge(e: BatteryEstimator, true_cap_mah: float = CAP_MAH, mean_a: float = 8.0):
    """Fly a full pack down to 2 % at a hover current with ripple; yield (true soc, estimate) every reading."""
    soc, k = 1.0, 0
    while soc > 0.02:
        t_s = k * DT_S
        amp = mean_a + 1.5 * math.sin(2.0 * math.pi * t_s / 7.0) + (0.8 if int(t_s) % 3 == 0 else 0.0)
        yield soc, e.update(N * ocv_cell(soc) - amp * R_PACK, amp, k * DT_US)
        soc -= amp * DT_S / 3.6 / true_cap_mah
        k += 1


def test_simulated_discharge_is_tracked_conservatively():
    # GIVEN the pack's capacity and resistance / WHEN it is flown from full to 2 % at about 8 A (~16 min)
    track = list(discharge(make()))
    # THEN down to 10 % true charge the estimate lies between the truth (the count) and the linear voltage map,
    # which reads up to 0.10 low on this curve: never more than 0.01 optimistic, and within −0.08 overall
    for soc, est in track:
        if soc >= 0.1:
            assert min(0.0, map_error(soc)) - 0.01 <= est.remaining - soc <= 0.01, soc
    assert min(est.remaining - soc for soc, est in track if soc >= 0.1) >= -0.08
    # AND every warning comes no later than the truth crosses its threshold
    for level, thr in ((BatteryWarning.LOW, 0.25), (BatteryWarning.CRITICAL, 0.15), (BatteryWarning.EMERGENCY, 0.07)):
        first_soc = next(soc for soc, est in track if est.warning >= level)
        assert first_soc >= thr


def test_an_aged_pack_is_pulled_down_by_its_voltage():
    # GIVEN BAT1_CAPACITY 2200 mAh but a pack that holds only 1800 / WHEN it is flown down
    track = list(discharge(make(), true_cap_mah=1800.0))
    # THEN counting alone would be 0.18 high at 10 %, the voltage pull keeps the error within 0.05 ...
    assert max(est.remaining - soc for soc, est in track if soc >= 0.1) <= 0.05
    # ... and the vehicle is told CRITICAL while about 15 % is truly left (before 12 %)
    assert next(soc for soc, est in track if est.warning >= BatteryWarning.CRITICAL) >= 0.12


def test_voltage_only_discharge_is_the_linear_map_of_the_open_circuit_voltage():
    # GIVEN no capacity / WHEN flown down / THEN the estimate is the linear map of the true open-circuit voltage
    # (the load compensation removes the sag) within 0.01 of filter lag; against the truth that is the map's own
    # error on this curve, −0.06 .. +0.10 between 20 % and 90 %
    for soc, est in discharge(make(capacity_mah=-1.0)):
        if 0.2 <= soc <= 0.9:
            assert est.remaining - soc == pytest.approx(map_error(soc), abs=0.01), soc


def test_while_disarmed_the_estimate_is_the_voltage_reading():
    # GIVEN a full pack seen first (a start-up reading), then the real pack at rest reading 40 %
    e = make()
    e.update(N * cell_v_for(1.0), 0.5, 0, armed=False)
    est, _ = hold_armed(e, N * cell_v_for(0.4), 0.0, 5.0, DT_US, armed=False)
    # THEN after the 1 s voltage filter has settled (5 τ) the estimate is the voltage's (not pulled there at
    # PX4's rate of 0.03 (1 − soc_v) per second, which would take over a minute)
    assert est.remaining == pytest.approx(0.4, abs=0.01)


def test_a_collapsing_voltage_in_flight_brings_the_estimate_down_at_once():
    # GIVEN an armed vehicle on a pack estimated at 60 %
    e = make()
    est, t = hold_armed(e, N * cell_v_for(0.6) - 8.0 * R_PACK, 8.0, 5.0, 0)
    assert est.remaining > 0.5
    # WHEN a damaged pack's load-compensated voltage collapses to the empty voltage for 5 s
    est, _ = hold_armed(e, N * (V_EMPTY - 0.2) - 8.0 * R_PACK, 8.0, 5.0, t)
    # THEN the estimate is at most VOLT_CEILING above empty and the warning is critical or worse
    assert est.remaining <= 0.05 + 1e-9 and est.warning >= BatteryWarning.CRITICAL


def hold_armed(e: BatteryEstimator, volt: float, amp: float, seconds: float, t_us: int, armed: bool = True):
    est = NO_ESTIMATE
    for _ in range(round(seconds * 1e6 / DT_US)):
        est = e.update(volt, amp, t_us, armed=armed)
        t_us += DT_US
    return est, t_us
