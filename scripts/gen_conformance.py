"""Run the conformance suite (PX4's test/mavsdk_tests cases ported to tests/sitl/test_px4_*.py) and write its table:
docs/conformance.md in full, and the summary between the conformance markers of README.md.

    python scripts/gen_conformance.py              # run every ported case once (about 10 minutes), write both
    python scripts/gen_conformance.py --repeat 3   # each case from 3 fresh starts: "3/3" in the table
    python scripts/gen_conformance.py --workers 2  # two cases at a time (the SITLs have their own ports)
    python scripts/gen_conformance.py --from-junit out/conformance-*.xml   # render earlier runs, run nothing

A case passes only when every run of it passed; its figure is the one its test recorded (``record_property``) in the
last run. The cases not ported yet, and those a trirotor cannot fly, are listed from ``NOT_PORTED`` with the reason.
"""
from __future__ import annotations

import argparse
import datetime
import logging
import re
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import NamedTuple

ROOT = Path(__file__).resolve().parent.parent
LOG = logging.getLogger("gen_conformance")

EXAMPLES_MODULE = "test_mavsdk_python_examples"  # MAVSDK-Python's examples, run as written

# our test module → PX4's source file of the cases it ports
PORTS = {
    "test_px4_multicopter_basics": "test_multicopter_basics.cpp",
    "test_px4_multicopter_mission": "test_multicopter_mission.py",
    "test_px4_multicopter_mission_do_jump": "test_multicopter_mission_do_jump.cpp",
    "test_px4_multicopter_missed_waypoint": "test_multicopter_missed_waypoint.cpp",
    "test_px4_multicopter_goto": "test_multicopter_goto.cpp",
    "test_px4_multicopter_offboard": "test_multicopter_offboard.cpp",
    "test_px4_multicopter_manual": "test_multicopter_manual.cpp, .py",
    "test_px4_multicopter_failure_injection": "test_multicopter_failure_injection.py",
    "test_px4_multicopter_failsafe": "test_multicopter_failsafe.cpp",
    "test_px4_multicopter_follow_me": "test_multicopter_follow_me.py",
    "test_px4_multicopter_rtl": "test_multicopter_rtl.py",
    "test_px4_fence_upload": "test_fence_upload.py",
    "test_px4_fence_levels": "test_fence_levels.py (param3 version)",
    "test_px4_multicopter_contingency_geofence": "test_multicopter_contingency_geofence.py",
    "test_px4_multicopter_emergency_geofence": "test_multicopter_emergency_geofence.py",
    "test_px4_multicopter_rtl_with_geofence": "test_multicopter_rtl_with_geofence.cpp",
    "test_px4_mavlink_param_validation": "test_mavlink_param_validation.py",
    "test_px4_mission_raw_items": "test_mission_raw_items.py",
    "test_px4_param_ftp": "test_param_ftp.cpp",
}

# PX4 cases not (yet) run here: (PX4 file, case, why)
NOT_PORTED: list[tuple[str, str, str]] = [
    ("test_multicopter_failure_injection.py", "test_hold_altitude_through_imu_failure[gyro|accel]",
     ("not ported: PX4's IMU bias, noise and drift failures (WRONG, GARBAGE, DRIFT 8) at its SYS_FAIL_{G,A}_* "
      "magnitudes, whose names and defaults are in no source at hand; the case also needs FailureType.DRIFT, "
      "which MAVSDK-Python 4.1 does not have. Here an IMU GARBAGE is NaN fields")),
    ("test_multicopter_failure_injection.py", "motor failure cases", ("a trirotor has no spare rotor: "
     "losing one of three leaves it uncontrollable (PX4 runs these on its SIH hexarotor)")),
    ("test_multicopter_control_allocation.cpp", "(all five)", "a hexarotor's motor failures: as above"),
    ("test_multicopter_ekf_failover.cpp, test_ekf2_selector.cpp", "(all)",
     "need redundant IMUs and estimator instances"),
    ("test_multicopter_gnss_failover.cpp", "(all)", "need a second GNSS receiver"),
    ("test_fence_levels.py (fence-level item versions)", "test_fence_levels_upload_and_download",
     ("these versions mark an area with a MAV_CMD_NAV_FENCE_LEVEL item, which is in neither pymavlink 2.4.50's "
      "dialects nor the MAVLink definitions at hand: its command number is not known here. The param3 version "
      "of the same file is ported and passes")),
    ("test_mission_raw_items.py", "test_mission_set_actuator_scaling", ("routes DO_SET_ACTUATOR to a spare PWM "
     "output: a trirotor's four outputs (three ESCs, the tail servo) are all in use")),
    ("test_command_int.py", "test_command_int_set_actuator_single_unset_param", ("routes actuator sets to spare PWM "
     "outputs: a trirotor's four outputs (three ESCs, the tail servo) are all in use")),
    ("test_mavlink_battery_status.py", "test_mavlink_batteries_keep_ids_and_instances", ("forwards external "
     "BATTERY_STATUS components through PX4's payload link: not built (one battery, the autopilot's)")),
    (("test_multicopter_home.cpp, test_multicopter_takeoff_local.py, test_multicopter_optical_flow.cpp, "
     "test_multicopter_terrain.cpp, test_vision_target.cpp, test_sih_*.py"), "(all)",
     "need PX4's SIH model options (no GNSS at start, optical flow, terrain, a landing target, a moving platform)"),
]

BEGIN, END = "<!-- conformance:begin (scripts/gen_conformance.py) -->", "<!-- conformance:end -->"


class Run(NamedTuple):
    module: str  # our test module
    case: str  # PX4's TEST_CASE name (the parametrize id)
    passed: bool
    figure: str


def parse_junit(path: Path) -> list[Run]:
    """The ported cases' and the examples' results in one pytest JUnit XML file (an expected failure, a skip or
    an error is a failure)."""
    runs = []
    for tc in ET.parse(path).getroot().iter("testcase"):
        module = tc.get("classname", "").rsplit(".", 1)[-1]
        name = tc.get("name", "")
        if module == EXAMPLES_MODULE:  # test_goto → goto.py
            case = name.removeprefix("test_") + ".py"
        else:
            m = re.match(r"[^\[]+\[(.*)\]$", name)  # test_px4_…[PX4's case name]
            if module not in PORTS or m is None:
                continue
            case = m.group(1)
        failed = any(c.tag in ("failure", "error", "skipped") for c in tc)
        figure = next((p.get("value", "") for p in tc.iter("property") if p.get("name") == "figure"), "")
        xfail = next((c.get("message", "") for c in tc if c.tag == "skipped" and "xfail" in c.get("type", "")), "")
        if xfail:
            figure = "known defect: " + xfail.removeprefix("reason: ")
        runs.append(Run(module, case, not failed, figure))
    return runs


class Row(NamedTuple):
    px4_file: str
    case: str
    passes: int
    runs: int
    figure: str  # the last run's

    @property
    def verdict(self) -> str:
        return f"{'pass' if self.passes == self.runs else 'FAIL'} {self.passes}/{self.runs}"


def rows_of(runs: list[Run]) -> list[Row]:
    """One row per case, in PORTS order, then by case name (stable whichever order the runs came in)."""
    by_case: dict[tuple[str, str], list[Run]] = {}
    for r in runs:
        by_case.setdefault((r.module, r.case), []).append(r)
    return [Row(PORTS.get(mod, "MAVSDK-Python examples/"), case, sum(r.passed for r in rs), len(rs),
                rs[-1].figure or "–")
            for module in (*PORTS, EXAMPLES_MODULE) for (mod, case), rs in sorted(by_case.items()) if mod == module]


def render(runs: list[Run], when: str) -> tuple[str, str]:
    """(docs/conformance.md, README block)."""
    rows = rows_of(runs)
    n_pass = sum(r.passes == r.runs for r in rows)
    doc = ["# Conformance: PX4's own acceptance cases against trirotor-sitl", "",
           "PX4's `test/mavsdk_tests` multicopter cases, ported to Python with PX4's steps, criteria and limits",
           "(`tests/sitl/test_px4_*.py`, PX4's tester in `tests/sitl/px4_tester.py`: its timeouts run on the",
           "vehicle's clock, as PX4's do, so the cases fly at a speed factor), each",
           "also judged on the simulator's truth. They run in CI with the rest of the suite. This page is written by",
           "`python scripts/gen_conformance.py` (`--repeat N`: N fresh starts per case).", "",
           "MAVSDK-Python's own examples (`tests/ecosystem/mavsdk_python_examples/`, vendored unmodified) run as",
           "written with the classic `mavsdk<4` they are written for, at real time, judged on truth",
           "(`tests/sitl/test_mavsdk_python_examples.py`); they are the rows under `MAVSDK-Python examples/`.", "",
           f"Run {when}: {n_pass} of {len(rows)} cases passed every time.", "",
           "| PX4 file | case | passed | figure (last run) |", "|---|---|---|---|",
           *[f"| {r.px4_file} | {r.case} | {r.verdict} | {r.figure} |" for r in rows], "",
           "## Not ported, or not applicable to a trirotor", "", "| PX4 file | case | why |", "|---|---|---|",
           *[f"| {f} | {c} | {why} |" for f, c, why in NOT_PORTED], ""]
    readme = [BEGIN, (f"{n_pass} of {len(rows)} cases pass ({when}): PX4's own multicopter acceptance cases and "
                      "MAVSDK-Python's examples; the figures, and what is not ported yet, in "
                      "[docs/conformance.md](docs/conformance.md):"), "",
              "| PX4 file | case | passed |", "|---|---|---|",
              *[f"| {r.px4_file} | {r.case} | {r.verdict} |" for r in rows], "", END]
    return "\n".join(doc), "\n".join(readme)


def write_readme(block: str, path: Path = ROOT / "README.md") -> None:
    text = path.read_text()
    if BEGIN not in text or END not in text:
        raise SystemExit(f"{path}: the conformance markers are missing (add {BEGIN!r} … {END!r})")
    a, b = text.index(BEGIN), text.index(END) + len(END)
    path.write_text(text[:a] + block + text[b:])


def run_suite(repeat: int, out: Path, workers: int = 1) -> list[Path]:
    """Run the ported cases ``repeat`` times with pytest (``workers`` > 1: that many at a time, pytest-xdist);
    the JUnit files."""
    files = []
    tests = [str(ROOT / "tests" / "sitl" / f"{m}.py") for m in (*PORTS, EXAMPLES_MODULE)]
    for i in range(repeat):
        xml = out / f"conformance-{i + 1}.xml"
        LOG.info("run %d of %d: %d test files -> %s", i + 1, repeat, len(tests), xml)
        par = ["-n", str(workers), "--dist", "worksteal"] if workers > 1 else []
        subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", *par, f"--junitxml={xml}",
                        *tests], cwd=ROOT, check=False)
        files.append(xml)
    return files


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--repeat", type=int, default=1, help="Fresh starts of each case (default 1).")
    ap.add_argument("--from-junit", nargs="+", type=Path, help="Render these JUnit XML files; run nothing.")
    ap.add_argument("--workers", type=int, default=1, help="Cases run at a time (pytest-xdist; default 1).")
    ap.add_argument("--out", type=Path, default=ROOT / "out", help="Where the JUnit files go (default out/).")
    a = ap.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    if a.repeat < 1:
        ap.error("--repeat must be at least 1")
    a.out.mkdir(parents=True, exist_ok=True)
    files = a.from_junit or run_suite(a.repeat, a.out, a.workers)
    runs = [r for f in files for r in parse_junit(f)]
    if not runs:
        LOG.error("no ported case in %s", ", ".join(map(str, files)))
        return 1
    most = max(r.runs for r in rows_of(runs))
    when = datetime.date.today().isoformat() + (f", up to {most} fresh starts per case" if most > 1 else "")
    doc, block = render(runs, when)
    (ROOT / "docs" / "conformance.md").write_text(doc)
    write_readme(block)
    LOG.info("wrote docs/conformance.md and README.md's conformance block (%d runs)", len(runs))
    return 0 if all(r.passed for r in runs) else 1


if __name__ == "__main__":
    sys.exit(main())
