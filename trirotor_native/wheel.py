"""The compiled modules of a wheel: what ``setup.py`` runs when pip builds ``trirotor-sitl`` (not for ``-e``).

``pip install .``, ``pip wheel .`` and an install from the sdist build a wheel; its ``build_ext`` step calls
:func:`compile_tree` on the build folder (``build/lib.*``) once ``build_py`` has copied the sources there.
Each package is compiled there exactly as ``trirotor-native build`` compiles a checkout (one mypyc group per
package, the same options, :func:`trirotor_native.build.build`), so the extension modules and each package's
``_compiled.json`` manifest go into the wheel beside the ``.py`` sources the guard hashes at import.

A package that cannot be compiled (no C compiler, no Python headers, mypyc not installed, a failed compile)
goes into the wheel as pure Python, which runs the same flights 2-4x slower; the build says so loudly (pip
shows it with ``-v``) and records why in ``trirotor_native/_wheel_build.json``, which ``trirotor-native
status`` reads back in the installed copy.
"""
from __future__ import annotations

import json
import logging
import os
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from trirotor_native import build as native

log = logging.getLogger("trirotor-native")


def _reason(line: str) -> str:
    """A failed build's one-line reason: the first error the compiler or mypy reported, else its last line."""
    said = [s.strip() for s in line.splitlines()[1:] if s.strip()]
    errors = [s for s in said if "error" in s.lower()]
    first = (errors or said[-1:] or ["no output"])[0]
    return "the mypyc build failed: " + (first if len(first) <= 300 else first[:299] + "…")


def compile_tree(build_lib: Path, jobs: int | None = None) -> dict:
    """Compile every package's marked modules in place under ``build_lib`` (a wheel's build folder), write
    their manifests and the build record, and return the record ({"python", "compiled", "pure"}).

    Never raises for a package that does not compile: it stays pure Python and the record says why. ``jobs``:
    packages compiled side by side (default: the CPU count, the largest package first; each is a subprocess
    with its own mypy cache)."""
    build_lib = build_lib.resolve()
    packages = [pkg for pkg in native.PACKAGES if (build_lib / pkg / "__init__.py").is_file()]
    pure: dict[str, str] = {}
    compiled: list[str] = []
    why = native.missing_tools("mypy is a build requirement; a --no-build-isolation build needs it installed")
    if why:
        for pkg in packages:
            native.clean(pkg, build_lib)
            pure[pkg] = why
    else:
        order = sorted(packages, key=lambda p: -len(native.marked_modules(build_lib / p, p)))
        workers = max(1, min(len(order), jobs or os.cpu_count() or 1))
        log.info("trirotor-native: compiling %s with mypyc for the wheel (%d at a time; a few minutes)",
                 ", ".join(order), workers)
        def timed(pkg: str) -> tuple[bool, str, float]:
            t0 = time.monotonic()
            ok, line = native.build(pkg, build_lib, private_cache=True)
            return ok, line, time.monotonic() - t0

        with ThreadPoolExecutor(max_workers=workers) as pool:
            results = dict(zip(order, pool.map(timed, order)))
        for pkg in packages:
            ok, line, took = results[pkg]
            (log.info if ok else log.warning)("trirotor-native: %s (%.0f s)", line, took)
            if ok:
                compiled.append(pkg)
            else:
                pure[pkg] = _reason(line)
    record = {"python": sys.implementation.cache_tag, "compiled": compiled, "pure": pure}
    (build_lib / "trirotor_native" / native.WHEEL_RECORD).write_text(json.dumps(record, indent=1) + "\n")
    if pure:
        log.warning(pure_warning(pure))
    return record


def pure_warning(pure: dict[str, str]) -> str:
    """The build's warning for packages that go into the wheel without compiled modules."""
    whys = (next(iter(pure.values())) if len(set(pure.values())) == 1 else
            "; ".join(f"{pkg}: {why}" for pkg, why in pure.items()))
    return ("\n" + "!" * 100 + f"\ntrirotor-sitl: this wheel is built WITHOUT compiled modules for "
            f"{', '.join(pure)} ({whys}).\nThey run as pure Python: the same results, 2-4x slower. For the "
            "compiled build, install a C compiler and Python's headers (e.g. apt install gcc python3-dev) "
            f"and reinstall:\n    {native.REINSTALL}\n(or the folder or sdist you install from in place of "
            f"{native.DIST_NAME}); `trirotor-native status` shows what an install runs.\n" + "!" * 100)
