"""Sensor calibration as PX4 does it (pure: samples in, results and "[cal]" messages out; no clock, no I/O).
docs/calibration.md has the whole procedure and its measured residuals.

* ``CAL_*`` parameters (PX4's names and meaning): gyro offsets [rad/s]; accelerometer offsets [m/s²] and scale
  factors; magnetometer offsets [gauss], scale factors and off-diagonal (soft-iron) terms. ``CAL_ACC0_ID`` and
  friends name the calibrated device: 0 means "not calibrated", and arming is refused then. The defaults are the
  device ids of this SITL's sensors, calibrated, as PX4's SITL start-up sets them; a board with errors
  (``trirotor-sitl --sensor-errors``) starts from 0.
* ``sensor_cal`` reads them once; ``correct_imu`` / ``correct_mag``: a raw sample → the calibrated sensor-frame
  sample, ``(raw − offset) · scale`` (the magnetometer through its full symmetric matrix).
* ``SixSide``: the accelerometer's six-side calibration and the magnetometer's six rotations, with PX4's
  orientation detection (which axis is near ±g, the vehicle still) and its messages, in its order:
  "[cal] pending: …", "[cal] <side> orientation detected", "[cal] progress <n>",
  "[cal] <side> side done, rotate to a different side", "[cal] <side> side already completed".
* ``fit_accel`` (per-axis offset and scale from the six means) and ``fit_mag`` (an ellipsoid fit: hard-iron offset
  and a symmetric soft-iron matrix, normalised to keep the field's mean strength).
"""
from __future__ import annotations

import math
from typing import Final, Mapping, NamedTuple

import numpy as np

from autopilot.core.params import INT32, ParamDef
from autopilot.core.rotation import Vec3

# PX4 SITL's device ids of its simulated sensors (what its SITL start-up writes to CAL_*_ID)
ACCEL_DEVICE_ID: Final = 1310988
GYRO_DEVICE_ID: Final = 1310988
MAG_DEVICE_ID: Final = 197388
GRAVITY: Final = 9.80665
SIDES: Final = ("back", "front", "left", "right", "up", "down")  # PX4's order and names
SIDE_AXIS: Final = {"back": (0, 1.0), "front": (0, -1.0), "left": (1, 1.0), "right": (1, -1.0), "up": (2, 1.0),
                    "down": (2, -1.0)}  # the accelerometer axis near ±g on each side, and its sign
DETECT_ERR: Final = 0.25 * GRAVITY  # [m/s²] how near ±g the vertical axis must be (the others near 0)
STILL_RAD_S: Final = 0.1  # [rad/s] the gyro stays below this while a side is measured
ACCEL_SIDE_SAMPLES: Final = 250  # 1 s at 250 Hz
MAG_SIDE_TURN_RAD: Final = 2.0 * math.pi * 0.9  # [rad] turned about the vertical on each side


def _p(name: str, default: float, lo: float, hi: float, unit: str, what: str, kind: str = "REAL32") -> ParamDef:
    return ParamDef(name, default, lo, hi, unit, what, INT32 if kind == "INT32" else "REAL32", in_flight=False)


PARAMS: Final = [
    _p("CAL_GYRO0_ID", GYRO_DEVICE_ID, 0, 2**24, "", "Gyro 0 calibrated device id (0: not calibrated)", "INT32"),
    *[_p(f"CAL_GYRO0_{a}OFF", 0.0, -1.0, 1.0, "rad/s", f"Gyro 0 {a} offset") for a in "XYZ"],
    _p("CAL_ACC0_ID", ACCEL_DEVICE_ID, 0, 2**24, "", "Accelerometer 0 calibrated device id (0: not calibrated)",
       "INT32"),
    *[_p(f"CAL_ACC0_{a}OFF", 0.0, -5.0, 5.0, "m/s^2", f"Accelerometer 0 {a} offset") for a in "XYZ"],
    *[_p(f"CAL_ACC0_{a}SCALE", 1.0, 0.5, 1.5, "", f"Accelerometer 0 {a} scale factor") for a in "XYZ"],
    _p("CAL_MAG0_ID", MAG_DEVICE_ID, 0, 2**24, "", "Magnetometer 0 calibrated device id (0: not calibrated)",
       "INT32"),
    *[_p(f"CAL_MAG0_{a}OFF", 0.0, -2.0, 2.0, "gauss", f"Magnetometer 0 {a} offset (hard iron)") for a in "XYZ"],
    *[_p(f"CAL_MAG0_{a}SCALE", 1.0, 0.2, 3.0, "", f"Magnetometer 0 {a} scale factor (soft iron)") for a in "XYZ"],
    *[_p(f"CAL_MAG0_{a}ODIAG", 0.0, -0.5, 0.5, "", f"Magnetometer 0 off-diagonal factor {a} ({w})")
      for a, w in (("X", "xy"), ("Y", "xz"), ("Z", "yz"))],
]


class SensorCal(NamedTuple):
    """The CAL_* values in force, read once per parameter change (the per-sample path does no lookups)."""

    acc_off: Vec3
    acc_scale: Vec3
    gyro_off: Vec3
    mag_off: Vec3
    mag_w: tuple[Vec3, Vec3, Vec3]
    identity: bool  # nothing to correct (the defaults): samples pass through unchanged


def sensor_cal(p: Mapping[str, float]) -> SensorCal:
    def v3(fmt: str) -> Vec3:
        return (float(p[fmt.format("X")]), float(p[fmt.format("Y")]), float(p[fmt.format("Z")]))
    xs, ys, zs = p["CAL_MAG0_XSCALE"], p["CAL_MAG0_YSCALE"], p["CAL_MAG0_ZSCALE"]
    xy, xz, yz = p["CAL_MAG0_XODIAG"], p["CAL_MAG0_YODIAG"], p["CAL_MAG0_ZODIAG"]
    c = SensorCal(v3("CAL_ACC0_{}OFF"), v3("CAL_ACC0_{}SCALE"), v3("CAL_GYRO0_{}OFF"), v3("CAL_MAG0_{}OFF"),
                  ((xs, xy, xz), (xy, ys, yz), (xz, yz, zs)), False)
    ident = (c.acc_off == (0.0, 0.0, 0.0) and c.acc_scale == (1.0, 1.0, 1.0) and c.gyro_off == (0.0, 0.0, 0.0)
             and c.mag_off == (0.0, 0.0, 0.0) and c.mag_w == ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0)))
    return c._replace(identity=ident)


def correct_imu(c: SensorCal, accel: Vec3, gyro: Vec3) -> tuple[Vec3, Vec3]:
    """Raw sensor-frame accel [m/s²] and gyro [rad/s] → calibrated: (raw − offset) · scale, raw − offset."""
    o, k, g = c.acc_off, c.acc_scale, c.gyro_off
    return (((accel[0] - o[0]) * k[0], (accel[1] - o[1]) * k[1], (accel[2] - o[2]) * k[2]),
            (gyro[0] - g[0], gyro[1] - g[1], gyro[2] - g[2]))


def correct_mag(c: SensorCal, field: Vec3) -> Vec3:
    """Raw sensor-frame field [gauss] → calibrated: W (raw − offset), W from the scale and off-diagonal terms."""
    o, w = c.mag_off, c.mag_w
    d0, d1, d2 = field[0] - o[0], field[1] - o[1], field[2] - o[2]
    return (w[0][0] * d0 + w[0][1] * d1 + w[0][2] * d2, w[1][0] * d0 + w[1][1] * d1 + w[1][2] * d2,
            w[2][0] * d0 + w[2][1] * d1 + w[2][2] * d2)


def detect_side(accel: Vec3) -> str | None:
    """PX4's detect_orientation on a (mean) accelerometer reading: the side whose axis reads ±g, others ~0."""
    for side in SIDES:
        axis, sign = SIDE_AXIS[side]
        if abs(accel[axis] - sign * GRAVITY) < DETECT_ERR and all(
                abs(accel[k]) < DETECT_ERR for k in range(3) if k != axis):
            return side
    return None


def uncalibrated(p: Mapping[str, float]) -> list[str]:
    """Pre-arm failures for sensors without a calibration (PX4: a CAL_*_ID of 0)."""
    out = []
    for key, name in (("CAL_GYRO0_ID", "gyro"), ("CAL_ACC0_ID", "accelerometer"), ("CAL_MAG0_ID", "magnetometer")):
        if int(p[key]) == 0:
            out.append(f"{name} 0 uncalibrated: calibrate it (PREFLIGHT_CALIBRATION)")
    return out


class SixSide:
    """The six-side procedure shared by the accelerometer (hold each side still) and the magnetometer (on each
    side, turn the vehicle about the vertical). ``update`` takes one raw sample and returns the messages to say;
    ``done`` once every side has its data (``side_data``)."""

    def __init__(self, kind: str) -> None:
        self.kind = kind  # "accel" or "mag"
        self.side_data: dict[str, list[Vec3]] = {}
        self._current: str | None = None
        self._accel_ema: list[float] | None = None
        self._turned = 0.0  # [rad] about the vertical on the current side (mag)
        self._samples: list[Vec3] = []
        self._already: str | None = None

    def pending(self) -> str:
        return "[cal] pending: " + " ".join(s for s in SIDES if s not in self.side_data)

    @property
    def done(self) -> bool:
        return len(self.side_data) == len(SIDES)

    def update(self, accel: Vec3, gyro: Vec3, mag: Vec3 | None, dt_s: float) -> list[str]:
        out: list[str] = []
        e = self._accel_ema
        self._accel_ema = e = list(accel) if e is None else [0.9 * e[k] + 0.1 * accel[k] for k in range(3)]
        side = detect_side((e[0], e[1], e[2]))
        if self._current is None:
            still = max(abs(w) for w in gyro) < STILL_RAD_S
            if side is None or not still:
                self._already = None
                return out
            if side in self.side_data:
                if self._already != side:
                    self._already = side
                    out.append(f"[cal] {side} side already completed")
                return out
            self._current, self._samples, self._turned = side, [], 0.0
            out += ["[cal] detected rest position, hold still...", f"[cal] {side} orientation detected",
                    "[cal] Rotate vehicle" if self.kind == "mag" else f"[cal] Hold still, measuring {side} side"]
            return out
        cur = self._current
        if side != cur:  # it left the side before it was done: start that side again
            self._current = None
            out.append(f"[cal] {cur} side interrupted: hold it again")
            return out
        if self.kind == "accel":
            if max(abs(w) for w in gyro) > STILL_RAD_S:
                self._samples = []  # moved: measure again
                return out
            self._samples.append(accel)
            finished = len(self._samples) >= ACCEL_SIDE_SAMPLES
        else:
            axis = SIDE_AXIS[cur][0]
            self._turned += abs(gyro[axis]) * dt_s
            if mag is not None:
                self._samples.append(mag)
            finished = self._turned >= MAG_SIDE_TURN_RAD
        if finished:
            self.side_data[cur] = self._samples
            self._current = None
            out.append(f"[cal] progress <{round(100 * len(self.side_data) / len(SIDES))}>")
            out.append(f"[cal] {cur} side done, rotate to a different side")
            if not self.done:
                out += [self.pending(), "[cal] hold vehicle still on a pending side"]
        return out


class AccelFit(NamedTuple):
    offset: Vec3  # [m/s²]
    scale: Vec3  # [-]


def fit_accel(side_data: Mapping[str, list[Vec3]]) -> AccelFit:
    """Per axis: offset = the mean of its +g and −g readings, scale = 2 g / their difference."""
    means = {s: np.mean(np.array(v), axis=0) for s, v in side_data.items()}
    off, sc = [], []
    for axis, (up, down) in enumerate((("back", "front"), ("left", "right"), ("up", "down"))):
        hi, lo = means[up][axis], means[down][axis]  # the side where the axis reads +g, and −g
        off.append(float((hi + lo) / 2.0))
        sc.append(float(2.0 * GRAVITY / (hi - lo)))
    return AccelFit((off[0], off[1], off[2]), (sc[0], sc[1], sc[2]))


class MagFit(NamedTuple):
    offset: Vec3  # [gauss] hard iron
    matrix: tuple[Vec3, Vec3, Vec3]  # symmetric soft-iron correction
    residual: float  # [-] RMS of (|calibrated| / mean − 1) over the samples


def fit_mag(samples: list[Vec3]) -> MagFit:
    """Ellipsoid fit x^T M x + 2 v^T x = 1 by least squares; offset h = −M⁻¹v; W = √M scaled to det 1 times the
    ellipsoid's geometric-mean radius, so the calibrated field keeps the raw field's mean strength."""
    x = np.array(samples, dtype=float)
    if len(x) < 30:
        raise ValueError(f"magnetometer calibration: {len(x)} samples, 30 needed")
    cx, cy, cz = x[:, 0], x[:, 1], x[:, 2]
    d = np.column_stack([cx * cx, cy * cy, cz * cz, 2 * cx * cy, 2 * cx * cz, 2 * cy * cz, 2 * cx, 2 * cy, 2 * cz])
    u, *_ = np.linalg.lstsq(d, np.ones(len(x)), rcond=None)
    m = np.array([[u[0], u[3], u[4]], [u[3], u[1], u[5]], [u[4], u[5], u[2]]])
    v = u[6:9]
    h = -np.linalg.solve(m, v)
    k = 1.0 + h @ m @ h
    if not k > 0:
        raise ValueError("magnetometer calibration: the samples do not lie on an ellipsoid")
    a = m / k  # (x − h)^T A (x − h) = 1
    evals, evecs = np.linalg.eigh(a)
    if evals.min() <= 0:
        raise ValueError("magnetometer calibration: the samples do not lie on an ellipsoid (too few directions)")
    sqrt_a = evecs @ np.diag(np.sqrt(evals)) @ evecs.T  # |√A (x − h)| = 1
    radius = float(np.prod(1.0 / np.sqrt(evals)) ** (1.0 / 3.0))  # the geometric-mean radius
    w = sqrt_a * radius
    cal = (x - h) @ w.T
    r = np.linalg.norm(cal, axis=1)
    resid = float(np.sqrt(np.mean((r / r.mean() - 1.0) ** 2)))
    wt = tuple(tuple(float(w[i, j]) for j in range(3)) for i in range(3))
    return MagFit((float(h[0]), float(h[1]), float(h[2])), wt, resid)  # type: ignore[arg-type]
