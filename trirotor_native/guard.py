"""Use the compiled (mypyc) modules of a package only while they match their sources (docs/performance.md §1).

``trirotor-native build`` compiles the per-step modules of ``autopilot``, ``simulator``, ``mavwire`` and
``trirotor_sitl`` in place and writes a manifest beside each package, ``_compiled.json``: every compiled
module's name and the SHA-256 of the source it was compiled from. CPython imports an extension module before a
``.py`` of the same name, so a compiled module would silently outlive an edit of its source. Each package's
``__init__`` therefore calls :func:`check` before any of its modules is imported: when any listed source has
changed since the build (or the environment sets ``TRIROTOR_SITL_PURE=1``), every module of that package's
build is imported from its ``.py`` instead. A package's modules were compiled together, calling each other
natively, so it is all or none.

No dependencies beyond the standard library: this runs on every import of the four packages.
"""
from __future__ import annotations

import hashlib
import importlib.abc
import importlib.machinery
import importlib.util
import json
import logging
import os
import sys
from pathlib import Path

MANIFEST = "_compiled.json"
PURE_ENV = "TRIROTOR_SITL_PURE"

log = logging.getLogger(__name__)
_STATE: dict[str, str] = {}  # package -> "compiled" | "pure" | "stale" | "none": what check() decided


class _SourceFirst(importlib.abc.MetaPathFinder):
    """Finds the listed modules as their ``.py`` source, ahead of the compiled extension beside it."""

    def __init__(self, sources: dict[str, Path]) -> None:
        self.sources = sources

    def find_spec(self, fullname, path=None, target=None):  # noqa: ANN001 (importlib's signature)
        src = self.sources.get(fullname)
        if src is None:
            return None
        loader = importlib.machinery.SourceFileLoader(fullname, str(src))
        return importlib.util.spec_from_file_location(fullname, src, loader=loader)


def sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def module_source(package_dir: Path, package: str, module: str) -> Path:
    """``autopilot.control.flight`` in ``.../autopilot`` -> ``.../autopilot/control/flight.py``."""
    rel = module[len(package) + 1:].split(".")
    return package_dir.joinpath(*rel[:-1], rel[-1] + ".py")


def outdated(modules: dict[str, str], sources: dict[str, Path]) -> list[str]:
    """The modules of a manifest ({name: SHA-256 of its source}) that cannot be run compiled: the source was
    edited or deleted since the build, or the compiled module beside it is gone."""
    ext = importlib.machinery.EXTENSION_SUFFIXES[0]
    return [m for m, digest in modules.items() if not sources[m].is_file() or sha256(sources[m]) != digest
            or not sources[m].with_name(sources[m].stem + ext).is_file()]


def check(package: str, package_dir: str) -> str:
    """Decide, once per process, whether ``package`` runs its compiled modules; returns what was decided:
    ``"none"`` (no build), ``"compiled"``, ``"stale"`` (a source changed since the build: pure Python, with a
    warning) or ``"pure"`` (TRIROTOR_SITL_PURE=1)."""
    if package in _STATE:
        return _STATE[package]
    root = Path(package_dir)
    manifest = root / MANIFEST
    state = "none"
    if manifest.is_file():
        try:
            modules: dict[str, str] = json.loads(manifest.read_text())["modules"]
        except (OSError, ValueError, KeyError, TypeError):  # every extension module there is then suspect
            modules, state = {}, "stale"
            log.warning("%s: unreadable %s; running pure Python (run trirotor-native build)", package, manifest)
            for ext in root.rglob("*" + (importlib.machinery.EXTENSION_SUFFIXES[0])):
                rel = ext.relative_to(root).with_name(ext.name.split(".")[0] + ".py")
                if rel.name != "_native__mypyc.py" and (root / rel).is_file():
                    modules[".".join((package, *rel.with_suffix("").parts))] = ""
        sources = {m: module_source(root, package, m) for m in modules}
        changed = outdated(modules, sources)
        if os.environ.get(PURE_ENV, "") not in ("", "0"):
            state = "pure"
        elif changed:
            state = "stale"
            log.warning("%s: %d compiled module(s) older than their source (%s); running pure Python until "
                        "`trirotor-native build` is run again", package, len(changed), ", ".join(changed[:3]))
        elif state == "none":
            state = "compiled"
        if state != "compiled" and sources:  # (a module whose source is gone is no longer imported by anyone)
            sys.meta_path.insert(0, _SourceFirst({m: s for m, s in sources.items() if s.is_file()}))
    _STATE[package] = state
    return state


def states() -> dict[str, str]:
    """What :func:`check` decided for each package imported so far (for benchmarks and reports)."""
    return dict(_STATE)
