"""Campaign specs (GIVEN / WHEN / THEN): expansion into runs, stable ids, and every bad spec refused with the
field named before anything starts."""
from __future__ import annotations

import math

import numpy as np
import pytest

from trirotor_sitl.campaign.metrics import Trace, evaluate
from trirotor_sitl.campaign.spec import DEFAULTS, SpecError, build


def test_a_grid_times_random_samples_times_seeds():
    # GIVEN a 2 × 3 grid, 4 random samples and 2 seeds
    spec = {"name": "x", "seeds": [1, 2], "grid": {"wind_n_m_s": [0.0, 2.0], "controller": ["ndo_pid", "pid", "cascade"]},
            "random": {"n": 4, "seed": 3, "mass_scale": [0.9, 1.1]}, "fixed": {"gust_m_s": 0.5}}
    camp = build(spec)
    # THEN 48 runs with unique ids, every factor set, samples within their range, the fixed value everywhere
    assert len(camp.runs) == 48 and len({r.run_id for r in camp.runs}) == 48
    assert all(set(r.factors) == set(DEFAULTS) for r in camp.runs)
    assert all(0.9 <= r.factors["mass_scale"] <= 1.1 and r.factors["gust_m_s"] == 0.5 for r in camp.runs)
    assert camp.varied == ["controller", "mass_scale", "seed", "wind_n_m_s"]
    # AND the same spec gives the same ids (a resumed campaign finds its runs), another seed other ids
    assert [r.run_id for r in build(spec).runs] == [r.run_id for r in camp.runs]
    assert {r.run_id for r in build({**spec, "seeds": [3]}).runs}.isdisjoint(r.run_id for r in camp.runs)


@pytest.mark.parametrize("spec,needle", [
    ({"nme": "typo"}, "unknown keys ['nme']"),
    ({"mode": "gazebo"}, "mode"),
    ({"seeds": {"first": 0, "count": -5}}, "seeds.count"),
    ({"seeds": [1, 1]}, "twice"),
    ({"grid": {"wind_n_m_s": [0.0, math.nan]}}, "grid.wind_n_m_s: nan is not a finite number"),
    ({"random": {"n": 5, "mass_scale": [math.nan, 1.0]}}, "random.mass_scale"),
    ({"random": {"n": 5, "mass_scale": [1.2, 0.8]}}, "low 1.2 is above high 0.8"),
    ({"random": {"n": -1}}, "random.n"),
    ({"grid": {"wind_n_m_s": list(range(10))} | {f: [1.0, 1.1] for f in ("mass_scale", "inertia_scale")},
      "seeds": {"first": 0, "count": 100_000}}, "split the campaign"),
    ({"grid": {"controller": ["lqr"]}}, "no controller 'lqr'"),
    ({"grid": {"colour": ["red"]}}, "unknown factor 'colour'"),
    ({"fixed": {"wind_n_m_s": 1.0}, "grid": {"wind_n_m_s": [2.0]}}, "more than one of"),
    ({"fixed": {"fault": "motor:explode"}}, "fixed.fault"),
    ({"flight": {"hover_s": 0.0}}, "flight.hover_s"),
    ({"fixed": {"mass_scale": 5.0}}, "outside [0.5, 2]"),
])
def test_bad_specs_are_refused_naming_the_field(spec, needle):
    with pytest.raises(SpecError) as e:
        build(spec)
    assert needle in str(e.value)


def _trace(h: np.ndarray, modes: list[str], events, armed=None, crashed=None) -> Trace:
    n = len(h)
    t = np.arange(n) * 20_000
    pos = np.zeros((n, 3))
    pos[:, 2] = -h
    q = np.tile([1.0, 0.0, 0.0, 0.0], (n, 1))
    return Trace(t, pos, q, np.zeros(n, bool) if crashed is None else crashed,
                 np.ones(n, bool) if armed is None else armed, events, 0.0, t, np.array(modes))


def test_metrics_of_a_hover_against_truth():
    # GIVEN 2 s on the ground, a 1 s climb to 1 m, 5 s hovering 2 cm high, then a 2 s landing, disarmed at the end
    h = np.r_[np.zeros(100), np.linspace(0, 1.0, 50), np.full(250, 1.02), np.linspace(1.02, 0, 100)]
    modes = ["hold"] * 100 + ["takeoff"] * 50 + ["hold"] * 250 + ["land"] * 100
    armed = np.r_[np.zeros(100, bool), np.ones(399, bool), [False]]
    m = evaluate(_trace(h, modes, [(3_000_000, "mode takeoff -> hold (takeoff complete)")], armed), 1.0)
    # THEN the settling time is the climb into the 5 cm band, the hover error 2 cm, nothing failed
    assert m["settle_s"] == pytest.approx(0.96, abs=0.03)
    assert m["alt_rms_m"] == pytest.approx(0.02, abs=1e-9) and m["alt_max_err_m"] == pytest.approx(0.02, abs=1e-9)
    assert m["ok"] and m["status"] == "ok" and m["failsafes"] == 0 and m["hold_radius_m"] == 0.0


def test_a_crash_or_a_failsafe_is_a_failed_run_with_the_reason():
    h = np.r_[np.zeros(10), np.ones(40)]
    modes = ["takeoff"] * 10 + ["hold"] * 40
    crashed = np.r_[np.zeros(45, bool), np.ones(5, bool)]
    m = evaluate(_trace(h, modes, [(200_000, "takeoff complete")], crashed=crashed), 1.0)
    assert not m["ok"] and m["crashed"] and m["error"] == "crashed"
    m = evaluate(_trace(h, modes, [(200_000, "takeoff complete"), (500_000, "failsafe: battery low")]), 1.0)
    assert not m["ok"] and m["failsafes"] == 1 and "battery low" in m["error"]


def _square_trace(offset_m: float, skip_corner: bool = False) -> Trace:
    """A 20 m square flown at 5 m/s, 5 m up, ``offset_m`` to the left of each leg; landed and disarmed at the
    end. ``skip_corner``: the second corner cut 6 m short."""
    corners = [(0.0, 0.0), (20.0, 0.0), (20.0, 20.0), (0.0, 20.0), (0.0, 0.0)]
    if skip_corner:
        corners[2] = (14.0, 14.0)
    pts = []
    for (an, ae), (bn, be) in zip(corners, corners[1:]):
        length = math.dist((an, ae), (bn, be))
        un, ue = (bn - an) / length, (be - ae) / length
        for s in np.arange(0.0, length, 0.1):  # 0.02 s at 5 m/s
            pts.append((an + un * s - ue * offset_m, ae + ue * s + un * offset_m))
    n = len(pts) + 50
    pos = np.zeros((n, 3))
    pos[:len(pts), :2] = pts
    pos[:len(pts), 2] = -5.0
    pos[len(pts):, :2] = pts[-1]
    t = np.arange(n) * 20_000
    armed = np.r_[np.ones(n - 10, bool), np.zeros(10, bool)]
    q = np.tile([1.0, 0.0, 0.0, 0.0], (n, 1))
    return Trace(t, pos, q, np.zeros(n, bool), armed, [], 0.0, t, np.array(["mission"] * n))


def test_mission_metrics_against_the_plans_legs():
    from trirotor_sitl.campaign.metrics import evaluate_mission
    wps = [(0.0, 0.0, 2.0), (20.0, 0.0, 2.0), (20.0, 20.0, 2.0), (0.0, 20.0, 2.0), (0.0, 0.0, 2.0)]
    # GIVEN a square flown 0.3 m beside its legs; THEN the cross-track error is 0.3 m and every corner passed
    m = evaluate_mission(_square_trace(0.3), wps)
    assert m["ok"], m
    assert m["xt_rms_m"] == pytest.approx(0.3, abs=1e-6) and m["xt_max_m"] == pytest.approx(0.3, abs=1e-6)
    assert m["mission_s"] == pytest.approx(16.0 + 0.8, abs=0.05)  # 80 m at 5 m/s, then 40 samples landed
    # AND a corner cut 6 m short is a failed run that says so
    m = evaluate_mission(_square_trace(0.0, skip_corner=True), wps)
    assert not m["ok"] and "1 waypoint(s) not passed" in m["error"]


def test_a_mission_flight_spec(tmp_path):
    from pathlib import Path
    example = Path(__file__).resolve().parents[3] / "examples" / "plans" / "square_20m.plan"
    (tmp_path / "m.plan").write_text(example.read_text())
    # GIVEN a mission relative to the spec's folder; THEN it is found, hashed and given an estimated length
    camp = build({"name": "m", "seeds": [1, 2], "flight": {"mission": "m.plan"}}, tmp_path)
    fl = camp.runs[0].flight
    assert fl["mission"] == str(tmp_path / "m.plan") and len(fl["mission_sha1"]) == 12
    assert 40.0 < fl["duration_s"] < 200.0
    # AND a changed file is a different run (a resumed campaign flies it again)
    ids = {r.run_id for r in camp.runs}
    (tmp_path / "m.plan").write_text(example.read_text().replace('"hoverSpeed": 5', '"hoverSpeed": 4'))
    assert not ids & {r.run_id for r in build({"name": "m", "seeds": [1, 2], "flight": {"mission": "m.plan"}},
                                               tmp_path).runs}
    # AND an explicit duration_s wins; a missing file, hover keys with a mission, or duration_s without one are refused
    assert build({"flight": {"mission": "m.plan", "duration_s": 30}}, tmp_path).runs[0].flight["duration_s"] == 30.0
    for bad, needle in [({"mission": "none.plan"}, "flight.mission"), ({"mission": "m.plan", "hover_s": 5}, "hover_s"),
                        ({"duration_s": 30}, "only for a mission")]:
        with pytest.raises(SpecError, match=needle):
            build({"flight": bad}, tmp_path)
