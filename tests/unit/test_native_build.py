"""trirotor-native's bookkeeping (trirotor_native.build): status lines, clean, the summary phrase. The compile itself
is exercised by tests/integration/test_native_equivalence.py."""
from __future__ import annotations

import json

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
