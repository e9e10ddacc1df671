"""Architecture boundaries, checked on the source (docs/architecture.md §2):

* the autopilot never imports the simulator or the harness, and the simulator never imports the autopilot or the
  harness; ``mavwire`` (the shared MAVLink library) imports neither process;
* pure modules (everything but the I/O shell folders and files) import no socket, clock, process, thread or
  terminal module, call no ``open()`` and declare no ``global``;
* ``core/cycle.py`` and ``core/topics.py`` never import each other (both take their vocabulary from
  ``core/types.py``), so that imports run one way;
* nothing outside ``autopilot/commander/`` and ``autopilot/navigation/`` assigns a field of the commander (or
  its land detector, failsafe monitor, ground service) or the navigator, or calls a method of one of their
  fields: requests flow down through their named calls.

Each rule is also run against a small bad example, so the checker itself is shown to fail when a rule is broken.
"""
from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
FORBIDDEN_IMPORTS = {
    "autopilot": {"simulator", "trirotor_sitl", "ground"},
    "simulator": {"autopilot", "trirotor_sitl", "ground"},
    "mavwire": {"autopilot", "simulator", "trirotor_sitl", "ground"},
    "ulogio": {"autopilot", "simulator", "trirotor_sitl", "ground"},
}
# the thin I/O shells: the only places of the four packages allowed to touch sockets, clocks, files, processes.
# In the two processes they are folders (the process shell, its files and its logs), in the two libraries a file.
IO_SHELL_FOLDERS = ("autopilot/app/", "autopilot/storage/", "autopilot/logger/", "simulator/app/")
IO_SHELL_FILES = {"mavwire/transport.py", "ulogio/writer.py"}
# pure modules that live beside the shell that uses them (PX4's logger keeps its topic list with it)
PURE_IN_SHELL_FOLDERS = {"autopilot/logger/ulog_topics.py"}
IMPURE_MODULES = {"socket", "select", "selectors", "time", "datetime", "os", "subprocess", "threading",
                  "multiprocessing", "termios", "tty", "signal", "asyncio", "shutil", "tempfile"}


def _imports(tree: ast.AST) -> set[str]:
    out: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out |= {a.name.split(".")[0] for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            out.add(node.module.split(".")[0])
    return out


def crossings(tree: ast.AST, package: str) -> set[str]:
    """Packages this module imports that its package must not."""
    return _imports(tree) & FORBIDDEN_IMPORTS[package]


def impurities(tree: ast.AST) -> list[str]:
    """What makes a module impure: I/O or clock imports, open() calls, global statements."""
    found = sorted(f"import {m}" for m in _imports(tree) & IMPURE_MODULES)
    for node in ast.walk(tree):
        if isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and node.func.id == "open":
            found.append(f"open() at line {node.lineno}")
        elif isinstance(node, ast.Global):
            found.append(f"global {', '.join(node.names)} at line {node.lineno}")
    return found


def _sources(package: str) -> list[Path]:
    return sorted((ROOT / package).rglob("*.py"))


@pytest.mark.parametrize("package", sorted(FORBIDDEN_IMPORTS))
def test_packages_do_not_cross_the_process_boundary(package):
    bad = {str(p.relative_to(ROOT)): crossings(ast.parse(p.read_text()), package) for p in _sources(package)}
    assert {k: v for k, v in bad.items() if v} == {}


@pytest.mark.parametrize("package", sorted(FORBIDDEN_IMPORTS))
def test_pure_modules_do_no_io_and_read_no_clock(package):
    found = {}
    for p in _sources(package):
        rel = str(p.relative_to(ROOT))
        if not is_shell(rel):
            what = impurities(ast.parse(p.read_text()))
            if what:
                found[rel] = what
    assert found == {}


def is_shell(rel: str) -> bool:
    """An I/O shell: a module of a shell folder (but the pure ones kept there) or a shell file."""
    return rel in IO_SHELL_FILES or (rel.startswith(IO_SHELL_FOLDERS) and rel not in PURE_IN_SHELL_FOLDERS)


def test_the_io_shell_lists_name_real_files_and_folders():
    assert all((ROOT / f).is_file() for f in IO_SHELL_FILES | PURE_IN_SHELL_FOLDERS)
    assert all((ROOT / d).is_dir() for d in IO_SHELL_FOLDERS)


def test_only_the_shell_folders_hold_io_in_the_two_processes():
    # GIVEN every module of the autopilot and the simulator; THEN those that do I/O are all in a shell folder
    # (a shell outside one would have to be listed by name, which the layout no longer needs)
    loose = [str(p.relative_to(ROOT)) for pkg in ("autopilot", "simulator") for p in _sources(pkg)
             if not is_shell(str(p.relative_to(ROOT))) and impurities(ast.parse(p.read_text()))]
    assert loose == []


@pytest.mark.parametrize("source,package", [
    ("from simulator.core import SimCore", "autopilot"),
    ("import autopilot.vehicle", "simulator"),
    ("from trirotor_sitl import inprocess", "autopilot"),
])
def test_the_boundary_checker_catches_a_crossing(source, package):
    assert crossings(ast.parse(source), package)


@pytest.mark.parametrize("source", ["import time", "from socket import socket", "x = open('f')",
                                    "def f():\n    global X\n    X = 1"])
def test_the_purity_checker_catches_io_clocks_and_globals(source):
    assert impurities(ast.parse(source))


def test_cycle_and_topics_never_import_each_other():
    for name, other in (("cycle", "topics"), ("topics", "cycle")):
        tree = ast.parse((ROOT / "autopilot" / "core" / f"{name}.py").read_text())
        mods = {n.module for n in ast.walk(tree) if isinstance(n, ast.ImportFrom) and n.module}
        mods |= {a.name for n in ast.walk(tree) if isinstance(n, ast.Import) for a in n.names}
        assert f"autopilot.core.{other}" not in mods, f"core/{name}.py imports core/{other}.py"


# the objects only their own packages change: the commander and its land detector, failsafe monitor and ground
# service, and the navigator
OWNED = {"commander", "_commander", "navigator", "_navigator", "_landed", "_failsafe", "_service"}
OWNERS = ("autopilot/commander/", "autopilot/navigation/")


def _chain(node: ast.AST) -> list[str]:
    """The names along an attribute chain, outermost last: ``self._nav.mission.cruise`` → [self, _nav, mission,
    cruise]; [] for anything that is not a plain chain."""
    out: list[str] = []
    while isinstance(node, ast.Attribute):
        out.append(node.attr)
        node = node.value
    if isinstance(node, ast.Name):
        out.append(node.id)
        return out[::-1]
    return []


def field_writes(tree: ast.AST) -> list[str]:
    """Assignments to a field of the commander or navigator (directly, through a local alias, or deeper), and
    calls of a method of one of their fields (``commander.events.append``), each as "line: chain"."""
    found = []
    for fn in [n for n in ast.walk(tree) if isinstance(n, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Module))]:
        aliases = set(OWNED)
        for node in ast.walk(fn):
            if isinstance(node, ast.Assign) and len(node.targets) == 1 and isinstance(node.targets[0], ast.Name):
                ch = _chain(node.value)
                if ch and ch[-1] in aliases:
                    aliases.add(node.targets[0].id)
        for node in ast.walk(fn):
            targets = (node.targets if isinstance(node, ast.Assign) else [node.target]
                       if isinstance(node, (ast.AugAssign, ast.AnnAssign)) else [])
            for tgt in [e for t in targets for e in (t.elts if isinstance(t, ast.Tuple) else [t])]:
                ch = _chain(tgt)
                if any(name in aliases for name in ch[:-1]):
                    found.append(f"{node.lineno}: {'.'.join(ch)} =")
            if isinstance(node, ast.Call):
                ch = _chain(node.func)  # a method of a field: the owned object is at least two names before it
                if any(name in aliases for name in ch[:-2]):
                    found.append(f"{node.lineno}: {'.'.join(ch)}()")
    return sorted(set(found))


def test_nothing_outside_writes_into_the_commander_or_the_navigator():
    bad = {}
    for p in _sources("autopilot"):
        rel = str(p.relative_to(ROOT))
        if not rel.startswith(OWNERS):
            w = field_writes(ast.parse(p.read_text()))
            if w:
                bad[rel] = w
    assert bad == {}


@pytest.mark.parametrize("source", [
    "def f(self):\n    self._commander.armed = False",
    "def f(self):\n    c = self._commander\n    c.mode = 1",
    "def f(self):\n    self._navigator.mission.cruise = 2.0",
    "def f(self):\n    self._commander.events.append((6, 'x'))",
    "def f(self):\n    self._navigator.takeoff_alt, x = 1.0, 2",
])
def test_the_field_write_checker_catches_writes_and_field_calls(source):
    assert field_writes(ast.parse(source))


@pytest.mark.parametrize("source", [
    "def f(self):\n    self._commander.arm(0, [])",
    "def f(self):\n    n = self._navigator\n    n.request_takeoff(2.0)\n    x = n.orbit",
    "def f(self):\n    self.armed = False",
])
def test_named_calls_and_reads_are_not_field_writes(source):
    assert field_writes(ast.parse(source)) == []
