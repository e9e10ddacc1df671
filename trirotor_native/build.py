"""``trirotor-native build | clean | status``: compile the per-step modules with mypyc, in place, or undo it.

The same Python source runs either way, bit for bit (a test flies both and compares the truth); compiling only
removes the interpreter's per-operation overhead from the 4 ms step (docs/architecture.md §7). Each package
(``autopilot``, ``simulator``, ``mavwire``, and ``trirotor_sitl`` for the in-process loop) is one mypyc build
of its own, so none calls into another natively, and :mod:`trirotor_native.guard` drops a package's build as a
whole when one of its sources has changed since.

Needs ``pip install -e '.[native]'`` (mypy, which brings mypyc) and a C compiler with Python's headers. Without
them, or if a build fails, nothing is left half built and the code runs as pure Python; ``build`` says why and,
unless ``--strict``, exits 0 so that an install script can always call it.
"""
from __future__ import annotations

import argparse
import importlib.util
import json
import logging
import shutil
import subprocess
import sys
import sysconfig
import tempfile
from pathlib import Path

from trirotor_native.guard import MANIFEST, module_source, outdated, sha256

log = logging.getLogger("trirotor-native")
ROOT = Path(__file__).resolve().parent.parent  # the checkout: autopilot/, simulator/ beside this package

PACKAGES = ("autopilot", "simulator", "mavwire", "trirotor_sitl")
# A module on the 4 ms step (the loops and links included, docs/performance.md) says so itself with this line
# after its docstring; the MAVLink protocol machines, the loggers and the mission, RTL, orbit and offboard tasks
# carry none: they are off a hover's per-step path, and mypy does not accept all of them yet.
MARKER = "# trirotor-native: compile"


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


def compiled_files(package: str) -> list[Path]:
    """Every extension module file of ``package`` in the checkout (what ``clean`` removes)."""
    return sorted((ROOT / package).rglob(f"*{EXT_SUFFIX}"))


def clean(package: str) -> int:
    """Remove a package's compiled modules and manifest; the number of files removed."""
    files = compiled_files(package)
    manifest = ROOT / package / MANIFEST
    if manifest.exists():
        files.append(manifest)
    for f in files:
        f.unlink()
    return len(files)


def _setup_script(package: str, files: list[Path], tmp: Path) -> str:
    args = [str(f) for f in files] + ["--ignore-missing-imports", "--follow-imports=silent"]
    return ("from mypyc.build import mypycify\nfrom setuptools import setup\n"
            f"ext = mypycify({args!r}, opt_level='3', group_name='{package}._native', "
            f"target_dir={str(tmp / 'c')!r})\n"
            f"setup(name='{package}-native', ext_modules=ext, script_args=['build_ext', '--inplace', "
            f"'--build-temp', {str(tmp / 't')!r}, '--build-lib', {str(tmp / 'l')!r}])\n")


def build(package: str) -> tuple[bool, str]:
    """Compile one package's per-step modules in place; (ok, a line saying what happened). On failure the
    package is left without compiled modules."""
    clean(package)
    modules = [f"{package}.{m}" for m in MODULES[package]]
    files = [module_source(ROOT / package, package, m) for m in modules]
    with tempfile.TemporaryDirectory(prefix=f"native-{package}-") as d:
        r = subprocess.run([sys.executable, "-c", _setup_script(package, files, Path(d))], cwd=ROOT,
                           capture_output=True, text=True)
    if r.returncode != 0:
        clean(package)
        tail = "\n".join((r.stdout + r.stderr).strip().splitlines()[-15:])
        return False, f"{package}: build failed, running pure Python:\n{tail}"
    (ROOT / package / MANIFEST).write_text(json.dumps(
        {"python": sys.implementation.cache_tag, "modules": {m: sha256(f) for m, f in zip(modules, files)}},
        indent=1) + "\n")
    return True, f"{package}: {len(modules)} modules compiled"


def status(package: str) -> str:
    """One line: is the package compiled, and do its sources still match?"""
    manifest = ROOT / package / MANIFEST
    if not manifest.is_file():
        return f"{package}: pure Python (not built)"
    modules = json.loads(manifest.read_text())["modules"]
    changed = outdated(modules, {m: module_source(ROOT / package, package, m) for m in modules})
    if changed:
        return (f"{package}: stale, runs pure Python ({len(changed)} modules changed or missing since the build: "
                f"{changed[0]}…)")
    return f"{package}: {len(modules)} modules compiled and current"


def summary() -> str:
    """One phrase for benchmark and campaign summaries: what this checkout runs."""
    lines = {pkg: status(pkg) for pkg in MODULES}
    current = [pkg for pkg, line in lines.items() if line.endswith("compiled and current")]
    if len(current) == len(lines):
        return "compiled (trirotor-native build)"
    if not current:
        return "pure Python" + ("" if all("not built" in line for line in lines.values()) else
                                " (the build is stale: run trirotor-native build)")
    return "partly compiled: " + ", ".join(current)


def main(argv: list[str] | None = None) -> int:
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    p = argparse.ArgumentParser(prog="trirotor-native", description=__doc__.splitlines()[0])
    p.add_argument("action", choices=("build", "clean", "status"))
    p.add_argument("--strict", action="store_true", help="build: exit 1 when a package could not be compiled")
    args = p.parse_args(argv)
    packages = list(MODULES)
    if args.action == "clean":
        log.info("removed %d files", sum(clean(pkg) for pkg in packages))
        return 0
    if args.action == "status":
        for pkg in packages:
            log.info(status(pkg))
        return 0
    why = missing_tools()
    if why:
        log.warning("trirotor-native: %s; running pure Python", why)
        return 1 if args.strict else 0
    ok = True
    for pkg in packages:
        done, line = build(pkg)
        ok &= done
        (log.info if done else log.warning)(line)
    return 0 if ok or not args.strict else 1


def missing_tools() -> str:
    """What a build would lack here ("" if nothing): mypyc and setuptools, a C compiler, Python's headers."""
    missing = [m for m in ("mypyc", "setuptools") if importlib.util.find_spec(m) is None]
    if missing:
        return f"{' and '.join(missing)} not installed (pip install -e '.[native]')"
    cc = (sysconfig.get_config_var("CC") or "cc").split()[0]
    if shutil.which(cc) is None:
        return f"no C compiler ({cc})"
    if not (Path(sysconfig.get_paths()["include"]) / "Python.h").is_file():
        return "no Python headers (Python.h)"
    return ""


if __name__ == "__main__":
    sys.exit(main())
