"""What the commands show their user while they work: rich progress bars, a run's progress
line, and durations and sizes written for people (one module for every package that shows any:
run, render, sweep, benchmark, cli).

- :class:`Progress`: a run's progress line (on stderr): the phase (insert, settle, shake), the
  simulated time, the steps per second, the live packing fraction (centres' definition), the
  elapsed time and the ETA; the first phase that steps says "compiling kernels (once; cached)"
  until its first update;
- :func:`progress_bar` and :func:`track`: the same look for every other long wait (frames
  rendered or exported, runs analysed, benchmark rounds): a bar over a count with its ETA, or a
  spinner with the elapsed time where there is no count.

All of them draw nothing when ``quiet`` or when stderr is not a terminal (scripts, logs and
tests stay clean), unless given a rich Console to draw on (a run's ``log.txt``, always written,
is :class:`taichigran.run.log.RunLog`).
"""

from __future__ import annotations

import contextlib
import math
import sys

#: what the first phase that steps shows until its first update (Taichi compiles the kernels on
#: their first launch; its offline cache makes later processes quicker)
COMPILING = "compiling kernels (once; cached)"


def format_seconds(s) -> str:
    """A duration [s] for people: "42 s", "17 min", "3.5 h", "2.1 d"; "-" when unknown."""
    if s is None or not math.isfinite(s):
        return "-"
    if s < 90:
        return f"{s:.0f} s"
    if s < 5400:
        return f"{s / 60:.0f} min"
    if s < 172800:
        return f"{s / 3600:.1f} h"
    return f"{s / 86400:.1f} d"


def progress_console(quiet: bool = False, console=None, force: bool = False):
    """The rich Console that progress draws on, or None for none: ``console`` when given, else
    one on stderr when stderr is a terminal (or ``force``); None when ``quiet``."""
    if quiet:
        return None
    if console is None and (force or sys.stderr.isatty()):
        from rich.console import Console

        console = Console(stderr=True)
    return console


def format_bytes(b: float) -> str:
    """A size [bytes] for people: "512 B", "1.5 kB", "3.2 MB", ... (powers of 1000)."""
    for unit in ("B", "kB", "MB", "GB", "TB"):
        if b < 1000 or unit == "TB":
            return f"{b:.0f} {unit}" if unit == "B" else f"{b:.1f} {unit}"
        b /= 1000.0
    return ""


class Bar:
    """A task on a rich progress display (what :func:`progress_bar` yields)."""

    def __init__(self, progress=None, task=None):
        self._progress, self._task = progress, task

    def advance(self, n: float = 1) -> None:
        """Count ``n`` more units done."""
        if self._progress is not None:
            self._progress.advance(self._task, n)

    def describe(self, description: str) -> None:
        """Change the text before the bar (what is being done now)."""
        if self._progress is not None:
            self._progress.update(self._task, description=description)


@contextlib.contextmanager
def progress_bar(description: str, total: float | None = None, quiet: bool = False, console=None, clock=None):
    """A progress bar over ``total`` units with the count, the elapsed time and the ETA; with
    ``total`` None, a spinner with the elapsed time. Yields a :class:`Bar`; draws nothing when
    :func:`progress_console` gives no console. clock: seconds, monotonic (default
    time.monotonic; tests give a fake one)."""
    console = progress_console(quiet, console)
    if console is None:
        yield Bar()
        return
    from rich.progress import (BarColumn, MofNCompleteColumn, Progress as RichProgress, SpinnerColumn, TextColumn,
                               TimeElapsedColumn, TimeRemainingColumn)

    columns = [SpinnerColumn(), TextColumn("{task.description}")]
    if total is not None:
        columns += [BarColumn(bar_width=28), MofNCompleteColumn()]
    columns += [TimeElapsedColumn()]
    if total is not None:
        columns += [TextColumn("ETA"), TimeRemainingColumn()]
    with RichProgress(*columns, console=console, transient=False, get_time=clock) as progress:
        yield Bar(progress, progress.add_task(description, total=total))


def track(items, description: str, total: int | None = None, quiet: bool = False, console=None, clock=None):
    """Iterate over ``items`` under a :func:`progress_bar` that counts them (``total``:
    default ``len(items)`` where it has one)."""
    if total is None and hasattr(items, "__len__"):
        total = len(items)
    with progress_bar(description, total, quiet=quiet, console=console, clock=clock) as bar:
        for item in items:
            yield item
            bar.advance()


class Progress:
    """A run's live progress line; a no-op when :func:`progress_console` gives no console
    (scripts get the log lines instead)."""

    def __init__(self, quiet: bool = False, force: bool = False, console=None):
        """console: the rich Console to draw on (default one on stderr; given: always enabled
        unless ``quiet``); force: draw on stderr even when it is not a terminal."""
        self._console = progress_console(quiet, console, force)
        self.enabled = self._console is not None
        self.quiet = quiet
        self._progress = None
        self._task = None

    def echo(self, message: str) -> None:
        """Print a log line above the progress bar (nothing when quiet)."""
        if self.quiet:
            return
        if self._console is not None:
            self._console.print(f"[dim]{message}[/dim]", highlight=False)
        else:
            print(message, file=sys.stderr, flush=True)

    def start(self, phase: str, total: float | None = None, completed: float = 0.0, note: str = "") -> None:
        """Begin a phase; ``total`` in the phase's own units (steps for shaking, seconds for
        settling; None: a spinner with the elapsed time); ``note`` is shown until the first
        :meth:`update` (:data:`COMPILING` for the first phase that steps)."""
        if not self.enabled:
            return
        from rich.progress import (BarColumn, Progress as RichProgress, SpinnerColumn, TextColumn, TimeElapsedColumn,
                                   TimeRemainingColumn)

        self.stop()
        self._progress = RichProgress(
            SpinnerColumn(),
            TextColumn("[bold]{task.fields[phase]:<6}[/bold]"),
            BarColumn(bar_width=28),
            TextColumn("t = {task.fields[t]:.4f} s"),
            TextColumn("{task.fields[rate]:>9} steps/s"),
            TextColumn("phi core = {task.fields[phi]}"),
            TimeElapsedColumn(),
            TextColumn("ETA"),
            TimeRemainingColumn(),
            TextColumn("{task.fields[note]}"),
            console=self._console,
            transient=False,
        )
        self._progress.start()
        self._task = self._progress.add_task(phase, total=total, completed=completed, phase=phase, t=0.0,
                                             rate="-", phi="-", note=note)

    def update(self, completed: float, t: float, rate: float | None = None, phi: float | None = None) -> None:
        if self._progress is None:
            return
        fields = {"t": t, "note": ""}
        if rate is not None:
            fields["rate"] = f"{rate:,.0f}"
        if phi is not None:  # the box-independent packing fraction (model.packing: none above 1)
            fields["phi"] = f"{phi:.4f}" if math.isfinite(phi) and phi <= 1 else "undefined"
        self._progress.update(self._task, completed=completed, **fields)

    def stop(self) -> None:
        if self._progress is not None:
            self._progress.stop()
            self._progress = None
            self._task = None
