"""trirotor-sitl's command line: every bad value is refused by name before anything exists, and a start that
fails leaves nothing behind (no run folder, no moved ``latest``)."""
from __future__ import annotations

import socket

import pytest

from trirotor_sitl import launcher

BAD = [
    (["--wind", "5"], "--wind"),
    (["--airframe", "tabel1"], "table1"),  # the choices are listed
    (["--param", "FOO=1"], "FOO"),
    (["--param", "MPC_XY_CRUISE=1e9"], "MPC_XY_CRUISE"),
    (["--fault", "bogus"], "--fault"),
    (["--hil-loss", "1"], "--hil-loss"),
    (["--speed-factor", "-1"], "--speed-factor"),
    (["--battery-soc", "nan"], "--battery-soc"),
    (["--auto-mission"], "--mission"),
    (["--mission", "/etc/hostname"], "--mission"),
    (["--mission", "no-such.plan"], "--mission"),
    (["--auto-land-after", "5"], "--auto-takeoff"),
]


@pytest.mark.parametrize("argv,named", BAD, ids=[" ".join(a) for a, _ in BAD])
def test_a_bad_option_exits_2_with_one_line_naming_it_and_creates_nothing(argv, named, tmp_path, monkeypatch,
                                                                          capsys):
    # GIVEN an empty working folder
    monkeypatch.chdir(tmp_path)
    # WHEN the launcher is started with one bad value
    with pytest.raises(SystemExit) as e:
        launcher.main(argv)
    # THEN it exits 2 with one line that names the option (or its choices), and nothing was created
    err = capsys.readouterr().err
    assert e.value.code == 2
    assert len(err.strip().splitlines()) == 1, err
    assert named in err and "trirotor-sitl: error:" in err
    assert list(tmp_path.iterdir()) == []


def test_a_start_that_fails_leaves_no_run_folder_and_does_not_move_latest(tmp_path, monkeypatch, capsys):
    # GIVEN a logs root with an earlier flight linked as latest, and the HIL port held by someone else
    monkeypatch.chdir(tmp_path)
    earlier = tmp_path / "logs" / "2026-12-23" / "10_00_00_i0"
    earlier.mkdir(parents=True)
    (tmp_path / "logs" / "latest").symlink_to(earlier.relative_to(tmp_path / "logs"))
    before = sorted(str(p.relative_to(tmp_path)) for p in tmp_path.rglob("*"))
    holder = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    holder.bind(("127.0.0.1", 0))
    port = holder.getsockname()[1]
    try:
        # WHEN the launcher starts on that port
        rc = launcher.main(["--port", str(port), "--quiet"])
    finally:
        holder.close()
    # THEN it refuses with the reason, and the tree is as it was (latest still the earlier flight)
    assert rc == 2
    assert f"HIL port {port}" in capsys.readouterr().err
    # (the data folder's lock file may stay: unlinking a lock another launcher may be taking is a race)
    after = sorted(str(p.relative_to(tmp_path)) for p in tmp_path.rglob("*") if p.name != ".trirotor-sitl.lock")
    assert after == before
    assert (tmp_path / "logs" / "latest").resolve() == earlier.resolve()


def _parsers():
    from autopilot.app.cli import build_parser as autopilot_parser
    from simulator.app.cli import build_parser as simulator_parser
    from trirotor_sitl.report import build_parser as report_parser
    return {"trirotor-sitl": launcher.build_parser(), "trirotor-autopilot": autopilot_parser(),
            "trirotor-sim": simulator_parser(), "trirotor-report": report_parser()}


@pytest.mark.parametrize("name", ["trirotor-sitl", "trirotor-autopilot", "trirotor-sim", "trirotor-report"])
def test_help_has_whole_sentences_and_a_default_for_every_option(name):
    # GIVEN a command's parser
    parser = _parsers()[name]
    # WHEN its help is formatted THEN no reST markup shows, the description is a sentence
    assert "``" not in parser.format_help()
    assert parser.description and parser.description[0].isupper() and parser.description.endswith(".")
    # AND every option has a sentence of help, and every option that takes a value says its default
    for action in parser._actions:
        if action.dest == "help":
            continue
        assert action.help and action.help[0].isupper(), (name, action.option_strings)
        assert action.help.rstrip().endswith((".", ")")), (name, action.option_strings)
        if action.option_strings and action.nargs != 0 and action.dest not in ("mission", "offboard_script",
                                                                                   "fault", "param"):
            assert "(default:" in action.help, (name, action.option_strings)


def test_a_fresh_data_folder_with_sensor_errors_starts_each_uncalibrated_sensor_at_id_zero(tmp_path):
    from trirotor_sitl.launcher import uncalibrated_ids
    # GIVEN no parameter file (a fresh board) / THEN all three sensors start uncalibrated
    assert uncalibrated_ids(tmp_path / "params.json") == ["CAL_GYRO0_ID", "CAL_ACC0_ID", "CAL_MAG0_ID"]
    # WHEN the folder holds a gyro and an accelerometer calibration / THEN only the magnetometer is left
    (tmp_path / "params.json").write_text('{"CAL_GYRO0_XOFF": 0.01, "CAL_ACC0_XOFF": -0.2}')
    assert uncalibrated_ids(tmp_path / "params.json") == ["CAL_MAG0_ID"]
    # AND an unreadable file counts as none
    (tmp_path / "params.json").write_text("{not json")
    assert len(uncalibrated_ids(tmp_path / "params.json")) == 3
