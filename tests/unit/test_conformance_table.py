"""scripts/gen_conformance.py: the conformance table is rendered from pytest's results as they are, and the committed
table covers every ported PX4 case."""
from __future__ import annotations

import importlib
import importlib.util
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
spec = importlib.util.spec_from_file_location("gen_conformance", ROOT / "scripts" / "gen_conformance.py")
gen = importlib.util.module_from_spec(spec)
spec.loader.exec_module(gen)

JUNIT = """<?xml version="1.0" encoding="utf-8"?><testsuites><testsuite name="pytest">
<testcase classname="tests.sitl.test_px4_multicopter_goto" name="test_px4_multicopter_goto[Goto: a]">
  <properties><property name="figure" value="held within 0.40 m"/></properties></testcase>
<testcase classname="tests.sitl.test_px4_multicopter_goto" name="test_px4_multicopter_goto[Goto: b]">
  <failure message="timed out">...</failure></testcase>
<testcase classname="tests.sitl.test_mavsdk_python_examples" name="test_goto">
  <properties><property name="figure" value="reached"/></properties></testcase>
<testcase classname="tests.sitl.test_mavsdk_python_examples" name="test_failure_injection">
  <skipped type="pytest.xfail" message="reason: lands 20 m away"/></testcase>
<testcase classname="tests.unit.test_other" name="test_something"/>
</testsuite></testsuites>"""


def test_a_case_passes_only_when_every_run_passed_and_shows_the_last_figure(tmp_path):
    # GIVEN two runs: case a passed both times, case b passed once and failed once (an unrelated test too)
    first, second = tmp_path / "1.xml", tmp_path / "2.xml"
    first.write_text(JUNIT)
    second.write_text(JUNIT.replace('<failure message="timed out">...</failure>', "").replace("0.40", "0.45"))
    runs = gen.parse_junit(first) + gen.parse_junit(second)
    # WHEN the table is rendered
    doc, readme = gen.render(runs, "2026-12-23")
    # THEN only the ported cases and the examples count, b is FAIL 1/2, a pass 2/2 with the last run's figure, and
    # an expected failure is a failure that says why
    assert len(runs) == 8
    assert "| test_multicopter_goto.cpp | Goto: a | pass 2/2 | held within 0.45 m |" in doc
    assert "| test_multicopter_goto.cpp | Goto: b | FAIL 1/2 |" in doc
    assert "| MAVSDK-Python examples/ | goto.py | pass 2/2 | reached |" in doc
    assert "| MAVSDK-Python examples/ | failure_injection.py | FAIL 0/2 | known defect: lands 20 m away |" in doc
    assert "2 of 4 cases passed every time" in doc and readme.startswith(gen.BEGIN) and readme.endswith(gen.END)
    assert "| test_multicopter_goto.cpp | Goto: b | FAIL 1/2 |" in readme


def test_the_committed_table_lists_every_ported_case():
    # GIVEN the ported modules' cases (their parametrize ids are PX4's TEST_CASE names)
    doc = (ROOT / "docs" / "conformance.md").read_text()
    readme = (ROOT / "README.md").read_text()
    block = readme[readme.index(gen.BEGIN):readme.index(gen.END)]
    for module, px4_file in gen.PORTS.items():
        cases = importlib.import_module(f"tests.sitl.{module}").CASES
        # THEN each appears in docs/conformance.md and in README's block, under its PX4 file
        for case in cases:
            assert f"| {px4_file} | {case} |" in doc, (module, case)
            assert f"| {px4_file} | {case} |" in block, (module, case)
    # AND so does every vendored MAVSDK-Python example that has a test
    examples = importlib.import_module(f"tests.sitl.{gen.EXAMPLES_MODULE}")
    for name in dir(examples):
        if name.startswith("test_"):
            assert f"| MAVSDK-Python examples/ | {name.removeprefix('test_')}.py |" in doc, name
