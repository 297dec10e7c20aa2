"""The process that runs one member: ``python -m taichigran.sweep.member MEMBER_DIR``.

It holds the member's lock (waiting for a previous process of the same member to let go: one
whose Dask worker died is stopping and writing its checkpoint), then continues the run from its
checkpoint (``Run.resume``) or starts it from ``member.toml`` (``Run.create``), and reports its
progress and its end in ``status.json`` (:mod:`.layout`). It asks the kernel to send it SIGTERM
when its parent (the Dask worker) dies, so a lost worker leaves a checkpoint, not a stray run.

Exit codes as ``taichigran run``: 0 done (or already complete), 2 bad input (one line on stderr),
3 the simulation failed, 130 interrupted (checkpoint written).
"""

from __future__ import annotations

import os
import signal
import sys
import time

from ..errors import REPORTED, ExitCode, exit_status
from . import layout

#: seconds to wait for an earlier process of the same member to end
LOCK_TIMEOUT = 600.0
#: seconds between two progress writes to status.json
REPORT_EVERY = 1.0


class StatusProgress:
    """The run's progress object (the interface of :class:`taichigran.ui.Progress`),
    writing phase, simulated time [s], steps/s and the packing fraction to status.json; log lines
    go to stdout (the member's log)."""

    def __init__(self, directory: str, duration: float):
        self.directory = directory
        self.duration = duration
        self.enabled = True
        self.quiet = True
        self._phase, self._total, self._last = None, None, 0.0

    def echo(self, message: str) -> None:
        print(message, flush=True)

    def start(self, phase: str, total=None, completed: float = 0.0, note: str = "") -> None:
        """``note`` (a display hint) is not written."""
        self._phase, self._total = phase, total
        self._report(completed=completed, t=0.0 if phase != "shake" else None, force=True)

    def update(self, completed: float, t: float, rate=None, phi=None) -> None:
        self._report(completed=completed, t=t, rate=rate, phi=phi)

    def stop(self) -> None:
        pass

    def _report(self, force: bool = False, **fields) -> None:
        now = time.monotonic()
        if not force and now - self._last < REPORT_EVERY:
            return
        self._last = now
        fields = {k: v for k, v in fields.items() if v is not None}
        try:
            layout.write_status(self.directory, state="running", pid=os.getpid(), phase=self._phase, total=self._total,
                                duration=self.duration, **fields)
        except OSError:
            pass  # a full disk: the progress report waits, the run's own writes say what stops it


def run_member(directory: str) -> int:
    """Run (or continue) the member in ``directory``; returns the exit code."""
    from ..config import load_preset
    from ..run.runner import Run

    if layout.read_status(directory).get("state") == "done":
        return ExitCode.OK
    started = time.monotonic()
    try:
        if os.path.exists(os.path.join(directory, layout.CHECKPOINT)):
            progress = StatusProgress(directory, duration=float("nan"))
            run = Run.resume(directory, quiet=True, progress=progress)
        else:
            cfg = load_preset(os.path.join(directory, layout.MEMBER_CONFIG))
            progress = StatusProgress(directory, duration=cfg.shaking.duration)
            run = Run.create(cfg, directory, overwrite=True, quiet=True, progress=progress)
        progress.duration = run.cfg.shaking.duration
        result = run.execute()
    except REPORTED as exc:  # the command's error map (errors.exit_status)
        code, message = exit_status(exc)
        if code == ExitCode.INTERRUPTED:
            layout.write_status(directory, state="interrupted", exit_code=code, message=message)
            return code
        return _failed(directory, code, message)
    wall = time.monotonic() - started
    if result.status == "interrupted":
        layout.write_status(directory, state="interrupted", exit_code=ExitCode.INTERRUPTED, message=result.message)
        print(f"taichigran: {result.message}", file=sys.stderr)
        return ExitCode.INTERRUPTED
    t = run.cfg.shaking.duration
    layout.write_status(directory, state="done", exit_code=ExitCode.OK, message=result.message, phase="shake", t=t,
                        wall_time=wall)
    print(f"taichigran: {result.message} [{result.directory}]", file=sys.stderr)
    return ExitCode.OK


def _failed(directory: str, code: int, message: str) -> int:
    print(f"taichigran: {message}", file=sys.stderr)
    try:
        layout.write_status(directory, state="failed", exit_code=code, message=message)
    except OSError:
        pass  # a full disk: the sweep reads the exit code and the line above in the member's log
    return code


def _die_with_parent() -> None:
    """SIGTERM this process when its parent dies (Linux prctl PR_SET_PDEATHSIG; elsewhere nothing)."""
    if not sys.platform.startswith("linux"):
        return
    try:
        import ctypes

        ulong = ctypes.c_ulong
        ctypes.CDLL(None, use_errno=True).prctl(1, ulong(int(signal.SIGTERM)), ulong(0), ulong(0), ulong(0))
    except (OSError, AttributeError):
        pass


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if len(argv) != 1:
        print("usage: python -m taichigran.sweep.member MEMBER_DIR", file=sys.stderr)
        return ExitCode.INPUT
    directory = os.path.abspath(argv[0])
    if not os.path.isfile(os.path.join(directory, layout.MEMBER_CONFIG)):
        print(f"taichigran: error: {directory} is not a sweep member (no {layout.MEMBER_CONFIG})", file=sys.stderr)
        return ExitCode.INPUT
    _die_with_parent()
    os.environ.setdefault("ENABLE_TAICHI_HEADER_PRINT", "False")
    lock = layout.MemberLock(directory)
    if not lock.acquire(timeout=LOCK_TIMEOUT):
        return _failed(directory, ExitCode.INPUT, f"error: {directory} is still in use by another process after "
                                              f"{LOCK_TIMEOUT:g} s")
    try:
        return run_member(directory)
    finally:
        lock.release()


if __name__ == "__main__":
    sys.exit(main())
