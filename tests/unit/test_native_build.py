"""trirotor-native's bookkeeping (trirotor_native.build): status lines, clean, the summary phrase. The compile itself
is exercised by tests/integration/test_native_equivalence.py."""
from __future__ import annotations

import json
import logging

import pytest

from trirotor_native import build
from trirotor_native.guard import MANIFEST, sha256


@pytest.fixture
def checkout(tmp_path, monkeypatch):
    """GIVEN a checkout with one package ``pkg`` whose module ``pkg.m`` was built from its current source."""
    root = tmp_path
    (root / "pkg").mkdir()
    src = root / "pkg" / "m.py"
    src.write_text("A = 1\n")
    ext = root / "pkg" / f"m{build.EXT_SUFFIX}"
    ext.write_bytes(b"not really a library")
    (root / "pkg" / MANIFEST).write_text(json.dumps({"modules": {"pkg.m": sha256(src)}}))
    monkeypatch.setattr(build, "ROOT", root)
    monkeypatch.setattr(build, "MODULES", {"pkg": ("m",)})
    return root, src, ext


def test_status_tells_current_from_stale(checkout):
    _, src, _ = checkout
    assert build.status("pkg") == "pkg: 1 modules compiled and current"
    assert build.summary() == "compiled (trirotor-native build)"
    src.write_text("A = 2\n")
    assert build.status("pkg").startswith("pkg: stale, runs pure Python (1 modules changed or missing")
    assert build.summary() == "pure Python (the build is stale: run trirotor-native build)"


def test_clean_removes_the_extensions_and_the_manifest(checkout):
    root, src, ext = checkout
    assert build.clean("pkg") == 2
    assert not ext.exists() and not (root / "pkg" / MANIFEST).exists() and src.exists()
    assert build.status("pkg") == "pkg: pure Python (not built)" and build.summary() == "pure Python"


def test_a_failed_build_leaves_nothing_behind(checkout, monkeypatch):
    root, _, ext = checkout
    monkeypatch.setattr(build, "_setup_script", lambda *a: "raise SystemExit('error: no compiler here')")
    ok, line = build.build("pkg")
    assert not ok and "build failed, running pure Python" in line and "no compiler here" in line
    assert not ext.exists() and not (root / "pkg" / MANIFEST).exists()


# --- Checkout or installed copy, exit codes, the wheel build's record -------------------------------------


def _install(root, record=None):
    """Make ``root`` look like site-packages after ``pip install`` (the distribution's .dist-info beside the
    packages), with the wheel build's record if given."""
    (root / "trirotor_sitl-0.1.0.dist-info").mkdir()
    if record is not None:
        (root / "trirotor_native").mkdir(exist_ok=True)
        (root / "trirotor_native" / build.WHEEL_RECORD).write_text(json.dumps(record))


def test_a_checkout_is_told_from_an_installed_copy(checkout, tmp_path):
    root, _, _ = checkout
    # GIVEN a checkout (no .dist-info beside the packages: an editable install keeps it in site-packages)
    assert not build.installed()
    # WHEN pip has installed the packages there
    _install(root)
    # THEN it is an installed copy
    assert build.installed() and build.installed(root)


def test_the_packages_are_found_where_python_imports_them():
    # GIVEN this test run (the checkout's packages on sys.path)
    # THEN ROOT is the folder that holds them, wherever trirotor_native itself is
    import autopilot
    assert build.packages_root() == build.Path(autopilot.__file__).resolve().parent.parent


def test_an_installed_copy_without_compiled_modules_says_why(checkout):
    root, _, _ = checkout
    # GIVEN an install whose wheel was built where there was no C compiler (no manifest, the reason recorded)
    build.clean("pkg")
    _install(root, {"python": "cpython-311", "compiled": [], "pure": {"pkg": "no C compiler (gcc)"}})
    # THEN status and the summary say it is installed pure, and why
    assert build.status("pkg") == "pkg: installed without compiled modules: no C compiler (gcc)"
    assert build.summary() == "pure Python (installed without compiled modules: no C compiler (gcc))"


def test_an_installed_copy_without_a_record_still_says_it_is_pure(checkout):
    root, _, _ = checkout
    build.clean("pkg")
    _install(root)  # (a wheel built by an older setup, or by hand)
    assert build.status("pkg").startswith("pkg: installed without compiled modules: ")


def test_an_installed_compiled_copy_says_so(checkout):
    root, _, _ = checkout
    _install(root, {"python": "cpython-311", "compiled": ["pkg"], "pure": {}})
    assert build.status("pkg") == "pkg: 1 modules compiled and current"
    assert build.summary() == "compiled (installed wheel)"


def _no_compile(*a, **k):
    raise AssertionError("nothing may be compiled here")


@pytest.mark.parametrize("argv, rc", [(["build"], 1), (["build", "--allow-pure"], 0)])
def test_build_in_an_installed_pure_copy_compiles_nothing_and_fails(checkout, monkeypatch, caplog, argv, rc):
    root, _, _ = checkout
    caplog.set_level(logging.INFO)
    # GIVEN an installed copy without compiled modules
    build.clean("pkg")
    _install(root, {"pure": {"pkg": "no C compiler (gcc)"}})
    monkeypatch.setattr(build, "build", _no_compile)
    # WHEN the user runs trirotor-native build there
    # THEN site-packages is left alone, the status is printed with how to reinstall compiled, and it exits 1
    # (0 with --allow-pure)
    assert build.main(argv) == rc
    assert "is an installed trirotor-sitl, not a checkout" in caplog.text
    assert "pkg: installed without compiled modules: no C compiler (gcc)" in caplog.text
    assert build.REINSTALL in caplog.text and "--force-reinstall" in build.REINSTALL
    assert not list(root.rglob(f"*{build.EXT_SUFFIX}"))


def test_build_in_an_installed_compiled_copy_exits_0(checkout, monkeypatch, caplog):
    root, _, ext = checkout
    caplog.set_level(logging.INFO)
    _install(root, {"compiled": ["pkg"], "pure": {}})
    monkeypatch.setattr(build, "build", _no_compile)
    assert build.main(["build"]) == 0
    assert "pkg: 1 modules compiled and current" in caplog.text and ext.exists()


def test_clean_refuses_an_installed_copy(checkout):
    root, _, ext = checkout
    _install(root)
    assert build.main(["clean"]) == 1
    assert ext.exists() and (root / "pkg" / MANIFEST).exists()


@pytest.mark.parametrize("argv, rc", [(["build"], 1), (["build", "--strict"], 1),
                                      (["build", "--allow-pure"], 0)])
def test_a_checkout_without_the_tools_fails_loudly(checkout, monkeypatch, caplog, argv, rc):
    # GIVEN a checkout on a machine without a C compiler
    monkeypatch.setattr(build, "missing_tools", lambda *a: "no C compiler (gcc)")
    monkeypatch.setattr(build, "build", _no_compile)
    # THEN build says so and exits 1, unless --allow-pure
    assert build.main(argv) == rc
    assert "no C compiler (gcc); running pure Python" in caplog.text


@pytest.mark.parametrize("done, argv, rc", [(True, ["build"], 0), (False, ["build"], 1),
                                            (False, ["build", "--allow-pure"], 0)])
def test_a_failed_package_build_fails_the_command(checkout, monkeypatch, caplog, done, argv, rc):
    # GIVEN a checkout with the tools, where the package's build succeeds or fails
    monkeypatch.setattr(build, "missing_tools", lambda *a: "")
    monkeypatch.setattr(build, "build", lambda pkg: (done, f"{pkg}: {'ok' if done else 'build failed'}"))
    # THEN a failure exits 1 (the package runs pure Python), unless --allow-pure
    assert build.main(argv) == rc
    assert ("not compiled: pkg" in caplog.text) == (not done and rc == 1)


@pytest.fixture
def wheel_tree(tmp_path, monkeypatch):
    """GIVEN a wheel's build folder: package ``pkg`` with one marked module, and trirotor_native."""
    lib = tmp_path / "build" / "lib"
    (lib / "pkg").mkdir(parents=True)
    (lib / "pkg" / "__init__.py").write_text("")
    (lib / "pkg" / "m.py").write_text(f'"""m."""\n{build.MARKER}\nA = 1\n')
    (lib / "trirotor_native").mkdir()
    monkeypatch.setattr(build, "PACKAGES", ("pkg",))
    return lib


def test_a_wheel_built_without_a_compiler_records_why(wheel_tree, monkeypatch, caplog):
    from trirotor_native import wheel
    monkeypatch.setattr(build, "missing_tools", lambda *a: "no C compiler (gcc)")
    monkeypatch.setattr(build, "build", _no_compile)
    # WHEN the wheel's build_ext step runs
    record = wheel.compile_tree(wheel_tree)
    # THEN the package goes in pure, the build warns with the way to a compiled one, and the record says why
    assert record["compiled"] == [] and record["pure"] == {"pkg": "no C compiler (gcc)"}
    assert build.wheel_record(wheel_tree) == record
    assert "WITHOUT compiled modules for pkg" in caplog.text and build.REINSTALL in caplog.text
    assert not (wheel_tree / "pkg" / MANIFEST).exists()


def test_a_wheel_whose_compile_fails_records_the_first_error(wheel_tree, monkeypatch):
    from trirotor_native import wheel
    monkeypatch.setattr(build, "missing_tools", lambda *a: "")
    monkeypatch.setattr(build, "build", lambda pkg, root, private_cache: (
        False, f"{pkg}: build failed, running pure Python:\nm.py:3: error: boom\nm.py: note: see the docs"))
    record = wheel.compile_tree(wheel_tree, jobs=1)
    assert record["pure"] == {"pkg": "the mypyc build failed: m.py:3: error: boom"}


def test_a_wheel_whose_compile_succeeds_records_it(wheel_tree, monkeypatch, caplog):
    from trirotor_native import wheel
    monkeypatch.setattr(build, "missing_tools", lambda *a: "")
    seen = []
    monkeypatch.setattr(build, "build", lambda pkg, root, private_cache: (
        seen.append((pkg, root, private_cache)) or (True, f"{pkg}: 1 modules compiled")))
    record = wheel.compile_tree(wheel_tree)
    # THEN each package was compiled in the build folder with a mypy cache of its own, and nothing was warned
    assert seen == [("pkg", wheel_tree.resolve(), True)]
    assert record["compiled"] == ["pkg"] and record["pure"] == {} and "WITHOUT" not in caplog.text


def test_the_build_backend_asks_for_mypy_for_a_wheel_only():
    # GIVEN the project's PEP 517 backend (pyproject.toml: trirotor_native.backend)
    from trirotor_native import backend
    # WHEN pip asks what a wheel build and an editable build need
    wheel = backend.get_requires_for_build_wheel(None)
    editable = backend.get_requires_for_build_editable(None)
    # THEN the wheel build, which compiles, gets mypy (mypyc) and mypy_extensions; the editable one does not
    assert any(r.startswith("mypy>=") for r in wheel) and any(r.startswith("mypy_extensions") for r in wheel)
    assert not any(r.startswith("mypy") for r in editable)
    # AND everything else is setuptools' own backend
    from setuptools import build_meta
    assert backend.build_wheel is build_meta.build_wheel and backend.build_editable is build_meta.build_editable
