"""A non-editable install of trirotor-sitl runs compiled: the wheel build compiles the per-step modules.

GIVEN the project's sdist (built from a copy of this checkout, so nothing is written into it) installed
with pip into a FRESH virtualenv (not ``-e``; ``--no-build-isolation``, so mypy and setuptools come from
this test's environment, whose site-packages the new venv sees through a ``.pth`` file: a folder named in a
``.pth`` is put on ``sys.path`` but its own ``.pth`` files, the editable install's finder among them, are
not run, so this checkout cannot shadow the install), WHEN ``trirotor-native status`` and a short
two-process flight run there from a folder outside the checkout, THEN every package is compiled and
current, and the flight's processes ran the compiled modules from the new venv's site-packages, and flew.

Needs a C compiler and Python's headers (skipped without them, as the compiled-equivalence test is), and, when
this environment's setuptools cannot build wheels by itself (setuptools < 77 without ``wheel``), the package
index for a newer setuptools in the new venv. The compile takes most of the time (about 3 minutes on 2 cores).
"""
from __future__ import annotations

import json
import os
import shutil
import site
import subprocess
import sys
from importlib.machinery import EXTENSION_SUFFIXES
from pathlib import Path
from typing import NamedTuple

import pytest

from trirotor_native.build import MODULES, PACKAGES, WHEEL_RECORD, missing_tools
from trirotor_sitl.logs import read_csv

# (one test, so that pytest -n never compiles it twice; the compile alone can outlast a suite's --timeout)
pytestmark = [pytest.mark.slow, pytest.mark.sitl, pytest.mark.timeout(1800)]

CHECKOUT = Path(__file__).resolve().parents[2]
# What a checkout holds besides the sources: never copied (a checkout's own compiled build above all).
NOT_SOURCES = shutil.ignore_patterns(".git", ".venv", "venv", "build", "dist", "*.egg-info", "__pycache__",
                                     "*.so", "_compiled.json", ".mypy_cache", ".pytest_cache", ".ruff_cache",
                                     "logs", "out")
PROBE_ENV = "TRIROTOR_WHEEL_TEST_PROBE"
# Installed in the new venv only: at exit, each Python process writes what it ran (the guard's decisions and
# the file of every loaded module of the four packages) into $TRIROTOR_WHEEL_TEST_PROBE, when that is set.
PROBE = f'''"""Test probe (tests/sitl/test_wheel_install.py): what this process ran, written at exit."""
import atexit, json, os, sys

def _report():
    guard = sys.modules.get("trirotor_native.guard")
    files = {{name: getattr(mod, "__file__", None) for name, mod in list(sys.modules.items())
             if name.split(".")[0] in {PACKAGES!r}}}
    with open(os.path.join(os.environ["{PROBE_ENV}"], f"{{os.getpid()}}.json"), "w") as f:
        json.dump({{"argv": sys.argv, "states": guard.states() if guard else {{}}, "files": files}}, f)

if os.environ.get("{PROBE_ENV}"):
    atexit.register(_report)
'''


class Venv(NamedTuple):
    """The fresh virtualenv with the package installed."""
    root: Path  # the virtualenv
    python: Path
    site: Path  # its site-packages, where the package is installed
    work: Path  # a folder outside the checkout to run commands in
    pip_log: str


def _env() -> dict[str, str]:
    """This environment without anything that would point Python at the checkout or force pure Python."""
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV", "TRIROTOR_SITL_PURE",
                                                            PROBE_ENV)}
    env["PYTHONNOUSERSITE"] = "1"
    return env


def _run(cmd: list, cwd: Path, timeout: float, **env: str) -> subprocess.CompletedProcess:
    return subprocess.run([str(c) for c in cmd], cwd=cwd, env={**_env(), **env}, capture_output=True,
                          text=True, timeout=timeout)


def _install_fresh(tmp: Path) -> Venv:
    """The project built as an sdist and installed from it, compiled, into a new virtualenv under ``tmp``."""
    work = tmp / "work"
    work.mkdir()
    # the sdist, from a copy (setuptools writes *.egg-info into the tree it builds from)
    shutil.copytree(CHECKOUT, tmp / "src", ignore=NOT_SOURCES)
    r = _run([sys.executable, "-c", "import sys; from setuptools import build_meta as b; "
              "print(b.build_sdist(sys.argv[1]))", tmp / "dist"], tmp / "src", 300)
    assert r.returncode == 0, r.stderr[-3000:]
    (sdist,) = (tmp / "dist").glob("*.tar.gz")
    # a fresh venv that borrows this one's installed packages, not its .pth files
    r = _run([sys.executable, "-m", "venv", "--without-pip", tmp / "venv"], work, 120)
    assert r.returncode == 0, r.stderr
    python = tmp / "venv" / "bin" / "python"
    purelib = Path(_run([python, "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"], work,
                        60).stdout.strip())
    parents = [d for d in site.getsitepackages() if Path(d).is_dir()]
    (purelib / "_parent_site.pth").write_text("".join(f"{d}\n" for d in parents))
    r = _run([python, "-c", "import importlib.util as u; print(u.find_spec('autopilot'))"], work, 60)
    assert r.stdout.strip() == "None", f"the checkout shows through the .pth file: {r.stdout}{r.stderr}"
    if _run([python, "-c", "import setuptools.command.bdist_wheel"], work, 60).returncode != 0 and \
            _run([python, "-c", "import wheel.bdist_wheel"], work, 60).returncode != 0:
        r = _run([python, "-m", "pip", "install", "-q", "--no-deps", "setuptools>=77"], work, 600)
        assert r.returncode == 0, f"no setuptools>=77 (to build wheels) here:\n{r.stderr[-2000:]}"
    # the install: pip builds the wheel from the sdist (build_ext compiles), -v shows the build's messages
    r = _run([python, "-m", "pip", "install", "-v", "--no-deps", "--no-build-isolation", "--no-cache-dir",
              sdist], work, 1800)
    (tmp / "pip-install.log").write_text(r.stdout + r.stderr)  # (the build's messages: per-package times)
    assert r.returncode == 0, (r.stdout + r.stderr)[-5000:]
    (purelib / "_trirotor_probe.py").write_text(PROBE)
    (purelib / "zz_trirotor_probe.pth").write_text("import _trirotor_probe\n")
    return Venv(tmp / "venv", python, purelib, work, r.stdout + r.stderr)


def test_a_non_editable_install_runs_compiled(tmp_path):
    why = missing_tools()
    if why:
        pytest.skip(f"no compiled build possible here: {why}")
    # GIVEN the package pip-installed from its sdist into a fresh virtualenv
    venv = _install_fresh(tmp_path)
    _the_install_reports_every_package_compiled_and_current(venv)
    _a_flight_from_the_install_runs_compiled(venv)


def _the_install_reports_every_package_compiled_and_current(venv: Venv) -> None:
    # the wheel build compiled each package, and said so
    assert "compiling autopilot" in venv.pip_log and "WITHOUT compiled modules" not in venv.pip_log
    record = json.loads((venv.site / "trirotor_native" / WHEEL_RECORD).read_text())
    assert sorted(record["compiled"]) == sorted(PACKAGES) and record["pure"] == {}
    # THEN trirotor-native status, the new venv's own console script, run from outside the checkout
    r = _run([venv.root / "bin" / "trirotor-native", "status"], venv.work, 120)
    assert r.returncode == 0, r.stderr
    said = r.stdout + r.stderr
    assert f"installed trirotor-sitl in {venv.site}" in said, said
    for pkg in PACKAGES:
        assert f"{pkg}: {len(MODULES[pkg])} modules compiled and current" in said, said
    # AND build there compiles nothing and exits 0: the install is compiled
    r = _run([venv.root / "bin" / "trirotor-native", "build"], venv.work, 120)
    assert r.returncode == 0 and "nothing is compiled here" in r.stderr, r.stderr
    # AND a module on the per-step path is the compiled one from the new venv, beside its source
    r = _run([venv.python, "-c", "import autopilot.vehicle.vehicle as v, simulator.dynamics as d; "
              "import json; from trirotor_native.guard import states; print(v.__file__); print(d.__file__); "
              "print(json.dumps(states()))"],
             venv.work, 120)
    assert r.returncode == 0, r.stderr
    vehicle, dynamics, states = r.stdout.strip().splitlines()
    for f in (vehicle, dynamics):
        assert f.startswith(str(venv.site)) and f.endswith(EXTENSION_SUFFIXES[0]), f
        assert Path(f).with_name(Path(f).name.split(".")[0] + ".py").is_file()
    states = json.loads(states)
    assert {"autopilot", "simulator"} <= set(states) and set(states.values()) == {"compiled"}, states


def _a_flight_from_the_install_runs_compiled(venv: Venv) -> None:
    # WHEN the new venv's trirotor-sitl flies takeoff to 1 m, hover, land, from outside the checkout
    probe = venv.work / "probe"
    probe.mkdir()
    logs = venv.work / "logs"
    r = _run([venv.root / "bin" / "trirotor-sitl", "--speed-factor", "0", "--seed", "7",
              "--auto-takeoff", "1", "--auto-land-after", "2", "--duration", "8", "--auto-ports",
              "--logs-root", logs, "--log-dir", logs / "run", "--quiet"],
             venv.work, 300, **{PROBE_ENV: str(probe)})
    assert r.returncode == 0, r.stdout + r.stderr
    # THEN it flew: up to about 1 m
    truth, _ = read_csv(logs / "run" / "truth.csv")
    assert 0.8 < -truth["pos_d"].min() < 1.3
    # AND its autopilot and simulator processes ran every compiled module they loaded from the new venv's .so
    runs = [json.loads(p.read_text()) for p in probe.glob("*.json")]
    kinds = {Path(run["argv"][0]).parent.name if run["argv"][0].endswith("__main__.py") else "launcher": run
             for run in runs}  # (python -m autopilot: argv[0] is .../autopilot/__main__.py)
    assert {"autopilot", "simulator"} <= set(kinds), [run["argv"] for run in runs]
    compiled = {f"{pkg}.{m}" for pkg in PACKAGES for m in MODULES[pkg]}
    for kind in ("autopilot", "simulator"):
        run = kinds[kind]
        assert run["states"] and set(run["states"].values()) == {"compiled"}, (kind, run["states"])
        loaded = {name: f for name, f in run["files"].items() if name in compiled}
        assert len(loaded) >= 10, (kind, sorted(loaded))
        wrong = {name: f for name, f in loaded.items()
                 if not (f.startswith(str(venv.site)) and f.endswith(EXTENSION_SUFFIXES[0]))}
        assert not wrong, (kind, wrong)
