"""``trirotor-native build | clean | status``: compile the per-step modules with mypyc, in place, or undo it.

The same Python source runs either way, bit for bit (a test flies both and compares the truth); compiling only
removes the interpreter's per-operation overhead from the 4 ms step (docs/performance.md §1). Each package
(``autopilot``, ``simulator``, ``mavwire``, and ``trirotor_sitl`` for the in-process loop) is one mypyc build
of its own, so none calls into another natively, and :mod:`trirotor_native.guard` drops a package's build as a
whole when one of its sources has changed since.

In a checkout (``pip install -e '.[native]'``: mypy, which brings mypyc; and a C compiler with Python's
headers) ``build`` compiles in place. If it cannot, nothing is left half built, the code runs as pure Python,
and ``build`` says why and exits 1 (``--allow-pure``: 0, for scripts that want a build when one is possible).

An installed package (``pip install .`` or from an sdist, not ``-e``) got its compiled modules when its wheel
was built (``setup.py``, :mod:`trirotor_native.wheel`); ``build`` there compiles nothing in site-packages,
says whether the install is compiled and, if not, how to reinstall it compiled (exit 1 unless
``--allow-pure``).
"""
from __future__ import annotations

import argparse
import importlib.util
import json
import logging
import os
import shutil
import subprocess
import sys
import sysconfig
import tempfile
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from trirotor_native.guard import MANIFEST, module_source, outdated, sha256

log = logging.getLogger("trirotor-native")

PACKAGES = ("autopilot", "simulator", "mavwire", "trirotor_sitl")
# A module on the 4 ms step (the loops and links included, docs/performance.md) says so itself with this line
# after its docstring; the MAVLink protocol machines, the loggers and the mission, RTL, orbit and offboard tasks
# carry none: they are off a hover's per-step path, and mypy does not accept all of them yet.
MARKER = "# trirotor-native: compile"
# What a wheel build decided, written into the wheel beside this module (trirotor_native/_wheel_build.json):
# {"python": cache tag, "compiled": [package, ...], "pure": {package: why it was not compiled}}.
WHEEL_RECORD = "_wheel_build.json"
DIST_NAME = "trirotor-sitl"
REINSTALL = f"{sys.executable} -m pip install --force-reinstall --no-deps --no-cache-dir -v {DIST_NAME}"


def packages_root() -> Path:
    """The folder that holds ``autopilot/``, ``simulator/``, ...: where Python finds them (the checkout for an
    editable install or a ``PYTHONPATH`` tree, site-packages for an installed one), found without importing
    them; beside this package if they cannot be found."""
    try:
        spec = importlib.util.find_spec(PACKAGES[0])
    except (ImportError, ValueError):
        spec = None
    if spec is not None and spec.origin and Path(spec.origin).name == "__init__.py":
        return Path(spec.origin).resolve().parent.parent
    return Path(__file__).resolve().parent.parent


ROOT = packages_root()


def marked_modules(package_dir: Path, package: str) -> tuple[str, ...]:
    """The dotted names of the modules of ``package`` that carry the marker line, sorted."""
    out = []
    for f in sorted(package_dir.rglob("*.py")):
        if any(line.startswith(MARKER) for line in f.read_text(encoding="utf-8").splitlines()):
            rel = f.relative_to(package_dir).with_suffix("")
            out.append(".".join(rel.parts))
    return tuple(out)


MODULES: dict[str, tuple[str, ...]] = {pkg: marked_modules(ROOT / pkg, pkg) for pkg in PACKAGES}
EXT_SUFFIX = sysconfig.get_config_var("EXT_SUFFIX") or ".so"


def installed(root: Path | None = None) -> bool:
    """Whether ``root`` (default :data:`ROOT`) is an installed copy of the project (site-packages, with the
    distribution's ``.dist-info`` beside the packages) rather than a checkout or a tree to build in place.
    An editable install leaves its ``.dist-info`` in site-packages and its packages in the checkout."""
    root = ROOT if root is None else root
    if any(root.glob(f"{DIST_NAME.replace('-', '_')}-*.dist-info")):
        return True
    site_dirs = {sysconfig.get_paths()[k] for k in ("purelib", "platlib")}
    return any(root.resolve() == Path(d).resolve() for d in site_dirs if Path(d).is_dir())


def wheel_record(root: Path | None = None) -> dict | None:
    """What the wheel build of an installed copy recorded (see :data:`WHEEL_RECORD`); None if there is none
    (a checkout, or a wheel built without this bookkeeping) or it cannot be read."""
    path = (ROOT if root is None else root) / "trirotor_native" / WHEEL_RECORD
    try:
        record = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    return record if isinstance(record, dict) else None


def compiled_files(package: str, root: Path | None = None) -> list[Path]:
    """Every extension module file of ``package`` under ``root`` (default the checkout; what ``clean``
    removes)."""
    return sorted(((ROOT if root is None else root) / package).rglob(f"*{EXT_SUFFIX}"))


def clean(package: str, root: Path | None = None) -> int:
    """Remove a package's compiled modules and manifest; the number of files removed."""
    root = ROOT if root is None else root
    files = compiled_files(package, root)
    manifest = root / package / MANIFEST
    if manifest.exists():
        files.append(manifest)
    for f in files:
        f.unlink()
    return len(files)


def _setup_script(package: str, files: list[Path], tmp: Path, cache_dir: Path | None = None) -> str:
    args = [str(f) for f in files] + ["--ignore-missing-imports", "--follow-imports=silent"]
    if cache_dir is not None:  # (a wheel build keeps mypy's cache out of the tree that becomes the wheel)
        args.append(f"--cache-dir={cache_dir}")
    return ("from mypyc.build import mypycify\nfrom setuptools import setup\n"
            f"ext = mypycify({args!r}, opt_level='3', group_name='{package}._native', "
            f"target_dir={str(tmp / 'c')!r})\n"
            f"setup(name='{package}-native', ext_modules=ext, script_args=['build_ext', '--inplace', "
            f"'--build-temp', {str(tmp / 't')!r}, '--build-lib', {str(tmp / 'l')!r}])\n")


def build(package: str, root: Path | None = None, private_cache: bool = False) -> tuple[bool, str]:
    """Compile one package's per-step modules in place under ``root`` (default the checkout); (ok, a line
    saying what happened). On failure the package is left without compiled modules. ``private_cache``: mypy
    keeps its cache in a temporary folder instead of ``root/.mypy_cache`` (a wheel build; builds running side
    by side)."""
    if root is None:
        root, names = ROOT, MODULES[package]
    else:
        root = root.resolve()  # (mypy names each module from its file's absolute path)
        names = marked_modules(root / package, package)
    clean(package, root)
    modules = [f"{package}.{m}" for m in names]
    files = [module_source(root / package, package, m) for m in modules]
    # the sources as they are when the compiler reads them: an edit during the build leaves the build outdated
    digests = {m: sha256(f) for m, f in zip(modules, files)}
    with tempfile.TemporaryDirectory(prefix=f"native-{package}-") as d:
        # each package its own mypy cache, so that packages compile side by side (``main``)
        cache = Path(d) / "mypy" if private_cache else root / ".mypy_cache" / f"native-{package}"
        script = _setup_script(package, files, Path(d), cache)
        r = subprocess.run([sys.executable, "-c", script], cwd=root, capture_output=True, text=True)
    if r.returncode != 0:
        clean(package, root)
        tail = "\n".join((r.stdout + r.stderr).strip().splitlines()[-15:])
        return False, f"{package}: build failed, running pure Python:\n{tail}"
    (root / package / MANIFEST).write_text(json.dumps(
        {"python": sys.implementation.cache_tag, "modules": digests},
        indent=1) + "\n")
    return True, f"{package}: {len(modules)} modules compiled"


def _not_compiled(package: str) -> str:
    """Why an installed package has no compiled modules, from its wheel build's record."""
    record = wheel_record()
    if record is None:
        return "its wheel was built without them (no build record)"
    why = record.get("pure", {}).get(package) if isinstance(record.get("pure"), dict) else None
    return str(why) if why else "its wheel was built without them"


def status(package: str) -> str:
    """One line: is the package compiled, and do its sources still match?"""
    manifest = ROOT / package / MANIFEST
    if not manifest.is_file():
        if installed():
            return f"{package}: installed without compiled modules: {_not_compiled(package)}"
        return f"{package}: pure Python (not built)"
    modules = json.loads(manifest.read_text())["modules"]
    changed = outdated(modules, {m: module_source(ROOT / package, package, m) for m in modules})
    if changed:
        return (f"{package}: stale, runs pure Python ({len(changed)} modules changed or missing since the build: "
                f"{changed[0]}…)")
    return f"{package}: {len(modules)} modules compiled and current"


def summary() -> str:
    """One phrase for benchmark and campaign summaries: what this checkout (or installed copy) runs."""
    lines = {pkg: status(pkg) for pkg in MODULES}
    current = [pkg for pkg, line in lines.items() if line.endswith("compiled and current")]
    inst = installed()
    if len(current) == len(lines):
        return "compiled (installed wheel)" if inst else "compiled (trirotor-native build)"
    if not current:
        if inst:
            if any(": stale," in line for line in lines.values()):
                return "pure Python (the installed build is stale: reinstall)"
            return f"pure Python (installed without compiled modules: {_not_compiled(next(iter(lines)))})"
        return "pure Python" + ("" if all("not built" in line for line in lines.values()) else
                                " (the build is stale: run trirotor-native build)")
    return "partly compiled: " + ", ".join(current)


def _installed_build(allow_pure: bool) -> int:
    """``build`` in an installed copy: nothing is compiled in site-packages; say what the wheel build gave."""
    log.info("trirotor-native: %s is an installed %s, not a checkout: its compiled modules come from the "
             "build of its wheel (pip install compiles them where a C compiler and Python's headers are); "
             "nothing is compiled here", ROOT, DIST_NAME)
    lines = [status(pkg) for pkg in MODULES]
    for line in lines:
        log.info(line)
    if all(line.endswith("compiled and current") for line in lines):
        return 0
    why = missing_tools()
    lacks = f"This machine still lacks what the compile needs: {why}. " if why else ""
    log.error("trirotor-native: this install runs pure Python (the same results, 2-4x slower). %sTo get the "
              "compiled modules, reinstall it (pip's -v shows the compile): %s  (or the folder or sdist you "
              "installed from in place of %s)", lacks, REINSTALL, DIST_NAME)
    return 0 if allow_pure else 1


def main(argv: list[str] | None = None) -> int:
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    p = argparse.ArgumentParser(prog="trirotor-native", description=__doc__.splitlines()[0])
    p.add_argument("action", choices=("build", "clean", "status"))
    p.add_argument("--allow-pure", action="store_true",
                   help="build: exit 0 even when a package could not be compiled (it then runs pure Python)")
    p.add_argument("--strict", action="store_true", help=argparse.SUPPRESS)  # (the default now; old callers)
    args = p.parse_args(argv)
    packages = list(MODULES)
    inst = installed()
    if args.action == "status":
        if inst:
            log.info("installed %s in %s (its compiled modules come from the wheel build)", DIST_NAME, ROOT)
        for pkg in packages:
            log.info(status(pkg))
        return 0
    if args.action == "clean":
        if inst:
            log.error("trirotor-native: %s is an installed %s: clean removes builds from a checkout only; "
                      "TRIROTOR_SITL_PURE=1 runs it pure Python", ROOT, DIST_NAME)
            return 1
        log.info("removed %d files", sum(clean(pkg) for pkg in packages))
        return 0
    if inst:
        return _installed_build(args.allow_pure)
    why = missing_tools()
    if why:
        (log.warning if args.allow_pure else log.error)("trirotor-native: %s; running pure Python", why)
        return 0 if args.allow_pure else 1
    failed = []
    # packages side by side, the largest first (each compile is its own process; on 2 cores about 40 % less
    # wall time than one after another)
    order = sorted(packages, key=lambda p: -len(MODULES[p]))
    with ThreadPoolExecutor(max_workers=max(1, min(len(order), os.cpu_count() or 1))) as pool:
        results = dict(zip(order, pool.map(build, order)))
    for pkg in packages:
        done, line = results[pkg]
        if not done:
            failed.append(pkg)
        (log.info if done else log.warning)(line)
    if failed and not args.allow_pure:
        log.error("trirotor-native: not compiled: %s (they run pure Python); --allow-pure accepts that",
                  ", ".join(failed))
        return 1
    return 0


def missing_tools(get: str = "pip install -e '.[native]'") -> str:
    """What a build would lack here ("" if nothing): mypyc and setuptools (``get``: how to install them), a C
    compiler, Python's headers."""
    missing = [m for m in ("mypyc", "setuptools") if importlib.util.find_spec(m) is None]
    if missing:
        return f"{' and '.join(missing)} not installed ({get})"
    cc = (os.environ.get("CC") or sysconfig.get_config_var("CC") or "cc").split()[0]  # (setuptools' choice)
    if shutil.which(cc) is None:
        return f"no C compiler ({cc})"
    if not (Path(sysconfig.get_paths()["include"]) / "Python.h").is_file():
        return "no Python headers (Python.h)"
    return ""


if __name__ == "__main__":
    sys.exit(main())
