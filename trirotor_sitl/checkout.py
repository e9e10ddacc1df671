"""Another version of this code to measure against, side by side (``bench_sitl.py --against``,
``trirotor-campaign --against``): a folder holding a checkout, or a git revision of the repository this code
was installed from (checked out for the duration in a temporary ``git worktree``).

The other code runs in child processes with ``PYTHONPATH`` set to its folder, which Python searches before the
installed package, so both versions share this interpreter and its installed dependencies.
"""
from __future__ import annotations

import contextlib
import os
import shutil
import subprocess
import tempfile
from collections.abc import Iterator
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


class CheckoutError(ValueError):
    """The other version cannot be found or checked out; the message says why."""


def env_for(tree: Path | None) -> dict[str, str] | None:
    """The environment for a child process that runs the code in ``tree`` (None: this code)."""
    return None if tree is None else dict(os.environ, PYTHONPATH=str(tree))


@contextlib.contextmanager
def other_code(spec: str) -> Iterator[Path]:
    """The folder of the version named by ``spec``: an existing folder (with ``autopilot/`` and ``simulator/``),
    else a git revision of :data:`REPO` (a commit, tag or branch, e.g. ``HEAD~3``), checked out in a temporary
    worktree that is removed afterwards."""
    p = Path(spec).expanduser()
    if p.is_dir():
        if not (p / "autopilot").is_dir() or not (p / "simulator").is_dir():
            raise CheckoutError(f"{p} is a folder but not a trirotor-sitl checkout (no autopilot/ and simulator/)")
        yield p.resolve()
        return
    if shutil.which("git") is None or not (REPO / ".git").exists():
        raise CheckoutError(f"{spec!r} is not a folder, and this installation is not a git checkout to take a "
                            f"revision from")
    rev = subprocess.run(["git", "-C", str(REPO), "rev-parse", "--verify", "--quiet", f"{spec}^{{commit}}"],
                         capture_output=True, text=True)
    if rev.returncode != 0:
        raise CheckoutError(f"{spec!r} is neither a folder nor a git revision of {REPO}")
    with tempfile.TemporaryDirectory(prefix="trirotor-against-") as d:
        tree = Path(d) / "tree"
        subprocess.run(["git", "-C", str(REPO), "worktree", "add", "--detach", "--quiet", str(tree),
                        rev.stdout.strip()], check=True, capture_output=True)
        try:
            yield tree
        finally:
            subprocess.run(["git", "-C", str(REPO), "worktree", "remove", "--force", str(tree)],
                           capture_output=True)
