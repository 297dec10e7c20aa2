"""What a run tells its user while it runs: a rich progress line and ``log.txt``.

The progress line (on stderr) shows the phase (insert, settle, shake), the simulated time, the
steps per second, the live packing fraction (centres' definition) and the ETA. ``quiet`` turns
it off; ``log.txt`` in the run directory is always written.
"""

from __future__ import annotations

import math
import sys
import time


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


class RunLog:
    """Append timestamped lines to ``log.txt`` (flushed at once) and optionally echo them."""

    def __init__(self, path, echo=None):
        self.path = path
        self._fh = open(path, "a", encoding="utf-8")
        self._echo = echo

    def __call__(self, message: str) -> None:
        stamp = time.strftime("%Y-%m-%d %H:%M:%S")
        self._fh.write(f"[{stamp}] {message}\n")
        self._fh.flush()
        if self._echo is not None:
            self._echo(message)

    def close(self):
        if not self._fh.closed:
            self._fh.close()


class Progress:
    """Live progress display; a no-op when ``quiet`` or when stderr is not a terminal and
    ``force`` is False (scripts get the log lines instead)."""

    def __init__(self, quiet: bool = False, force: bool = False, console=None):
        """console: the rich Console to draw on (default one on stderr; given: always enabled
        unless ``quiet``)."""
        self.enabled = not quiet and (force or console is not None or sys.stderr.isatty())
        self.quiet = quiet
        self._progress = None
        self._task = None
        self._console = console
        if self.enabled and console is None:
            from rich.console import Console

            self._console = Console(stderr=True)

    def echo(self, message: str) -> None:
        """Print a log line above the progress bar (nothing when quiet)."""
        if self.quiet:
            return
        if self._console is not None:
            self._console.print(f"[dim]{message}[/dim]", highlight=False)
        else:
            print(message, file=sys.stderr, flush=True)

    def start(self, phase: str, total: float | None = None, completed: float = 0.0) -> None:
        """Begin a phase; ``total`` in the phase's own units (steps for shaking, seconds for settling)."""
        if not self.enabled:
            return
        from rich.progress import BarColumn, Progress as RichProgress, TextColumn, TimeRemainingColumn

        self.stop()
        self._progress = RichProgress(
            TextColumn("[bold]{task.fields[phase]:<6}[/bold]"),
            BarColumn(bar_width=28),
            TextColumn("t = {task.fields[t]:.4f} s"),
            TextColumn("{task.fields[rate]:>9} steps/s"),
            TextColumn("phi = {task.fields[phi]}"),
            TextColumn("ETA"),
            TimeRemainingColumn(),
            console=self._console,
            transient=False,
        )
        self._progress.start()
        self._task = self._progress.add_task(phase, total=total, completed=completed, phase=phase, t=0.0,
                                             rate="-", phi="-")

    def update(self, completed: float, t: float, rate: float | None = None, phi: float | None = None) -> None:
        if self._progress is None:
            return
        fields = {"t": t}
        if rate is not None:
            fields["rate"] = f"{rate:,.0f}"
        if phi is not None:
            fields["phi"] = f"{phi:.4f}"
        self._progress.update(self._task, completed=completed, **fields)

    def stop(self) -> None:
        if self._progress is not None:
            self._progress.stop()
            self._progress = None
            self._task = None
