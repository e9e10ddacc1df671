"""What a ground script tells its user while it works, and how it ends.

On a terminal every step is a live line (rich's progress display: a spinner, what is awaited, how long it may
take and how to change that, the time spent so far), which becomes a done line when the step ends; off a
terminal (CI logs, pipes) each step is one plain line when it starts and one when it ends. Everything goes to
stderr, so a script's summary on stdout stays clean.

``run_main`` is how every script ends: 0 on success; on a foreseeable failure one line
``<prog>: error: <what>`` on stderr and the failure's exit code (``EXIT_*`` below), a traceback only with
``--verbose``.
"""
from __future__ import annotations

import argparse
import asyncio
import io
import logging
import sys
import time
from collections.abc import AsyncIterator, Awaitable, Callable, Iterator
from contextlib import asynccontextmanager, contextmanager

from rich.console import Console as RichConsole
from rich.progress import Progress, SpinnerColumn, TaskID, TextColumn, TimeElapsedColumn

EXIT_FAILED = 1  # a command refused or a step that did not happen in time
EXIT_NO_AUTOPILOT = 3  # nothing answered on the URL
EXIT_LINK_LOST = 4  # the vehicle stopped answering mid-flight
EXIT_INTERRUPTED = 130  # Ctrl-C, as a shell reports SIGINT


class GroundError(Exception):
    """A foreseeable failure, said in one line; ``code`` is the script's exit code."""

    code = EXIT_FAILED


class Refused(GroundError):
    """The vehicle refused a command (COMMAND_DENIED, ...); the text carries its reason where it sent one."""


class GroundTimeout(GroundError, TimeoutError):
    """A wait that did not finish in time; the message says what was awaited."""


class NoAutopilot(GroundTimeout):
    code = EXIT_NO_AUTOPILOT


class LinkLost(GroundError):
    code = EXIT_LINK_LOST


class Console:
    """Steps shown as they happen. ``step(text)`` opens a step (a context manager), ``update(text)`` rewrites
    the open step's line (phase, altitude); ``note(text)`` prints a line of its own."""

    def __init__(self, *, live: bool | None = None, stream=None) -> None:
        self._rich = RichConsole(file=stream or sys.stderr, highlight=False)
        self.live = self._rich.is_terminal if live is None else live
        self._progress: Progress | None = None
        self._task: TaskID | None = None
        self._text = ""
        self._t0 = 0.0

    @classmethod
    def silent(cls) -> Console:
        """A console that shows nothing (a script's functions called from a test)."""
        return cls(live=False, stream=io.StringIO())

    def _ensure(self) -> Progress:
        if self._progress is None:
            self._progress = Progress(SpinnerColumn(finished_text="[green]✓"), TimeElapsedColumn(),
                                      TextColumn("{task.description}"), console=self._rich, refresh_per_second=8)
            self._progress.start()
        return self._progress

    @contextmanager
    def step(self, text: str) -> Iterator[Console]:
        """A step from its start to its end; the line says ``text`` (or the latest ``update``)."""
        self._text, self._t0 = text, time.monotonic()
        if self.live:
            p = self._ensure()
            self._task = p.add_task(text, total=1)
        else:
            self._rich.print(f"... {text}", soft_wrap=True)
        ok = False
        try:
            yield self
            ok = True
        finally:
            self._end(ok)

    def update(self, text: str) -> None:
        """Rewrite the open step's line (live only: off a terminal a line per update would flood a log)."""
        self._text = text
        if self.live and self._progress is not None and self._task is not None:
            self._progress.update(self._task, description=text)

    def note(self, text: str) -> None:
        if self.live and self._progress is not None:
            self._progress.console.print(text, soft_wrap=True)
        else:
            self._rich.print(text, soft_wrap=True)

    def _end(self, ok: bool) -> None:
        spent = time.monotonic() - self._t0
        if self.live and self._progress is not None and self._task is not None:
            if ok:
                self._progress.update(self._task, completed=1)
            else:
                self._progress.update(self._task, description=f"[red]✗[/red] {self._text}")
                self._progress.stop_task(self._task)
            self._task = None
        elif not self.live:
            self._rich.print(f"{'done' if ok else 'failed'}: {self._text} ({spent:.1f} s)", soft_wrap=True)

    def close(self) -> None:
        if self._progress is not None:
            self._progress.stop()
            self._progress = None


def add_common_options(p: argparse.ArgumentParser, *, url: str = "udpin://127.0.0.1:14540",
                       timeout_s: float = 60.0) -> None:
    """--url, --timeout and --verbose, the same in every script."""
    p.add_argument("--url", default=url, help=f"MAVSDK connection URL of the vehicle (default: {url}, where PX4 "
                   "SITL and trirotor-sitl send to an API client).")
    p.add_argument("--timeout", type=float, default=timeout_s, metavar="S",
                   help=f"Wall seconds each step may take (finding the vehicle, health, takeoff, landing) before "
                   f"the script gives up (default: {timeout_s:g}).")
    p.add_argument("--verbose", action="store_true",
                   help="Show MAVSDK's own messages and a traceback on a failure (default: one line).")


def run_main(prog: str, body: Callable[[Console], Awaitable[int]], verbose: bool = False) -> int:
    """Run ``body(console)`` to its exit code; a GroundError (or an Action/Mission/... error of MAVSDK, or
    Ctrl-C) ends in one line and its exit code, a traceback only with ``verbose``."""
    logging.basicConfig(level=logging.DEBUG if verbose else logging.WARNING)
    console = Console()
    try:
        return asyncio.run(body(console))
    except KeyboardInterrupt:
        console.close()
        print(f"{prog}: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except Exception as e:
        console.close()
        if verbose:
            raise
        code = e.code if isinstance(e, GroundError) else EXIT_FAILED
        said = str(e) if isinstance(e, GroundError) else f"{type(e).__name__}: {e}"
        print(f"{prog}: error: {said}" + ("" if verbose else " (--verbose shows the details)"), file=sys.stderr)
        return code
    finally:
        console.close()


LINK_GRACE_S = 5.0  # [s, wall] a lost link may come back within this (a lossy radio) before the flight is given up


async def until_lost(is_connected_state, what: str, grace_s: float = LINK_GRACE_S) -> None:
    """Return never while the vehicle is connected; raise LinkLost once MAVSDK has said it is gone (no heartbeat
    for MAVSDK's timeout, about 3 s) and it has not come back within ``grace_s`` [s, wall] (a lossy link drops
    heartbeats in bursts; 30 % loss loses three in a row now and then). ``is_connected_state``:
    ``System.is_connected_state``."""
    states = is_connected_state().__aiter__()
    lost = LinkLost(f"the vehicle stopped answering during {what} (no heartbeat for {3 + grace_s:.0f} s): the "
                    "SITL stopped, or the link is down")
    while True:
        try:
            connected = await states.__anext__()
            deadline = time.monotonic() + grace_s
            while not connected:
                connected = await asyncio.wait_for(states.__anext__(), max(deadline - time.monotonic(), 0.0))
        except TimeoutError:
            raise lost from None
        except StopAsyncIteration:
            raise LinkLost(f"the connection to the vehicle ended during {what}") from None


@asynccontextmanager
async def link_watch(is_connected_state, what: str, grace_s: float = LINK_GRACE_S) -> AsyncIterator[None]:
    """The block runs while the vehicle answers; once it has been gone for MAVSDK's timeout plus ``grace_s``
    the block is cancelled and LinkLost raised in its place (as ``asyncio.timeout`` turns its cancel into
    TimeoutError). ``is_connected_state``: ``System.is_connected_state``."""
    task = asyncio.current_task()
    assert task is not None
    lost: list[LinkLost] = []

    async def dog() -> None:
        try:
            await until_lost(is_connected_state, what, grace_s)
        except LinkLost as e:
            lost.append(e)
            task.cancel()

    watch = asyncio.ensure_future(dog())
    try:
        yield
    except asyncio.CancelledError:
        if lost and task.uncancel() == 0:
            raise lost[0] from None
        raise
    finally:
        watch.cancel()


async def guarded(aw: Awaitable, watchdog: Awaitable) -> object:
    """``aw``'s result, unless ``watchdog`` raises first (then ``aw`` is cancelled and that error raised)."""
    main = asyncio.ensure_future(aw)
    dog = asyncio.ensure_future(watchdog)
    try:
        done, _ = await asyncio.wait({main, dog}, return_when=asyncio.FIRST_COMPLETED)
        if dog in done:
            main.cancel()
            dog.result()  # raises LinkLost
        return main.result()
    finally:
        for t in (main, dog):
            if not t.done():
                t.cancel()
