"""A run's ``log.txt``: timestamped lines, flushed at once, optionally echoed (above the progress
line of :class:`taichigran.ui.Progress`)."""

from __future__ import annotations

import time


class RunLog:
    """Append timestamped lines to ``log.txt`` (flushed at once) and optionally echo them. A
    line the disk has no room for is dropped (it is still echoed): the log never stops a run."""

    def __init__(self, path, echo=None):
        self.path = path
        self._fh = open(path, "a", encoding="utf-8")
        self._echo = echo

    def __call__(self, message: str) -> None:
        stamp = time.strftime("%Y-%m-%d %H:%M:%S")
        try:
            self._fh.write(f"[{stamp}] {message}\n")
            self._fh.flush()
        except OSError:
            pass
        if self._echo is not None:
            self._echo(message)

    def close(self):
        if not self._fh.closed:
            try:
                self._fh.close()
            except OSError:  # the buffered end of a line the disk has no room for
                pass
