"""scripts/quickstart.py, the README's first command: the virtualenv's silent creation is shown while it runs, and
a failing step ends in one line with its exit code (GIVEN / WHEN / THEN)."""
from __future__ import annotations

import importlib.util
import time
from pathlib import Path

import pytest

SCRIPT = Path(__file__).resolve().parents[2] / "scripts" / "quickstart.py"


@pytest.fixture
def quickstart(tmp_path, monkeypatch):
    spec = importlib.util.spec_from_file_location("quickstart", SCRIPT)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    monkeypatch.setattr(mod, "VENV", tmp_path / ".venv")
    monkeypatch.setattr(mod, "TICK_S", 0.01)
    return mod


def test_a_slow_virtualenv_creation_prints_a_line_every_tick(quickstart, monkeypatch, capsys):
    # GIVEN a venv builder that takes 0.1 s (ten ticks of 0.01 s)
    class Slow:
        def __init__(self, **kw):
            assert kw == {"with_pip": True}

        def create(self, path):
            time.sleep(0.1)

    monkeypatch.setattr(quickstart.venv, "EnvBuilder", Slow)
    # WHEN the virtualenv is created
    quickstart._create_venv()
    lines = capsys.readouterr().out.splitlines()
    # THEN it said what it does first, kept saying so while it worked, and said when it was done
    assert "creating the virtualenv" in lines[0]
    assert sum("still creating" in line for line in lines) >= 3
    assert "virtualenv created" in lines[-1]


def test_a_failing_step_ends_in_one_line_with_its_exit_code(quickstart, capsys):
    # WHEN a step's command fails with exit code 3
    with pytest.raises(SystemExit) as e:
        quickstart._run("a step", ["python3", "-c", "raise SystemExit(3)"])
    # THEN the script exits with that code and one line naming the step
    assert e.value.code == 3
    assert "quickstart: error: a step failed (exit code 3)" in capsys.readouterr().err
