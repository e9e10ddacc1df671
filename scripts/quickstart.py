#!/usr/bin/env python3
"""First run on a fresh machine: create the virtualenv, install the project and fly the SITL demo, saying at
every moment what is happening (the README's first command).

    python3 scripts/quickstart.py [demo options, e.g. --hover 5 --speed-factor 2]

It does what these commands do, in this order:

    python3 -m venv .venv && .venv/bin/pip install -U pip && .venv/bin/pip install -e . && .venv/bin/python -m ground.demo

but the virtualenv's creation, which prints nothing for about 5 s, shows a line every second. Standard library
only (nothing is installed yet when it runs). Exit code: the demo's, or the failing step's.
"""
from __future__ import annotations

import subprocess
import sys
import threading
import time
import venv
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
VENV = ROOT / ".venv"
TICK_S = 1.0  # [s] between "still working" lines


def _say(text: str) -> None:
    print(f"quickstart: {text}", flush=True)


def _create_venv() -> None:
    """venv.create with pip, on a thread, with a line every TICK_S while it works."""
    failed: list[BaseException] = []

    def work() -> None:
        try:
            venv.EnvBuilder(with_pip=True).create(VENV)
        except BaseException as e:  # noqa: BLE001 - reported below, in the main thread
            failed.append(e)

    t0 = time.monotonic()
    worker = threading.Thread(target=work, daemon=True)
    worker.start()
    _say(f"creating the virtualenv {VENV} (python -m venv; about 5 s)")
    while worker.is_alive():
        worker.join(TICK_S)
        if worker.is_alive():
            _say(f"... still creating the virtualenv ({time.monotonic() - t0:.0f} s)")
    if failed:
        raise SystemExit(f"quickstart: error: the virtualenv could not be created: {failed[0]} (on Debian: "
                         "apt install python3-venv)")
    _say(f"virtualenv created ({time.monotonic() - t0:.1f} s)")


def _run(what: str, cmd: list[str]) -> None:
    _say(what)
    rc = subprocess.call(cmd, cwd=ROOT)
    if rc != 0:
        print(f"quickstart: error: {what} failed (exit code {rc}); its output is above", file=sys.stderr)
        raise SystemExit(rc)


def main(argv: list[str]) -> int:
    py = VENV / "bin" / "python"
    if py.exists():
        _say(f"using the existing virtualenv {VENV}")
    else:
        _create_venv()
    _run("upgrading pip (newer pip shows the install's progress)", [str(py), "-m", "pip", "install", "-U", "pip"])
    _run("installing trirotor-sitl and its dependencies", [str(py), "-m", "pip", "install", "-e", str(ROOT)])
    _say("starting the demo: python -m ground.demo " + " ".join(argv))
    return subprocess.call([str(py), "-m", "ground.demo", *argv], cwd=ROOT)


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
