"""``trirotor-report LOG``: a flight report like PX4's Flight Review, from this project's ULog files.

Reads the autopilot's flight log (``<data>/log/YYYY-MM-DD/HH_MM_SS.ulg``, topics in ``autopilot/logger/ulog_topics.py``)
and, when it can find one, the simulator's ground truth (``truth.ulg``, topics in ``simulator/truth_topics.py``),
and writes PNG plots (``trirotor_sitl/report_plots.py``) and one self-contained ``report.html`` (the PNGs embedded
as base64 ``data:`` URIs, no external references) with the flight summary: duration, altitude, distance flown,
modes with durations, events (the logged STATUSTEXT messages), parameters that differ from their defaults
(``autopilot.vehicle.parameters.all_params()``) and battery used.

Time: every plot's time axis is seconds since the flight log's start (its ULog header timestamp). The truth log's
timestamps are simulator time, which in this SITL is the autopilot's clock (HIL_SENSOR time in lockstep), so the
two align directly; truth outside the flight log's span is left out.

Finding ``truth.ulg`` when ``--truth`` is not given (the first rule that finds a file wins):

0. ``truth.ulg`` in the run folder the flight log names (its ``run_dir`` info entry, written by the autopilot
   when it runs with ``--log-dir``, as the launcher starts it): the flight's own truth, whatever ran since;
1. ``truth.ulg`` in the log's own folder, then in each of its parents up to 3 levels up (nearest first);
2. ``*/truth.ulg`` in the run folders next to it: the sub-folders of those same folders (nearest folder first).

Several candidates at one level: the one modified closest in time to the flight log. A found (not given) truth
log is used only if it overlaps the flight log in time and its positions agree with the estimate (RMS below
``TRUTH_MATCH_M``), else the report says why it was ignored. This covers the launcher's layouts: ``--log-dir
run/log`` puts truth in ``run/log/`` and flight logs in ``run/log/<date>/`` (rule 1); the default ``--log-dir
logs/latest`` puts truth in ``logs/latest/`` and flight logs in ``logs/log/<date>/`` (rule 2). Truth is
optional: without it the plots show the estimate only and say so.
"""
from __future__ import annotations

import argparse
import base64
import datetime as dt
import html
import logging
import math
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

log = logging.getLogger(__name__)

TRUTH_NAME = "truth.ulg"
SEARCH_LEVELS = 3  # parents of the log's folder searched for truth.ulg
DEFAULT_AIRFRAME = "table1"
TRUTH_MATCH_M = 3.0  # [m] a found truth.ulg whose positions differ more (RMS) from the estimate is another run's
DISTANCE_SAMPLE_S = 0.25  # [s] the estimate is resampled at this period for the distance flown (noise)
# PX4 vehicle_status.nav_state → the names Flight Review shows
NAV_STATE_NAMES = {0: "Manual", 1: "Altitude", 2: "Position", 3: "Mission", 4: "Hold", 5: "Return", 10: "Acro",
                   12: "Descend", 13: "Termination", 14: "Offboard", 15: "Stabilized", 17: "Takeoff", 18: "Land",
                   19: "Follow", 20: "Precision land", 21: "Orbit"}
LEVEL_NAMES = ("EMERGENCY", "ALERT", "CRITICAL", "ERROR", "WARNING", "NOTICE", "INFO", "DEBUG")
ARMED = 2  # vehicle_status.arming_state


@dataclass(frozen=True)
class ModeSpan:
    """One stretch of constant nav_state and arming [s since the log start]."""

    start: float
    end: float
    nav_state: int
    armed: bool

    @property
    def name(self) -> str:
        return NAV_STATE_NAMES.get(self.nav_state, f"nav_state {self.nav_state}") if self.armed else "Disarmed"


@dataclass(frozen=True)
class Event:
    """A logged message [s since the log start]; ``source`` is "autopilot" or "simulator"."""

    t: float
    level: str
    text: str
    source: str = "autopilot"


@dataclass
class FlightData:
    """The flight log (and the truth log, if any) on one time base: seconds since the flight log's start."""

    path: Path
    ulog: Any
    truth_path: Path | None
    truth: Any | None
    t0_us: int
    duration_s: float
    airframe: str
    modes: list[ModeSpan] = field(default_factory=list)
    events: list[Event] = field(default_factory=list)
    truth_note: str = ""  # why there is no truth (empty when there is)

    def topic(self, name: str) -> dict[str, np.ndarray] | None:
        """A flight-log topic's fields (first instance) plus ``t`` [s since the log start]; None if absent."""
        return _fields(self.ulog, name, self.t0_us, None)

    def truth_topic(self, name: str) -> dict[str, np.ndarray] | None:
        """A truth topic's fields within the flight log's span, plus ``t``; None without truth or topic."""
        return None if self.truth is None else _fields(self.truth, name, self.t0_us, self.duration_s)


def _fields(u: Any, name: str, t0_us: int, span_s: float | None) -> dict[str, np.ndarray] | None:
    d = next((d for d in u.data_list if d.name == name and d.multi_id == 0), None)
    if d is None or len(d.data["timestamp"]) == 0:
        return None
    t = (d.data["timestamp"].astype(np.int64) - t0_us) * 1e-6
    keep = slice(None) if span_s is None else (t >= 0.0) & (t <= span_s)
    out = {k: np.asarray(v)[keep] for k, v in d.data.items()}
    out["t"] = t[keep]
    return out if len(out["t"]) else None


def vec(d: dict[str, np.ndarray], name: str, n: int) -> np.ndarray:
    """The array field ``name[0..n-1]`` as an (n, samples) float array."""
    return np.stack([d[f"{name}[{i}]"].astype(float) for i in range(n)])


def euler_deg(q: np.ndarray) -> np.ndarray:
    """Roll, pitch, yaw [deg] (ZYX) from Hamilton quaternions q = (4, n) [w, x, y, z]; yaw unwrapped."""
    w, x, y, z = q
    roll = np.arctan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = np.arcsin(np.clip(2 * (w * y - z * x), -1.0, 1.0))
    yaw = np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    return np.degrees(np.stack([roll, pitch, np.unwrap(yaw)]))


# ---------------------------------------------------------------------------------------------- loading
def find_truth(log_path: Path, run_dir: str = "") -> Path | None:
    """The truth log for a flight log by the rules in the module docstring (None when there is none);
    ``run_dir``: the log's ``run_dir`` info entry ('' if it has none)."""
    if run_dir and (Path(run_dir) / TRUTH_NAME).is_file():
        return Path(run_dir) / TRUTH_NAME
    log_path = Path(log_path).resolve()
    folders = [log_path.parent, *list(log_path.parent.parents)[:SEARCH_LEVELS]]
    try:
        mtime = log_path.stat().st_mtime
    except OSError:
        mtime = 0.0
    for d in folders:
        if (d / TRUTH_NAME).is_file():
            return d / TRUTH_NAME
    for d in folders:
        try:
            found = sorted(p for p in d.glob(f"*/{TRUTH_NAME}") if p.is_file())
        except OSError:
            continue
        if found:
            return min(found, key=lambda p: abs(p.stat().st_mtime - mtime))
    return None


def _ulog(path: Path) -> Any:
    try:
        from pyulog import ULog
    except ImportError as e:  # pragma: no cover - pyulog is a dependency of the report
        raise SystemExit("trirotor-report needs pyulog: pip install pyulog") from e
    return ULog(str(path))


def _level(m: Any) -> str:
    """MAV_SEVERITY name of a logged message (its ASCII digit in ULog)."""
    lv = int(m.log_level) - ord("0")
    return LEVEL_NAMES[lv] if 0 <= lv < len(LEVEL_NAMES) else str(m.log_level)


def _mode_spans(status: dict[str, np.ndarray] | None, duration: float) -> list[ModeSpan]:
    if status is None:
        return []
    nav, armed, t = status["nav_state"].astype(int), status["arming_state"].astype(int) == ARMED, status["t"]
    starts = np.r_[0, np.nonzero((np.diff(nav) != 0) | (np.diff(armed) != 0))[0] + 1]
    ends = np.r_[t[starts[1:]], duration]
    return [ModeSpan(max(float(t[i]), 0.0) if k else 0.0, float(e), int(nav[i]), bool(armed[i]))
            for k, (i, e) in enumerate(zip(starts, ends))]


def _truth_agrees(u: Any, truth: Any, t0_us: int, limit_m: float = TRUTH_MATCH_M) -> bool:
    """A found truth log belongs to this flight: the estimated and true positions agree (RMS < limit_m)."""
    est = _fields(u, "vehicle_local_position", t0_us, None)
    tru = _fields(truth, "vehicle_local_position_groundtruth", t0_us, None)
    if est is None or tru is None:
        return True  # nothing to compare: trust the file
    err = [est[k].astype(float) - np.interp(est["t"], tru["t"], tru[k].astype(float)) for k in "xyz"]
    rms = float(np.sqrt(np.nanmean(np.sum(np.square(err), axis=0))))
    return rms < limit_m


def _load_truth(u: Any, log_path: Path, truth_path: Path | None, search: bool) -> tuple[Any, Path | None, str]:
    """(truth ULog or None, its path, why there is none) for the flight log ``u``."""
    searched = truth_path is None and search
    if searched:
        truth_path = find_truth(log_path, str(u.msg_info_dict.get("run_dir", "")))
    if truth_path is None:
        return None, None, (f"no {TRUTH_NAME} found next to {log_path.name} (searched {SEARCH_LEVELS} levels up)"
                            if searched else "no truth log given")
    try:
        truth = _ulog(truth_path)
    except Exception as e:  # noqa: BLE001 - a broken truth file must not stop the report
        why = f"truth log {truth_path} unreadable: {e}"
    else:
        if truth.last_timestamp < u.start_timestamp or truth.start_timestamp > u.last_timestamp:
            why = f"truth log {truth_path} does not overlap the flight log in time: ignored"
        elif searched and not _truth_agrees(u, truth, int(u.start_timestamp)):
            why = f"{truth_path} found, but its positions do not match this flight's (another run?): ignored"
        else:
            return truth, truth_path, ""
    log.warning("%s", why)
    return None, None, why


def load(log_path: Path, truth_path: Path | None = None, *, search_truth: bool = True) -> FlightData:
    """Read the flight log and its truth (``truth_path``, else found by ``find_truth`` when ``search_truth``)."""
    log_path = Path(log_path)
    u = _ulog(log_path)
    t0, t1 = int(u.start_timestamp), int(u.last_timestamp)
    truth, truth_path, note = _load_truth(u, log_path, truth_path, search_truth)
    info = u.msg_info_dict
    airframe = str(info.get("airframe") or info.get("sys_airframe")
                   or (truth.msg_info_dict.get("airframe") if truth is not None else "") or DEFAULT_AIRFRAME)
    fd = FlightData(log_path, u, truth_path, truth, t0, (t1 - t0) * 1e-6, airframe, truth_note=note)
    fd.modes = _mode_spans(fd.topic("vehicle_status"), fd.duration_s)
    sources = [(u, "autopilot")] + ([(truth, "simulator")] if truth is not None else [])
    for src, who in sources:
        for m in src.logged_messages:
            t = (int(m.timestamp) - t0) * 1e-6
            if who == "autopilot" or 0.0 <= t <= fd.duration_s:
                fd.events.append(Event(t, _level(m), m.message, who))
    fd.events.sort(key=lambda e: e.t)
    return fd


# ---------------------------------------------------------------------------------------------- summary
def _path_length(d: dict[str, np.ndarray], period_s: float | None) -> float:
    """3-D path length [m] of x/y/z, resampled at period_s [s] first (None: as logged)."""
    t = d["t"]
    ts = np.arange(t[0], t[-1], period_s) if period_s is not None and len(t) > 1 else t
    p = np.stack([np.interp(ts, t, d[k].astype(float)) for k in "xyz"])
    return float(np.nansum(np.linalg.norm(np.diff(p, axis=1), axis=0)))


def in_air_s(fd: FlightData) -> float:
    """Time not landed per vehicle_land_detected [s] (NaN without the topic)."""
    land = fd.topic("vehicle_land_detected")
    if land is None:
        return math.nan
    t = np.r_[land["t"], fd.duration_s]
    return float(np.sum(np.diff(t)[land["landed"] == 0]))


def mode_durations(fd: FlightData) -> list[tuple[str, float]]:
    """(mode name, total seconds) in order of first use."""
    out: dict[str, float] = {}
    for m in fd.modes:
        out[m.name] = out.get(m.name, 0.0) + m.end - m.start
    return list(out.items())


def changed_params(fd: FlightData) -> list[tuple[str, float, float | None]]:
    """(name, value at the log's start, default or None for an undeclared parameter) where they differ."""
    from autopilot.vehicle.parameters import all_params
    defaults = {p.name: p.default for p in all_params()}
    out = []
    for name, value in sorted(fd.ulog.initial_parameters.items()):
        d = defaults.get(name)
        if d is None or not math.isclose(float(value), d, rel_tol=1e-6, abs_tol=1e-9):
            out.append((name, float(value), d))
    return out


def summary(fd: FlightData) -> dict[str, str]:
    """The header's key figures as display strings."""
    s: dict[str, str] = {"Log": fd.path.name, "Airframe": fd.airframe}
    info = fd.ulog.msg_info_dict
    s["Software"] = f"{info.get('sys_name', '?')} {str(info.get('ver_sw', ''))[:12]}"
    start = fd.t0_us * 1e-6
    s["Duration"] = f"{fd.duration_s:.1f} s (vehicle time {start:.2f} s to {start + fd.duration_s:.2f} s)"
    air = in_air_s(fd)
    if math.isfinite(air):
        s["In air"] = f"{air:.1f} s"
    lp, tl = fd.topic("vehicle_local_position"), fd.truth_topic("vehicle_local_position_groundtruth")
    if lp is not None:
        alt = f"{float(np.nanmax(-lp['z'])):.2f} m above the origin (estimate)"
        if tl is not None:
            alt += f", {float(np.nanmax(-tl['z'])):.2f} m (truth)"
        s["Max altitude"] = alt
        dist = f"{_path_length(lp, DISTANCE_SAMPLE_S):.1f} m (3-D, estimate at {1 / DISTANCE_SAMPLE_S:g} Hz)"
        if tl is not None:
            dist += f", {_path_length(tl, None):.1f} m (truth)"
        s["Distance flown"] = dist
        s["Max speed"] = f"{float(np.nanmax(np.sqrt(lp['vx'] ** 2 + lp['vy'] ** 2 + lp['vz'] ** 2))):.2f} m/s"
    gp = fd.topic("vehicle_global_position")
    if gp is not None:
        s["Max altitude AMSL"] = f"{float(np.nanmax(gp['alt'])):.2f} m"
    b = fd.topic("battery_status")
    if b is not None:
        rem = b["remaining"].astype(float)
        low = float(np.nanmin(rem))  # not the last: disarmed, the estimate returns to the voltage-based charge
        used = f"{100 * (rem[0] - low):.1f} % ({100 * rem[0]:.1f} % at start, lowest {100 * low:.1f} %)"
        if np.isfinite(mah := b["discharged_mah"].astype(float)).any():
            used += f", {float(np.nanmax(mah) - np.nanmin(mah)):.0f} mAh"
        s["Battery used"] = used
        s["Battery voltage"] = (f"{b['voltage_v'][0]:.2f} V at start, min {np.nanmin(b['voltage_v']):.2f} V; "
                                f"max current {np.nanmax(b['current_a']):.1f} A")
    s["Modes"] = ", ".join(f"{n} {d:.1f} s" for n, d in mode_durations(fd)) or "no vehicle_status"
    s["Events"] = f"{len(fd.events)} logged messages"
    s["Ground truth"] = str(fd.truth_path) if fd.truth is not None else f"missing: {fd.truth_note}"
    return s


# ---------------------------------------------------------------------------------------------- HTML
_CSS = ("body{font-family:system-ui,sans-serif;margin:1.5em auto;max-width:1250px;color:#222}table{border-collapse:"
        "collapse;margin:.5em 0 1.2em}td,th{border:1px solid #ccc;padding:3px 8px;text-align:left;vertical-align:top}"
        "th{background:#f0f0f0}img{max-width:100%;border:1px solid #ddd;margin:.3em 0 1em}.warn{color:#a40;"
        "font-weight:bold}h2{border-bottom:1px solid #ccc;margin-top:1.5em}td.num{text-align:right}")


def _table(header: list[str] | None, rows: list[list[str]], num_cols: tuple[int, ...] = ()) -> str:
    e = html.escape
    head = "<tr>" + "".join(f"<th>{e(h)}</th>" for h in header) + "</tr>" if header else ""
    body = "".join("<tr>" + "".join(f"<td{' class=num' if i in num_cols else ''}>{e(c)}</td>"
                                    for i, c in enumerate(r)) + "</tr>" for r in rows)
    return f"<table>{head}{body}</table>"


def render_html(fd: FlightData, plots: list[tuple[str, Path | None, str]]) -> str:
    """The report page; ``plots`` = (title, PNG path or None when not drawn, note) in page order."""
    e = html.escape
    parts = [f"<!DOCTYPE html><html><head><meta charset='utf-8'><title>Flight report {e(fd.path.name)}</title>"
             f"<style>{_CSS}</style></head><body><h1>Flight report: {e(fd.path.name)}</h1>"]
    if fd.truth is None:
        parts.append(f"<p class=warn>Ground truth missing ({e(fd.truth_note)}): the plots show the estimate "
                     "only.</p>")
    parts.append("<h2 id=summary>Summary</h2>" + _table(None, [[k, v] for k, v in summary(fd).items()]))
    parts.append("<h2 id=modes>Flight modes</h2>" + _table(
        ["mode", "from [s]", "to [s]", "duration [s]"],
        [[m.name, f"{m.start:.2f}", f"{m.end:.2f}", f"{m.end - m.start:.2f}"] for m in fd.modes], (1, 2, 3))
        + "<p>Total per mode: " + e(", ".join(f"{n} {d:.1f} s" for n, d in mode_durations(fd))) + "</p>")
    parts.append("<h2 id=events>Events</h2>" + (_table(
        ["#", "time [s]", "level", "source", "message"],
        [[str(i), f"{ev.t:.2f}", ev.level, ev.source, ev.text] for i, ev in enumerate(fd.events, 1)], (0, 1))
        if fd.events else "<p>No logged messages.</p>")
        + "<p>The numbers mark the events as dotted lines in the time plots.</p>")
    changed = changed_params(fd)
    parts.append("<h2 id=parameters>Parameters that differ from their defaults</h2>" + (_table(
        ["name", "value", "default"], [[n, f"{v:g}", "not declared" if d is None else f"{d:g}"]
                                       for n, v, d in changed], (1, 2)) if changed else
        f"<p>None: all {len(fd.ulog.initial_parameters)} parameters at their defaults.</p>"))
    if fd.ulog.changed_parameters:
        parts.append("<p>Changed in flight:</p>" + _table(["time [s]", "name", "value"], [
            [f"{(int(t) - fd.t0_us) * 1e-6:.2f}", n, f"{v:g}"] for t, n, v in fd.ulog.changed_parameters], (0, 2)))
    for title, png, note in plots:
        anchor = png.stem if png is not None else title.split()[0].lower()
        parts.append(f"<h2 id={e(anchor)}>{e(title)}</h2>")
        if note:
            parts.append(f"<p>{e(note)}</p>")
        if png is not None:
            data = base64.b64encode(png.read_bytes()).decode("ascii")
            parts.append(f"<img alt='{e(title)}' src='data:image/png;base64,{data}'>")
    stamp = dt.datetime.now(dt.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    parts.append(f"<p><small>trirotor-report, {stamp}. Time axes: seconds since the log's start.</small></p>"
                 "</body></html>")
    return "\n".join(parts)


# ---------------------------------------------------------------------------------------------- CLI
def build_parser() -> argparse.ArgumentParser:
    from trirotor_sitl.options import Parser, help_text
    description, _ = help_text(__doc__)
    p = Parser(prog="trirotor-report", description=description,
               epilog="truth.ulg: the run folder the log names, then the log's folder and up to 3 parents, then "
                      "their sub-folders (run folders next to it).")
    p.add_argument("log", type=Path, help="The autopilot's flight log (.ulg).")
    p.add_argument("--truth", type=Path, default=None, metavar="FILE",
                   help="The simulator's truth.ulg (default: the flight's own, searched for as the epilog says).")
    p.add_argument("--no-truth", action="store_true", help="Do not look for a truth log; plot the estimate only.")
    p.add_argument("--out", type=Path, default=None, metavar="DIR",
                   help="Output folder (default: out/report/<log stem>/).")
    p.add_argument("--no-html", action="store_true", help="Write the PNGs only (default: PNGs and report.html).")
    p.add_argument("-v", "--verbose", action="store_true", help="Log progress (default: warnings only).")
    return p


def main(argv: list[str] | None = None) -> int:
    """Console script ``trirotor-report``: 0 on success, 2 for a missing or unreadable log."""
    a = build_parser().parse_args(argv)
    logging.basicConfig(level=logging.INFO if a.verbose else logging.WARNING, format="%(levelname)s %(message)s")
    if not a.log.is_file():
        print(f"trirotor-report: no such log: {a.log}", file=sys.stderr)
        return 2
    if a.truth is not None and not a.truth.is_file():
        print(f"trirotor-report: no such truth log: {a.truth}", file=sys.stderr)
        return 2
    t_start = time.perf_counter()
    try:
        fd = load(a.log, a.truth, search_truth=not a.no_truth)
    except Exception as e:  # noqa: BLE001 - pyulog raises many kinds on a bad file
        print(f"trirotor-report: cannot read {a.log}: {e}", file=sys.stderr)
        return 2
    out = a.out if a.out is not None else Path("out") / "report" / a.log.stem
    out.mkdir(parents=True, exist_ok=True)
    from trirotor_sitl import report_plots
    plots = report_plots.render_all(fd, out)
    print(f"trirotor-report: {fd.path} ({fd.duration_s:.1f} s), truth: "
          f"{fd.truth_path if fd.truth is not None else 'missing (' + fd.truth_note + ')'}")
    if not a.no_html:
        page = out / "report.html"
        page.write_text(render_html(fd, plots), encoding="utf-8")
        print(f"trirotor-report: {page}")
    n = sum(1 for _, p, _ in plots if p is not None)
    print(f"trirotor-report: {n} plots in {out} ({time.perf_counter() - t_start:.1f} s)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
