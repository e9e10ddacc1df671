"""The figures of ``trirotor-report`` (matplotlib, Agg backend): one PNG per function in ``PLOTS``.

Every time plot shares one axis (seconds since the log start), shades the flight modes behind the data like
Flight Review (nav_state changes; a legend of the modes under the figure), marks the logged events as numbered
dotted lines (the numbers of the report's events table), and puts each panel's legend outside it on the right so
that no legend hides data. Series of different scales get their own panels. Without ground truth the figures
show the estimate only and the title says so.
"""
from __future__ import annotations

import logging
import textwrap
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402
from matplotlib.patches import Patch  # noqa: E402

from trirotor_sitl.report import euler_deg, vec  # noqa: E402

if TYPE_CHECKING:
    from trirotor_sitl.report import FlightData

log = logging.getLogger(__name__)

DPI = 100
WIDTH_IN = 13.0
EST, SP = dict(color="C0", lw=1.8, zorder=2), dict(color="C1", lw=1.3, ls="--", zorder=3)
TRUTH = dict(color="k", lw=0.9, alpha=0.8, zorder=4)  # thin, on top: the estimate shows around it
MODE_COLORS = {"Takeoff": "#8fd18f", "Hold": "#9ec9ff", "Land": "#f5b971", "Mission": "#c7a6f5", "Return": "#f58f8f",
               "Position": "#e5e58a", "Altitude": "#f2d0a4", "Stabilized": "#d9d9d9", "Offboard": "#8fe0e0",
               "Orbit": "#f0a8d8", "Follow": "#b8e0a0", "Termination": "#ff6060", "Disarmed": "#eeeeee"}
NO_TRUTH = " (estimate only: no ground truth)"
PlotFn = Callable[["FlightData"], "tuple[Figure | None, str]"]


# ---------------------------------------------------------------------------------------------- helpers
def _gapped(t: np.ndarray, *ys: np.ndarray, gap_s: float = 0.5) -> tuple[np.ndarray, ...]:
    """NaN rows inserted where samples are more than gap_s apart, so that lines do not bridge gaps."""
    t = np.asarray(t, float)
    if len(t) < 2:
        return (t, *[np.asarray(y, float) for y in ys])
    cut = np.nonzero(np.diff(t) > gap_s)[0] + 1
    return (np.insert(t, cut, np.nan), *[np.insert(np.asarray(y, float), cut, np.nan) for y in ys])


def _line(ax, t, y, label: str, style: dict) -> None:
    tt, yy = _gapped(t, y)
    if np.isfinite(yy).any():
        ax.plot(tt, yy, label=label, **style)


def _robust_ylim(ax, series: list[np.ndarray], q: float = 0.1) -> int:
    """Scale ``ax`` to the q..100-q percentiles of ``series`` (plus a margin), so that a few samples far out (a
    touchdown, where the ground contact stops the body in one step) do not flatten the rest of the flight;
    the number of samples left outside (0: nothing clipped, the axis is matplotlib's own)."""
    y = np.concatenate([np.asarray(v, dtype=float).ravel() for v in series]) if series else np.empty(0)
    y = y[np.isfinite(y)]
    if len(y) < 100:
        return 0
    lo, hi = np.percentile(y, [q, 100.0 - q])
    margin = 0.25 * max(hi - lo, 1e-9)
    lo, hi = lo - margin, hi + margin
    outside = int(np.count_nonzero((y < lo) | (y > hi)))
    if outside:
        ax.set_ylim(lo, hi)
    return outside


def _time_fig(fd: "FlightData", rows: int, title: str, ncols: int = 1, row_h: float = 2.2,
              truth_used: bool = True) -> tuple[Figure, np.ndarray]:
    fig, axes = plt.subplots(rows, ncols, sharex=True, squeeze=False, layout="constrained",
                             figsize=(WIDTH_IN, 1.4 + row_h * rows), dpi=DPI)
    note = "\n" + NO_TRUTH.strip(" ()") if truth_used and fd.truth is None else ""
    lines = [w for part in title.split("\n") for w in textwrap.wrap(part, 130)]
    fig.suptitle("\n".join(lines) + note, fontsize=13)
    return fig, axes


def _finish_time(fig: Figure, axes: np.ndarray, fd: "FlightData") -> None:
    """Mode bands, event markers, labels, legends outside on the right, the mode legend under the figure."""
    used: dict[str, str] = {}
    for ax in axes.flat:
        for m in fd.modes:
            c = MODE_COLORS.get(m.name, "#dddddd")
            ax.axvspan(m.start, m.end, color=c, alpha=0.35, lw=0, zorder=0)
            used.setdefault(m.name, c)
        for ev in fd.events:
            ax.axvline(ev.t, color="0.35", ls=":", lw=0.9, zorder=1)
        ax.set_xlim(0.0, max(fd.duration_s, 1e-3))
        ax.grid(True, alpha=0.3)
    labels = [tuple(ax.get_legend_handles_labels()[1]) for ax in axes.flat]
    shared = len(set(labels)) == 1  # the same series in every panel: one legend, top right
    for ax, lab in zip(axes.flat, labels):
        if lab and (not shared or ax is axes[0, -1]):
            ax.legend(loc="upper left", bbox_to_anchor=(1.005, 1.0), fontsize=8, borderaxespad=0.0)
    for ax in axes[0]:
        for i, ev in enumerate(fd.events, 1):
            ax.annotate(str(i), (ev.t, 1.0), xycoords=("data", "axes fraction"), ha="center", va="bottom",
                        fontsize=8, color="0.15", fontweight="bold")
    for ax in axes[-1]:
        ax.set_xlabel("time since log start [s]")
    if used:
        fig.legend(handles=[Patch(color=c, alpha=0.5, label=n) for n, c in used.items()], loc="outside lower center",
                   ncol=len(used), fontsize=8, title="flight mode (shaded); dotted lines: events (numbered)",
                   title_fontsize=8, frameon=False)


def _rms(e: np.ndarray) -> float:
    e = e[np.isfinite(e)]
    return float(np.sqrt(np.mean(e * e))) if len(e) else float("nan")


# ---------------------------------------------------------------------------------------------- figures
def attitude(fd: "FlightData") -> tuple[Figure | None, str]:
    """Roll, pitch, yaw [deg]: estimate vs setpoint vs truth."""
    va = fd.topic("vehicle_attitude")
    if va is None:
        return None, "no vehicle_attitude in the log"
    est = euler_deg(vec(va, "q", 4))
    sp, tr = fd.topic("vehicle_attitude_setpoint"), fd.truth_topic("vehicle_attitude_groundtruth")
    spe = euler_deg(vec(sp, "q_d", 4)) if sp is not None else None
    tre = euler_deg(vec(tr, "q", 4)) if tr is not None else None
    fig, axes = _time_fig(fd, 3, "Attitude: estimate vs setpoint vs truth [deg]")
    for i, name in enumerate(("roll", "pitch", "yaw")):
        ax = axes[i, 0]
        _line(ax, va["t"], est[i], "estimate", EST)
        if spe is not None:
            y = spe[i] if i < 2 else _align_yaw(va["t"], est[2], sp["t"], spe[2])
            _line(ax, sp["t"], y, "setpoint", SP)
        if tre is not None:
            y = tre[i] if i < 2 else _align_yaw(va["t"], est[2], tr["t"], tre[2])
            _line(ax, tr["t"], y, "truth", TRUTH)
        ax.set_ylabel(f"{name} [deg]")
    _finish_time(fig, axes, fd)
    return fig, "Euler angles (ZYX) from the quaternions; yaw unwrapped. The setpoint exists while the controller runs."


def _align_yaw(t_ref: np.ndarray, y_ref: np.ndarray, t: np.ndarray, y: np.ndarray) -> np.ndarray:
    """y shifted by whole turns to start on the same branch as the reference."""
    k = np.round((np.interp(t[0], t_ref, y_ref) - y[0]) / 360.0)
    return y + 360.0 * k


def rates(fd: "FlightData") -> tuple[Figure | None, str]:
    """Body rates p, q, r [deg/s]: estimate vs truth (and the rate setpoint where the log has one)."""
    av = fd.topic("vehicle_angular_velocity")
    if av is None:
        return None, "no vehicle_angular_velocity in the log"
    tr, sp = fd.truth_topic("vehicle_angular_velocity_groundtruth"), fd.topic("vehicle_rates_setpoint")
    fig, axes = _time_fig(fd, 3, "Body rates (FRD): estimate vs truth [deg/s]")
    est = np.degrees(vec(av, "xyz", 3))
    clipped = 0
    for i, (name, spk) in enumerate((("roll rate p", "roll"), ("pitch rate q", "pitch"), ("yaw rate r", "yaw"))):
        ax = axes[i, 0]
        shown = [est[i]]
        _line(ax, av["t"], est[i], "estimate", EST)
        if sp is not None:
            shown.append(np.degrees(sp[spk].astype(float)))
            _line(ax, sp["t"], shown[-1], "setpoint", SP)
        if tr is not None:
            shown.append(np.degrees(tr[f"xyz[{i}]"].astype(float)))
            _line(ax, tr["t"], shown[-1], "truth", TRUTH)
        clipped += _robust_ylim(ax, shown)
        ax.set_ylabel(f"{name} [deg/s]")
    _finish_time(fig, axes, fd)
    no_sp = sp is None or not np.isfinite(sp["roll"]).any()
    notes = ["This attitude law makes no rate setpoint (logged as NaN)."] if no_sp else []
    if clipped:
        notes.append(f"{clipped} samples beyond the 0.1-99.9 % range are off the axes (short spikes).")
    return fig, " ".join(notes)


def local_position(fd: "FlightData") -> tuple[Figure | None, str]:
    """x, y, z [m] and vx, vy, vz [m/s] (NED): estimate vs setpoint vs truth."""
    lp = fd.topic("vehicle_local_position")
    if lp is None:
        return None, "no vehicle_local_position in the log"
    sp, tr = fd.topic("vehicle_local_position_setpoint"), fd.truth_topic("vehicle_local_position_groundtruth")
    fig, axes = _time_fig(fd, 3, "Local position [m] and velocity [m/s], NED from the estimator's origin",
                          ncols=2)
    for i, (p, v) in enumerate((("x", "vx"), ("y", "vy"), ("z", "vz"))):
        for j, (k, unit) in enumerate(((p, "m"), (v, "m/s"))):
            ax = axes[i, j]
            _line(ax, lp["t"], lp[k], "estimate", EST)
            if sp is not None:
                _line(ax, sp["t"], sp[k], "setpoint", SP)
            if tr is not None:
                _line(ax, tr["t"], tr[k], "truth", TRUTH)
            ax.set_ylabel(f"{k} ({'north' if i == 0 else 'east' if i == 1 else 'down'}) [{unit}]")
    _finish_time(fig, axes, fd)
    return fig, ""


def altitude(fd: "FlightData") -> tuple[Figure | None, str]:
    """Altitude above the origin (−z) [m] and climb rate (−vz) [m/s]: estimate vs setpoint vs truth."""
    lp = fd.topic("vehicle_local_position")
    if lp is None:
        return None, "no vehicle_local_position in the log"
    sp, tr = fd.topic("vehicle_local_position_setpoint"), fd.truth_topic("vehicle_local_position_groundtruth")
    fig, axes = _time_fig(fd, 2, "Altitude above the origin (−z) [m] and climb rate (−vz) [m/s]", row_h=2.6)
    for ax, k, label in ((axes[0, 0], "z", "altitude [m]"), (axes[1, 0], "vz", "climb rate [m/s]")):
        _line(ax, lp["t"], -lp[k].astype(float), "estimate", EST)
        if sp is not None:
            _line(ax, sp["t"], -sp[k].astype(float), "setpoint", SP)
        if tr is not None:
            _line(ax, tr["t"], -tr[k].astype(float), "truth", TRUTH)
        ax.set_ylabel(label)
    _finish_time(fig, axes, fd)
    return fig, ""


def track(fd: "FlightData") -> tuple[Figure | None, str]:
    """Top-down track (north up, east right) [m]: flown (estimate), truth, setpoint path."""
    lp = fd.topic("vehicle_local_position")
    if lp is None:
        return None, "no vehicle_local_position in the log"
    sp, tr = fd.topic("vehicle_local_position_setpoint"), fd.truth_topic("vehicle_local_position_groundtruth")
    mp = fd.topic("mission_progress")
    total = int(np.max(mp["total"])) if mp is not None else 0
    plan = (f"mission of {total} items, {int(np.max(mp['reached_count']))} reached; the plan itself is not in "
            "the log: setpoint path shown") if total > 0 else "no mission: setpoint path shown"
    fig, ax = plt.subplots(figsize=(10.5, 8.0), dpi=DPI, layout="constrained")
    ax.set_title("Top-down track, north up [m]" + (NO_TRUTH if fd.truth is None else "") + f"\n{plan}", fontsize=12)
    ax.plot(lp["y"], lp["x"], label="flown (estimate)", **EST)
    if sp is not None:
        ok = np.isfinite(sp["x"]) & np.isfinite(sp["y"])
        ax.plot(sp["y"][ok], sp["x"][ok], label="setpoint path", **{**SP, "lw": 2.2})
    if tr is not None:
        ax.plot(tr["y"], tr["x"], label="truth", **TRUTH)
    ax.plot(0, 0, "k+", ms=14, mew=2, label="origin")
    ax.plot(lp["y"][0], lp["x"][0], "g^", ms=10, label=f"start (t = {lp['t'][0]:.1f} s)")
    ax.plot(lp["y"][-1], lp["x"][-1], "rs", ms=9, label=f"end (t = {lp['t'][-1]:.1f} s)")
    ax.set_xlabel("east [m]")
    ax.set_ylabel("north [m]")
    ax.set_aspect("equal", adjustable="box")
    xs, ys = np.r_[lp["y"], 0.0], np.r_[lp["x"], 0.0]
    if tr is not None:
        xs, ys = np.r_[xs, tr["y"]], np.r_[ys, tr["x"]]
    cx, cy, half = (xs.max() + xs.min()) / 2, (ys.max() + ys.min()) / 2, max(np.ptp(xs), np.ptp(ys), 1.0) / 2 * 1.15
    ax.set_xlim(cx - half, cx + half)
    ax.set_ylim(cy - half, cy + half)
    ax.grid(True, alpha=0.3)
    fig.legend(loc="outside right upper", fontsize=9)
    return fig, "At least 1 m × 1 m is shown, so that a hover's noise does not look like a journey."


def actuators(fd: "FlightData") -> tuple[Figure | None, str]:
    """Rotor speeds [rad/s], tail tilt servo [deg], collective thrust [N]: command vs truth."""
    ao = fd.topic("actuator_outputs")
    if ao is None:
        return None, "no actuator_outputs in the log"
    from autopilot.control.model import by_name
    tr, al, ts = fd.truth_topic("actuator_groundtruth"), fd.topic("allocation"), fd.topic("tilt_servo")
    model = _model(fd.airframe, by_name)
    fig, axes = _time_fig(fd, 3, "Actuators: rotor speed commands [rad/s], tail tilt servo [deg], collective "
                          "thrust [N]")
    ax = axes[0, 0]
    for i, name in enumerate(("ω1 tail", "ω2 front-left", "ω3 front-right")):
        _line(ax, ao["t"], ao[f"output[{i}]"], name, dict(color=f"C{i}", lw=1.6))
        if tr is not None:
            _line(ax, tr["t"], tr[f"rotor_speed[{i}]"], "_", dict(color="k", lw=0.8, ls="--", alpha=0.8))
    if tr is not None:
        ax.plot([], [], color="k", lw=0.8, ls="--", label="truth (plant)")
    if model is not None:
        ax.axhline(model.omega_max, color="r", ls=":", lw=1, label=f"ω_max {model.omega_max:g}")
    ax.set_ylabel("rotor speed [rad/s]")
    ax = axes[1, 0]
    t_tilt, tilt = (ts["t"], ts["command"]) if ts is not None else (ao["t"], ao["output[3]"])
    _line(ax, t_tilt, np.degrees(tilt.astype(float)), "tilt command", EST)
    if tr is not None:
        _line(ax, tr["t"], np.degrees(tr["tilt"].astype(float)), "tilt truth", TRUTH)
    ax.set_ylabel("tail tilt α [deg]")
    ax = axes[2, 0]
    if al is not None:
        _line(ax, al["t"], al["thrust"], "achieved", EST)
        _line(ax, al["t"], al["thrust_demand"], "demanded", SP)
    else:
        asp = fd.topic("vehicle_attitude_setpoint")
        if asp is not None:
            _line(ax, asp["t"], -asp["thrust_body[2]"].astype(float), "−thrust_body[2] (normalised)", EST)
    if model is not None and al is not None:
        ax.axhline(model.mass * model.gravity, color="0.3", ls="-.", lw=1, label=f"weight m·g {model.mass * model.gravity:.2f}")
    ax.set_ylabel("collective thrust [N]")
    _finish_time(fig, axes, fd)
    return fig, "Commands from actuator_outputs / tilt_servo / allocation; truth from the simulator's actuator_groundtruth."


def _model(airframe: str, by_name):
    try:
        return by_name(airframe)
    except Exception:  # noqa: BLE001
        log.warning("airframe %r unknown to autopilot.control.model: using table1", airframe)
        return by_name("table1")


def ndo(fd: "FlightData") -> tuple[Figure | None, str]:
    """NDO estimate d̂ vs the applied disturbance torque / inertia [rad/s²], and allocation saturation."""
    nd = fd.topic("ndo_disturbance")
    if nd is None:
        return None, "no ndo_disturbance in the log"
    from autopilot.control.model import by_name
    m = _model(fd.airframe, by_name)
    inertia = (m.ixx, m.iyy, m.izz)
    dg, al = fd.truth_topic("disturbance_groundtruth"), fd.topic("allocation")
    fig, axes = _time_fig(fd, 4, "NDO disturbance estimate $\\hat{d}$ vs applied torque / inertia [rad/s²]; allocation "
                          f"saturation\ninertia of the autopilot's model '{m.name}' (ixx {m.ixx:g}, iyy {m.iyy:g}, "
                          f"izz {m.izz:g} kg m²): the log does not carry the inertia")
    for i, ch in enumerate(("φ (roll)", "θ (pitch)", "ψ (yaw)")):
        ax = axes[i, 0]
        if dg is not None:
            _line(ax, dg["t"], dg[f"torque_frd[{i}]"].astype(float) / inertia[i], "applied τ/I (truth)", TRUTH)
        _line(ax, nd["t"], nd[f"d_hat[{i}]"], "$\\hat{d}$ estimate", EST)
        ax.set_ylabel(f"{ch} [rad/s²]")
    ax = axes[3, 0]
    note = ""
    if al is not None:
        sat = al["saturated"].astype(float)
        _line(ax, al["t"], al["rp_scale"], "roll/pitch moment scale", dict(color="C2", lw=1.3))
        _line(ax, al["t"], al["yaw_scale"], "yaw moment scale", dict(color="C4", lw=1.3, ls="--"))
        _line(ax, al["t"], sat, "saturated (1 = yes)", dict(color="C3", lw=1.0, drawstyle="steps-post"))
        _line(ax, al["t"], al["thrust_clamped"].astype(float), "thrust clamped (1 = yes)",
              dict(color="C1", lw=1.0, ls=":", drawstyle="steps-post"))
        note = f"Allocation saturated {100 * float(np.mean(sat)):.1f} % of the logged control steps."
        ax.set_ylim(-0.1, 1.15)
    ax.set_ylabel("allocation scale / flag")
    _finish_time(fig, axes, fd)
    if dg is None:
        note += " No disturbance_groundtruth: the applied disturbance is unknown."
    return fig, ("d̂ is in the Euler-angle (η̈) channels, the applied torque in body FRD: they agree at small angles. "
                 + note).strip()


def battery(fd: "FlightData") -> tuple[Figure | None, str]:
    """Battery voltage [V], current [A], remaining [%]."""
    b = fd.topic("battery_status")
    if b is None:
        return None, "no battery_status in the log"
    fig, axes = _time_fig(fd, 3, "Battery: voltage [V], current [A], remaining [%]", truth_used=False, row_h=1.9)
    _line(axes[0, 0], b["t"], b["voltage_v"], "voltage", EST)
    _line(axes[1, 0], b["t"], b["current_a"], "current", dict(color="C3", lw=1.4))
    _line(axes[2, 0], b["t"], 100 * b["remaining"].astype(float), "remaining (onboard estimate)",
          dict(color="C2", lw=1.4))
    for ax, lab in zip(axes[:, 0], ("voltage [V]", "current [A]", "remaining [%]")):
        ax.set_ylabel(lab)
    _finish_time(fig, axes, fd)
    return fig, ""


def estimation_error(fd: "FlightData") -> tuple[Figure | None, str]:
    """Estimate − truth: position N/E and D [m], roll/pitch and yaw [deg], RMS in the legends."""
    lp, va = fd.topic("vehicle_local_position"), fd.topic("vehicle_attitude")
    tl, ta = fd.truth_topic("vehicle_local_position_groundtruth"), fd.truth_topic("vehicle_attitude_groundtruth")
    if tl is None or ta is None or lp is None or va is None:
        return None, "Not drawn: it needs ground truth (" + (fd.truth_note or "truth topics missing") + ")."
    fig, axes = _time_fig(fd, 4, "Estimation error (estimate − truth, truth interpolated onto the estimate's "
                          "times): position [m], attitude [deg]", row_h=2.0)
    for ax, keys in ((axes[0, 0], ("x", "y")), (axes[1, 0], ("z",))):
        for k in keys:
            e = lp[k].astype(float) - np.interp(lp["t"], tl["t"], tl[k].astype(float))
            _line(ax, lp["t"], e, f"{k} ({dict(x='north', y='east', z='down')[k]}) RMS {_rms(e):.3f} m",
                  dict(lw=1.2, color=dict(x="C0", y="C2", z="C4")[k]))
    q = vec(ta, "q", 4)
    qi = np.stack([np.interp(va["t"], ta["t"], q[i]) for i in range(4)])
    qi /= np.linalg.norm(qi, axis=0)
    est, tru = euler_deg(vec(va, "q", 4)), euler_deg(qi)
    err = est - tru
    err[2] = (err[2] + 180.0) % 360.0 - 180.0
    for ax, idx in ((axes[2, 0], (0, 1)), (axes[3, 0], (2,))):
        for i in idx:
            name = ("roll", "pitch", "yaw")[i]
            _line(ax, va["t"], err[i], f"{name} RMS {_rms(err[i]):.3f}°", dict(lw=1.2, color=f"C{i}"))
    for ax, lab in zip(axes[:, 0], ("north/east [m]", "down [m]", "roll/pitch [deg]", "yaw [deg]")):
        ax.set_ylabel(lab)
        ax.axhline(0.0, color="0.4", lw=0.8)
    _finish_time(fig, axes, fd)
    return fig, ""


PLOTS: tuple[tuple[str, str, PlotFn], ...] = (
    ("attitude", "Attitude", attitude), ("rates", "Body rates", rates),
    ("local_position", "Local position and velocity", local_position), ("altitude", "Altitude", altitude),
    ("track", "Track (top-down)", track), ("actuators", "Actuators and thrust", actuators),
    ("ndo", "Disturbance observer and allocation", ndo), ("battery", "Battery", battery),
    ("estimation_error", "Estimation error", estimation_error))


def render_all(fd: "FlightData", out_dir: Path) -> list[tuple[str, Path | None, str]]:
    """Every figure as ``out_dir/<name>.png``: (title, path or None when not drawn, note) in page order."""
    out_dir.mkdir(parents=True, exist_ok=True)
    results = []
    for name, title, fn in PLOTS:
        try:
            fig, note = fn(fd)
        except Exception as e:  # noqa: BLE001 - one broken plot must not cost the whole report
            log.exception("plot %s failed", name)
            fig, note = None, f"Not drawn: {type(e).__name__}: {e}"
        path = out_dir / f"{name}.png"
        if fig is None:
            path.unlink(missing_ok=True)  # not a stale one from an earlier report in the same folder
            path = None
        else:
            fig.savefig(path, dpi=DPI)
            plt.close(fig)
            log.info("wrote %s", path)
        results.append((title, path, note))
    return results
