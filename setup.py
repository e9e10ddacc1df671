"""The build of trirotor-sitl (metadata in pyproject.toml): a wheel carries the per-step modules compiled.

When pip builds a wheel (``pip install .``, ``pip wheel .``, an install from the sdist), the ``build_ext``
step compiles the marked modules of ``autopilot``, ``simulator``, ``mavwire`` and ``trirotor_sitl`` with
mypyc in the build folder, one group per package as ``trirotor-native build`` does in a checkout, and the
wheel gets the extension modules, the ``.py`` sources and each package's ``_compiled.json``
(trirotor_native.wheel). Without a C compiler or Python's headers the wheel is pure Python and the build says
so (``pip install -v`` shows it); ``trirotor-native status`` in the install says why.

An editable install (``pip install -e .``) compiles nothing, so it stays fast; ``trirotor-native build``
compiles such a checkout in place.
"""
from __future__ import annotations

import logging
import sys
from pathlib import Path

from setuptools import setup
from setuptools.command.build_ext import build_ext
from setuptools.dist import Distribution

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))  # this tree's trirotor_native (stdlib only), whatever else is installed

from trirotor_native import wheel as native_wheel  # noqa: E402
from trirotor_native.build import EXT_SUFFIX, MANIFEST, PACKAGES, WHEEL_RECORD  # noqa: E402

log = logging.getLogger("trirotor-native")


class NativeDistribution(Distribution):
    """A distribution with binary modules (a platform wheel, installed to platlib), except when editable."""

    def has_ext_modules(self) -> bool:
        return "editable_wheel" not in (self.commands or [])


class NativeBuildExt(build_ext):
    """``build_ext``: mypyc over the sources ``build_py`` copied to the build folder; nothing if editable."""

    def run(self) -> None:
        if self.editable_mode or self.inplace:
            log.info("trirotor-native: an editable install is not compiled (`trirotor-native build` does it)")
            return
        self.run_command("build_py")
        jobs = self.parallel if type(self.parallel) is int else None  # (build_ext -j N)
        native_wheel.compile_tree(Path(self.build_lib), jobs=jobs)

    def get_outputs(self) -> list[str]:
        root = Path(self.build_lib)
        out = [root / "trirotor_native" / WHEEL_RECORD]
        for pkg in PACKAGES:
            out += sorted((root / pkg).rglob(f"*{EXT_SUFFIX}")) + [root / pkg / MANIFEST]
        return [str(f) for f in out if f.is_file()]


def _show_build_messages() -> None:
    """The compile's messages on stderr, once (pip shows the backend's output with -v, or when it fails)."""
    if not log.handlers:
        handler = logging.StreamHandler(sys.stderr)
        handler.setFormatter(logging.Formatter("%(message)s"))
        log.addHandler(handler)
        log.setLevel(logging.INFO)
        log.propagate = False


_show_build_messages()
setup(distclass=NativeDistribution, cmdclass={"build_ext": NativeBuildExt})
