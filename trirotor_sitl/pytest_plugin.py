"""A pytest plugin for SITL integration tests (registered as the ``pytest11`` entry point ``trirotor_sitl``, so
``pip install trirotor-sitl`` is enough; docs/testing.md).

Fixtures:

* ``trirotor_sitl``: a factory, ``trirotor_sitl(*launcher_args, speed=, seed=, airframe=, count=)`` starts a
  SITL (``count`` vehicles) through ``trirotor-sitl --auto-ports`` in the test's temporary folder and returns a
  :class:`SitlRun` once every vehicle's links are open; everything it started is stopped after the test.
* ``trirotor_sitl_module``: the same factory for a whole module (one SITL shared by its tests).

A :class:`SitlRun` has the connection URLs (``api_url`` for MAVSDK, ``gcs_url`` for a ground station), the log
folders, and a time base in simulated seconds read from the simulator's clock file: ``sim_time_s()``,
``wait_sim(s)``, ``wait_until(pred, sim_timeout_s)`` and their ``async`` forms, so a test written at 1× passes
unchanged at 20×. Command-line options ``--sitl-speed``, ``--sitl-seed``, ``--sitl-airframe`` override every
factory call's values. Free ports are chosen per SITL, so the fixture works under pytest-xdist (``-n auto``).

When a test that used the fixture fails, its report gets a section with the log folders, the end of the
launcher's output and a flight report (``trirotor-report``) of each vehicle's newest flight log. At the end of the
session no process started by it may be left: a leftover autopilot, simulator or launcher is killed and fails
the session.
"""
from __future__ import annotations

import asyncio
import os
import signal
import subprocess
import sys
import time
import uuid
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import pytest

from trirotor_sitl.launcher import wait_for_ports

SESSION_ENV = "TRIROTOR_SITL_SESSION"  # inherited by every process the session starts: the leftover check's tag
START_TIMEOUT_S = 30.0  # [s] wall time for the launcher to report every vehicle ready
STALL_S = 15.0  # [s] wall time the simulated clock may stand still before a wait gives up
LEFTOVER_GRACE_S = 5.0


@dataclass(frozen=True)
class VehicleLinks:
    """One vehicle of a run: its ids, ports and folders (the launcher's ports.json)."""

    instance: int
    sysid: int
    hil_port: int
    api_url: str
    gcs_url: str
    log_dir: Path  # the run folder: truth.csv/.ulg, flight.csv, mav.tlog, sim_clock
    data_dir: Path  # parameters and ULog flight logs (log/YYYY-MM-DD/*.ulg)

    @property
    def api_port(self) -> int:
        return int(self.api_url.rsplit(":", 1)[1])

    @property
    def gcs_port(self) -> int:
        return int(self.gcs_url.rsplit(":", 1)[1])


class SitlRun:
    """A started SITL: the launcher's process, its vehicles, and simulated time."""

    def __init__(self, proc: subprocess.Popen, root: Path, vehicles: list[VehicleLinks], speed: float) -> None:
        self.proc, self.root, self.vehicles, self.speed = proc, root, vehicles, speed
        self.output = root / "launcher.log"
        self.started = time.monotonic()

    # the first vehicle's links, for the common one-vehicle test
    @property
    def log_dir(self) -> Path:
        return self.vehicles[0].log_dir

    @property
    def api_url(self) -> str:
        return self.vehicles[0].api_url

    @property
    def gcs_url(self) -> str:
        return self.vehicles[0].gcs_url

    @property
    def api_port(self) -> int:
        return self.vehicles[0].api_port

    @property
    def gcs_port(self) -> int:
        return self.vehicles[0].gcs_port

    @property
    def hil_port(self) -> int:
        return self.vehicles[0].hil_port

    def sim_time_s(self, vehicle: int = 0) -> float:
        """The simulator's clock [s] (0 before its first step)."""
        try:
            raw = (self.vehicles[vehicle].log_dir / "sim_clock").read_bytes()
        except OSError:
            return 0.0
        return int.from_bytes(raw[:8], sys.byteorder, signed=True) * 1e-6 if len(raw) >= 8 else 0.0

    def _deadline(self, sim_timeout_s: float, vehicle: int) -> Callable[[], bool]:
        """A check that says whether ``sim_timeout_s`` simulated seconds have passed since now; it raises if the
        simulated clock stands still for STALL_S of wall time (the SITL stopped)."""
        t_end = self.sim_time_s(vehicle) + sim_timeout_s
        last = [-1.0, time.monotonic()]  # the clock's last value, and the wall time it changed

        def expired() -> bool:
            now = self.sim_time_s(vehicle)
            if now >= t_end:
                return True
            if now != last[0]:
                last[0], last[1] = now, time.monotonic()
            elif time.monotonic() - last[1] > STALL_S:
                raise RuntimeError(f"the simulated clock stood at {now:.3f} s for {STALL_S:g} s of wall time "
                                   f"(launcher exit code {self.proc.poll()}; output in {self.output})")
            return False
        return expired

    def wait_until(self, pred: Callable[[], bool], sim_timeout_s: float, vehicle: int = 0,
                   poll_s: float = 0.01) -> bool:
        """Poll ``pred`` until true (True) or ``sim_timeout_s`` simulated seconds pass (False); raises if the
        simulated clock stands still for STALL_S of wall time (the SITL stopped)."""
        expired = self._deadline(sim_timeout_s, vehicle)
        while not pred():
            if expired():
                return False
            time.sleep(poll_s)
        return True

    def wait_sim(self, seconds: float, vehicle: int = 0) -> None:
        """Sleep ``seconds`` of simulated time."""
        self.wait_until(lambda: False, seconds, vehicle)

    async def async_wait_until(self, pred: Callable[[], bool], sim_timeout_s: float, vehicle: int = 0,
                               poll_s: float = 0.01) -> bool:
        """``wait_until`` for asyncio tests (MAVSDK): the event loop runs while it waits."""
        expired = self._deadline(sim_timeout_s, vehicle)
        while not pred():
            if expired():
                return False
            await asyncio.sleep(poll_s)
        return True

    async def async_wait_sim(self, seconds: float, vehicle: int = 0) -> None:
        await self.async_wait_until(lambda: False, seconds, vehicle)

    def stop(self) -> int:
        """SIGTERM to the launcher (it stops its children); its exit code."""
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
        try:
            return self.proc.wait(timeout=20)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            return self.proc.wait()

    def output_tail(self, lines: int = 30) -> str:
        try:
            return "\n".join(self.output.read_text(errors="replace").splitlines()[-lines:])
        except OSError:
            return "(no launcher output)"


def launch(root: Path, *extra: str, speed: float = 1.0, seed: int = 0, airframe: str = "table1",
           count: int = 1, quiet: bool = False) -> SitlRun:
    """Start ``trirotor-sitl --auto-ports`` with its run folder(s) under ``root`` and wait until every vehicle's
    links are open; RuntimeError (with the launcher's output) if it does not start."""
    root.mkdir(parents=True, exist_ok=True)
    ports = root / "ports.json"
    ports.unlink(missing_ok=True)
    cmd = [sys.executable, "-m", "trirotor_sitl.launcher", "--auto-ports", "--ports-file", str(ports),
           "--log-dir", str(root / "log"), "--speed-factor", str(speed), "--seed", str(seed), "--airframe", airframe,
           "--count", str(count), *(["--quiet"] if quiet else []), *extra]
    out = open(root / "launcher.log", "ab")  # noqa: SIM115 - the child holds it
    try:
        proc = subprocess.Popen(cmd, stdout=out, stderr=subprocess.STDOUT)
    finally:
        out.close()
    vehicles = wait_for_ports(proc, ports, START_TIMEOUT_S)
    if vehicles is None:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        tail = (root / "launcher.log").read_text(errors="replace")[-3000:]
        raise RuntimeError(f"trirotor-sitl did not start (exit code {proc.returncode}):\n{tail}")
    vs = [VehicleLinks(v["instance"], v["sysid"], v["hil_port"], v["api_url"], v["gcs_url"], Path(v["run_dir"]),
                       Path(v["data_dir"])) for v in vehicles]
    return SitlRun(proc, root, vs, speed)


# ---------------------------------------------------------------------------------------------- pytest hooks
def pytest_addoption(parser: pytest.Parser) -> None:
    g = parser.getgroup("trirotor-sitl", "trirotor-sitl SITL fixtures")
    g.addoption("--sitl-speed", type=float, default=None, help="speed factor of every SITL (0: as fast as possible)")
    g.addoption("--sitl-seed", type=int, default=None, help="noise seed of every SITL")
    g.addoption("--sitl-airframe", default=None, help="airframe of every SITL")


def pytest_report_header(config: pytest.Config) -> str:
    """One header line: what the SITL processes of this session run (compiled or pure Python, and why)."""
    from trirotor_native.build import summary
    return f"trirotor-sitl: {summary()}"


def pytest_configure(config: pytest.Config) -> None:
    os.environ[SESSION_ENV] = uuid.uuid4().hex  # this process's tag (an xdist worker has its own)
    config.addinivalue_line("markers", "sitl: starts real processes and talks MAVLink over UDP on 127.0.0.1")
    config._trirotor_runs = {}  # nodeid -> [SitlRun]


class _Factory:
    def __init__(self, config: pytest.Config, folder: Callable[[], Path], owner: str) -> None:
        self.config, self.folder, self.owner, self.runs = config, folder, owner, []

    def __call__(self, *extra: str, speed: float = 1.0, seed: int = 0, airframe: str = "table1",
                 count: int = 1) -> SitlRun:
        o = self.config.option
        speed = o.sitl_speed if o.sitl_speed is not None else speed
        seed = o.sitl_seed if o.sitl_seed is not None else seed
        airframe = o.sitl_airframe or airframe
        run = launch(self.folder() / f"run{len(self.runs)}", *extra, speed=speed, seed=seed, airframe=airframe,
                     count=count)
        self.runs.append(run)
        self.config._trirotor_runs.setdefault(self.owner, []).append(run)
        return run

    def stop_all(self) -> None:
        for r in self.runs:
            r.stop()


@pytest.fixture
def trirotor_sitl(request: pytest.FixtureRequest, tmp_path: Path):
    """Start SITLs for one test: ``trirotor_sitl(*launcher_args, speed=1.0, seed=0, airframe='table1',
    count=1) -> SitlRun``; all stopped after the test."""
    f = _Factory(request.config, lambda: tmp_path, request.node.nodeid)
    yield f
    f.stop_all()


@pytest.fixture(scope="module")
def trirotor_sitl_module(request: pytest.FixtureRequest, tmp_path_factory: pytest.TempPathFactory):
    """``trirotor_sitl`` for a whole module (a SITL shared by its tests)."""
    folder = tmp_path_factory.mktemp("sitl")
    f = _Factory(request.config, lambda: folder, request.node.nodeid)
    yield f
    f.stop_all()


def _report_section(runs: list[SitlRun]) -> str:
    parts = []
    for r in runs:
        parts.append(f"launcher exit code {r.proc.poll()}; output {r.output}; last lines:\n{r.output_tail()}")
        for v in r.vehicles:
            parts.append(f"vehicle {v.instance} (sysid {v.sysid}): run folder {v.log_dir}, data folder {v.data_dir}")
            flights = sorted(v.data_dir.glob("log/*/*.ulg"), key=lambda p: p.stat().st_mtime)
            if flights:
                try:
                    from trirotor_sitl import report
                    out = r.root / f"report-i{v.instance}"
                    if report.main([str(flights[-1]), "--out", str(out)]) == 0:
                        parts.append(f"  flight report: {out / 'report.html'}")
                except Exception as e:  # noqa: BLE001 - a report must never hide the test's own failure
                    parts.append(f"  no flight report: {type(e).__name__}: {e}")
    return "\n".join(parts)


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item: pytest.Item, call):
    outcome = yield
    rep = outcome.get_result()
    if rep.when == "call" and rep.failed:
        runs = item.config._trirotor_runs.get(item.nodeid) or []
        if runs:
            rep.sections.append(("trirotor-sitl logs", _report_section(runs)))
    if rep.when == "teardown":
        item.config._trirotor_runs.pop(item.nodeid, None)


def _tagged_processes(tag: str) -> list[tuple[int, str]]:
    """(pid, command line) of the autopilots, simulators and launchers carrying this session's tag."""
    me, found = os.getpid(), []
    for d in Path("/proc").iterdir():
        if not d.name.isdigit() or int(d.name) == me:
            continue
        try:
            env = (d / "environ").read_bytes()
            cmd = (d / "cmdline").read_bytes().replace(b"\0", b" ").decode(errors="replace")
        except OSError:
            continue
        if f"{SESSION_ENV}={tag}".encode() in env.split(b"\0") and \
                any(k in cmd for k in ("-m autopilot", "-m simulator", "trirotor_sitl.launcher", "trirotor-sitl")):
            found.append((int(d.name), cmd.strip()))
    return found


def pytest_sessionfinish(session: pytest.Session, exitstatus: int) -> None:
    tag = os.environ.get(SESSION_ENV)
    if not tag or not Path("/proc/self/environ").exists():
        return
    deadline = time.monotonic() + LEFTOVER_GRACE_S
    left = _tagged_processes(tag)
    while left and time.monotonic() < deadline:  # a SITL still stopping gets a moment
        time.sleep(0.2)
        left = _tagged_processes(tag)
    if not left:
        return
    for pid, _ in left:
        try:
            os.kill(pid, signal.SIGKILL)
        except OSError:
            pass
    tr = session.config.pluginmanager.get_plugin("terminalreporter")
    text = "trirotor-sitl: processes left running by the tests (killed now):\n" + "\n".join(
        f"  pid {pid}: {cmd[:160]}" for pid, cmd in left)
    if tr is not None:
        tr.write_line(text, red=True)
    else:
        print(text, file=sys.stderr)
    session.exitstatus = pytest.ExitCode.TESTS_FAILED
