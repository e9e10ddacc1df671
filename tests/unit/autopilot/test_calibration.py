"""Sensor calibration's pure parts (autopilot/commander/calibration.py): PX4's orientation detection, the six-side
procedure and its messages, the accelerometer and magnetometer fits on synthetic data with known errors, and the
correction they give. GIVEN / WHEN / THEN."""
from __future__ import annotations

import math

import numpy as np
import pytest

from autopilot.commander.calibration import (GRAVITY, PARAMS, SIDE_AXIS, SIDES, SixSide, correct_imu, correct_mag,
                                             detect_side, fit_accel, fit_mag, sensor_cal, uncalibrated)

DEFAULTS = {d.name: d.default for d in PARAMS}


def side_accel(side: str, offset=(0.0, 0.0, 0.0), scale=(1.0, 1.0, 1.0)) -> tuple[float, float, float]:
    axis, sign = SIDE_AXIS[side]
    a = [0.0, 0.0, 0.0]
    a[axis] = sign * GRAVITY
    return tuple(a[k] * scale[k] + offset[k] for k in range(3))  # type: ignore[return-value]


def test_each_side_is_detected_by_the_axis_that_reads_g_as_px4_names_them():
    assert detect_side((0.0, 0.0, -GRAVITY)) == "down" and detect_side((0.0, 0.0, GRAVITY)) == "up"
    assert detect_side((GRAVITY, 0.0, 0.0)) == "back" and detect_side((-GRAVITY, 0.0, 0.0)) == "front"
    assert detect_side((0.0, GRAVITY, 0.0)) == "left" and detect_side((0.0, -GRAVITY, 0.0)) == "right"
    # AND a vehicle held at 45° is on no side
    assert detect_side((0.0, GRAVITY / math.sqrt(2), -GRAVITY / math.sqrt(2))) is None


def test_the_six_side_procedure_says_px4s_messages_and_collects_each_side_once():
    six = SixSide("accel")
    out: list[str] = []
    for side in ("down", "down", "left"):  # down twice: the second time is "already completed"
        for _ in range(400):
            out += six.update(side_accel(side), (0.0, 0.0, 0.0), None, 0.004)
        for _ in range(10):  # moved away between sides
            out += six.update((0.0, 0.0, 0.0), (1.0, 0.0, 0.0), None, 0.004)
    assert "[cal] down orientation detected" in out and "[cal] progress <17>" in out
    assert out.index("[cal] progress <17>") < out.index("[cal] down side done, rotate to a different side")
    assert "[cal] down side already completed" in out and "[cal] left side done, rotate to a different side" in out
    assert "[cal] pending: back front right up" in out and set(six.side_data) == {"down", "left"}


def test_the_accelerometer_fit_recovers_offsets_and_scales_exactly_from_noise_free_sides():
    off, sc = (0.3, -0.2, 0.25), (1.02, 0.99, 0.985)
    data = {s: [side_accel(s, off, sc)] * 10 for s in SIDES}
    f = fit_accel(data)
    assert f.offset == pytest.approx(off, abs=1e-12)
    assert [f.scale[k] * sc[k] for k in range(3)] == pytest.approx([1.0] * 3, abs=1e-12)
    # AND the correction it gives takes every side back to ±g
    p = DEFAULTS | {f"CAL_ACC0_{a}OFF": f.offset[i] for i, a in enumerate("XYZ")} | \
        {f"CAL_ACC0_{a}SCALE": f.scale[i] for i, a in enumerate("XYZ")}
    for s in SIDES:
        a, _ = correct_imu(sensor_cal(p), side_accel(s, off, sc), (0.0, 0.0, 0.0))
        assert a == pytest.approx(side_accel(s), abs=1e-9)


def test_the_magnetometer_fit_recovers_hard_and_soft_iron_up_to_the_fields_strength():
    # GIVEN samples of a 0.5 gauss field seen in many directions through A (soft) plus h (hard)
    rng = np.random.default_rng(1)
    d = rng.normal(size=(600, 3))
    field = 0.5 * d / np.linalg.norm(d, axis=1, keepdims=True)
    a = np.array([[1.06, 0.03, -0.02], [0.03, 0.95, 0.04], [-0.02, 0.04, 1.02]])
    h = np.array([0.12, -0.18, 0.07])
    raw = field @ a.T + h
    f = fit_mag([tuple(r) for r in raw])
    # THEN the offset is h and the corrected samples lie on a sphere (residual ~0)
    assert f.offset == pytest.approx(tuple(h), abs=1e-9) and f.residual < 1e-9
    w = np.array(f.matrix)
    assert np.allclose(w, w.T)
    p = DEFAULTS | {f"CAL_MAG0_{ax}OFF": f.offset[i] for i, ax in enumerate("XYZ")} | {
        "CAL_MAG0_XSCALE": w[0, 0], "CAL_MAG0_YSCALE": w[1, 1], "CAL_MAG0_ZSCALE": w[2, 2],
        "CAL_MAG0_XODIAG": w[0, 1], "CAL_MAG0_YODIAG": w[0, 2], "CAL_MAG0_ZODIAG": w[1, 2]}
    c = sensor_cal(p)
    radii = [np.linalg.norm(correct_mag(c, tuple(r))) for r in raw[:50]]
    assert max(radii) - min(radii) < 1e-9
    # AND too few samples, or samples all in one plane, are refused with the reason
    with pytest.raises(ValueError, match="samples"):
        fit_mag([tuple(r) for r in raw[:10]])
    flat = raw.copy()
    flat[:, 2] = h[2]
    with pytest.raises(ValueError):
        fit_mag([tuple(r) for r in flat])


def test_a_zero_device_id_is_an_uncalibrated_sensor_and_the_defaults_pass_samples_unchanged():
    assert uncalibrated(DEFAULTS) == []
    assert uncalibrated(DEFAULTS | {"CAL_MAG0_ID": 0}) == ["magnetometer 0 uncalibrated: calibrate it "
                                                           "(PREFLIGHT_CALIBRATION)"]
    assert sensor_cal(DEFAULTS).identity
