"""The compiled-module guard (trirotor_native.guard): a build is used only while every source it was made from is
unchanged; otherwise, or with TRIROTOR_SITL_PURE=1, the package's modules are imported from their ``.py``.

Each case builds a throwaway package on disk with a manifest; no compiler is needed, since the guard decides from
the manifest and the sources, and the finder it installs is asked directly for the module's spec.
"""
from __future__ import annotations

import importlib.machinery
import json
import sys

import pytest

from trirotor_native import guard


@pytest.fixture
def pkg(tmp_path, monkeypatch):
    """GIVEN a package ``fakepkg`` with one module ``fakepkg.sub.mod`` and a manifest of its current source."""
    root = tmp_path / "fakepkg"
    (root / "sub").mkdir(parents=True)
    src = root / "sub" / "mod.py"
    src.write_text("X = 1\n")
    (root / "sub" / ("mod" + importlib.machinery.EXTENSION_SUFFIXES[0])).write_bytes(b"")  # (never imported here)
    (root / guard.MANIFEST).write_text(json.dumps({"modules": {"fakepkg.sub.mod": guard.sha256(src)}}))
    monkeypatch.setattr(guard, "_STATE", {})
    monkeypatch.delenv(guard.PURE_ENV, raising=False)
    before = list(sys.meta_path)
    yield root, src
    sys.meta_path[:] = before


def _source_finders():
    return [f for f in sys.meta_path if isinstance(f, guard._SourceFirst)]


def test_a_current_build_is_used(pkg):
    root, _ = pkg
    # WHEN the package checks its build
    state = guard.check("fakepkg", str(root))
    # THEN it is used: nothing is redirected to the source
    assert state == "compiled" and guard.states() == {"fakepkg": "compiled"}
    assert _source_finders() == []


def test_an_edited_source_makes_the_whole_build_pure(pkg, caplog):
    root, src = pkg
    # WHEN the module's source changed after the build
    src.write_text("X = 2\n")
    state = guard.check("fakepkg", str(root))
    # THEN the package runs pure Python, says so, and the module resolves to its .py source
    assert state == "stale"
    assert "older than their source" in caplog.text and "trirotor-native build" in caplog.text
    (finder,) = _source_finders()
    spec = finder.find_spec("fakepkg.sub.mod")
    assert isinstance(spec.loader, importlib.machinery.SourceFileLoader) and spec.origin == str(src)
    assert finder.find_spec("fakepkg.other") is None  # modules outside the build are left to the normal finders


def test_a_deleted_source_counts_as_changed(pkg):
    root, src = pkg
    src.unlink()
    assert guard.check("fakepkg", str(root)) == "stale"


def test_a_missing_extension_module_is_not_reported_as_compiled(pkg):
    # GIVEN a manifest that matches its source, but the compiled module beside it is gone
    root, _ = pkg
    (root / "sub" / ("mod" + importlib.machinery.EXTENSION_SUFFIXES[0])).unlink()
    # THEN the package is not "compiled": it runs (and says it runs) its source
    assert guard.check("fakepkg", str(root)) == "stale"


def test_the_environment_can_force_pure_python(pkg, monkeypatch):
    root, _ = pkg
    monkeypatch.setenv(guard.PURE_ENV, "1")
    assert guard.check("fakepkg", str(root)) == "pure"
    assert len(_source_finders()) == 1


def test_an_unreadable_manifest_distrusts_every_extension_module(pkg, caplog):
    root, src = pkg
    # GIVEN a broken manifest, with the extension module file beside the source
    (root / guard.MANIFEST).write_text("{not json")
    # WHEN the package checks its build
    state = guard.check("fakepkg", str(root))
    # THEN the extension is not trusted: the module comes from its source
    assert state == "stale" and "unreadable" in caplog.text
    (finder,) = _source_finders()
    assert finder.find_spec("fakepkg.sub.mod").origin == str(src)


def test_no_manifest_means_no_build(tmp_path, monkeypatch):
    monkeypatch.setattr(guard, "_STATE", {})
    (tmp_path / "plain").mkdir()
    assert guard.check("plain", str(tmp_path / "plain")) == "none"


def test_the_decision_is_taken_once_per_process(pkg):
    root, src = pkg
    assert guard.check("fakepkg", str(root)) == "compiled"
    src.write_text("X = 3\n")  # modules already imported stay what they are: the answer must not change
    assert guard.check("fakepkg", str(root)) == "compiled"
