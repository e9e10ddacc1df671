"""The project's PEP 517 build backend: setuptools', with mypy (mypyc) asked for only when a wheel is built.

A wheel build compiles the per-step modules (``setup.py``, :mod:`trirotor_native.wheel`), so it needs mypy in
its build environment; an editable install (``pip install -e .``, the README's demo command) compiles nothing
and so does not download mypy. Everything else is setuptools.build_meta unchanged. Standard library only.
"""
from __future__ import annotations

from setuptools import build_meta as _setuptools
from setuptools.build_meta import *  # noqa: F401,F403  (build_wheel, build_sdist, build_editable, prepare_*)

COMPILE_REQUIRES = ["mypy>=1.11", "mypy_extensions>=1.0"]  # mypyc, and what the compiled code imports


def get_requires_for_build_wheel(config_settings: dict | None = None) -> list[str]:
    return [*_setuptools.get_requires_for_build_wheel(config_settings), *COMPILE_REQUIRES]
