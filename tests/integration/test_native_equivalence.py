"""The compiled build (``trirotor-native build``, mypyc) flies exactly as the pure-Python source does.

GIVEN the per-step modules compiled (this checkout's build when it is current, else a build made here in a
temporary copy of the packages), WHEN the same seeded in-process flight (takeoff to 1 m in wind and gusts, hover,
land, disarm) runs once compiled and once with TRIROTOR_SITL_PURE=1, THEN the truth of every 4 ms step and every
event the vehicle said are identical: compiling changes the speed, never a number.
"""
from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from importlib.machinery import EXTENSION_SUFFIXES
from pathlib import Path

import pytest

from trirotor_native.build import MODULES, ROOT, missing_tools, status

pytestmark = pytest.mark.slow

FLIGHT = r"""
import hashlib, json
from autopilot.commander.script import FlightScript
from simulator.environment import Environment, Wind
from trirotor_sitl.inprocess import InProcessSitl
import autopilot.vehicle.vehicle, simulator.dynamics
from trirotor_native.guard import states
env = Environment(wind=Wind(steady_ned=(1.0, 0.5, 0.0), gust_sigma=(0.4, 0.4, 0.2)))
s = InProcessSitl(seed=11, env=env, script=FlightScript(takeoff_alt_m=1.0, land_after_s=6.0))
h, top_m = hashlib.sha256(), 0.0
for _ in range(4500):  # 18 s: takeoff, 6 s hover, landing, auto-disarm
    s.step()
    t = s.core.truth()
    h.update(repr(t).encode())
    top_m = max(top_m, -t.pos_ned[2])
print(json.dumps({"states": states(), "files": [autopilot.vehicle.vehicle.__file__, simulator.dynamics.__file__],
                  "truth": h.hexdigest(), "max_alt_m": top_m,
                  "events": [e.text for e in s.events], "armed": s.vehicle.snapshot().armed}))
"""


def _fly(tree: Path, pure: bool) -> dict:
    env = dict(os.environ, PYTHONPATH=str(tree))
    env.pop("TRIROTOR_SITL_PURE", None)
    if pure:
        env["TRIROTOR_SITL_PURE"] = "1"
    r = subprocess.run([sys.executable, "-c", FLIGHT], cwd=tree, env=env, capture_output=True, text=True,
                       timeout=300)
    assert r.returncode == 0, r.stderr[-2000:]
    return json.loads(r.stdout.strip().splitlines()[-1])


@pytest.fixture(scope="module")
def compiled_tree(tmp_path_factory) -> Path:
    """A tree whose autopilot and simulator are compiled and current: this checkout if so, else a copy."""
    if all("compiled and current" in status(p) for p in MODULES):
        return ROOT
    missing = missing_tools()
    if missing:  # the pure-Python path is then the only one this machine has: nothing to compare it with
        pytest.skip(f"no compiled build possible here: {missing}")
    tree = tmp_path_factory.mktemp("native")
    for name in ("autopilot", "simulator", "mavwire", "ulogio", "trirotor_native", "trirotor_sitl"):
        shutil.copytree(ROOT / name, tree / name, ignore=shutil.ignore_patterns("*.so", "_compiled.json",
                                                                              "__pycache__"))
    r = subprocess.run([sys.executable, "-m", "trirotor_native.build", "build", "--strict"], cwd=tree,
                       env=dict(os.environ, PYTHONPATH=str(tree)), capture_output=True, text=True, timeout=900)
    assert r.returncode == 0, f"the native build failed (needs '.[native]' and a C compiler):\n{r.stderr[-3000:]}"
    return tree


def test_compiled_and_pure_fly_the_same_flight(compiled_tree):
    native = _fly(compiled_tree, pure=False)
    pure = _fly(compiled_tree, pure=True)
    # the two runs really were what they claim
    assert native["states"] == {p: "compiled" for p in MODULES}
    assert pure["states"] == {p: "pure" for p in MODULES}
    assert all(f.endswith(EXTENSION_SUFFIXES[0]) for f in native["files"]), native["files"]
    assert all(f.endswith(".py") for f in pure["files"]), pure["files"]
    # and the flight is a flight: up to about 1 m, down, disarmed
    assert 0.85 < pure["max_alt_m"] < 1.2 and not pure["armed"]
    assert any("disarm" in t.lower() for t in pure["events"])
    # THEN identical, step for step
    assert native["truth"] == pure["truth"]
    assert native["events"] == pure["events"]
