"""Running a sweep's members on a Dask cluster: skip the complete ones, resume the interrupted
ones, keep a failure to its member.

Each member is one Dask task, :func:`run_member_task`, that runs the member process
(:mod:`.member`) as a subprocess; a member that depends on another gets that member's task as
an argument, so Dask starts it after its source and passes the source's result. A task returns a
result dict and never raises for a failed member: one failure (bad parameters, a blow-up, a
process killed more than MEMBER_RETRIES times) does not stop the others. A member process killed
by a signal (the OOM killer, a kill -9) is started again and resumes from its checkpoint; a lost
worker makes Dask run the task elsewhere, where it does the same.
"""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time
import uuid
from dataclasses import dataclass, field

from ..errors import ExitCode
from . import layout

#: how many times a member process killed by a signal is started again (it resumes)
MEMBER_RETRIES = 2
FINAL_STATES = ("done", "failed", "interrupted")


def result_of(name: str, directory: str, state: str | None = None, **extra) -> dict:
    """A member's result: name, state, exit code, one-line message, log path (from status.json)."""
    status = layout.read_status(directory)
    return {"name": name, "directory": directory, "state": state or status.get("state", "failed"),
            "exit_code": status.get("exit_code"), "message": status.get("message", ""),
            "log": os.path.join(directory, layout.MEMBER_LOG), **extra}


def run_member_task(directory: str, name: str, source: dict | None = None) -> dict:
    """The Dask task of one member (runs on a worker): the member process, again after a kill."""
    if source is not None and source.get("state") != "done":
        message = f"its source member {source['name']} did not finish ({source.get('state')})"
        layout.write_status(directory, replace=True, state="failed", exit_code=ExitCode.INPUT, message=message)
        return result_of(name, directory)
    log = os.path.join(directory, layout.MEMBER_LOG)
    cmd = [sys.executable, "-m", "taichigran.sweep.member", directory]
    rc = None
    for attempt in range(MEMBER_RETRIES + 1):
        with open(log, "a", encoding="utf-8") as fh:
            fh.write(f"--- {time.strftime('%Y-%m-%d %H:%M:%S')} attempt {attempt + 1} on {socket.gethostname()}: "
                     f"{' '.join(cmd)}\n")
            fh.flush()
            rc = subprocess.run(cmd, stdout=fh, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL).returncode
            if rc >= 0:
                break
            fh.write(f"--- the member process was killed by {_signal_name(-rc)}\n")
    status = layout.read_status(directory)
    if rc < 0:
        message = f"the member process was killed by {_signal_name(-rc)} {MEMBER_RETRIES + 1} times"
        layout.write_status(directory, state="failed", exit_code=rc, message=message)
    elif status.get("state") not in FINAL_STATES:  # it ended without saying how (a crash in Python)
        layout.write_status(directory, state="failed", exit_code=rc, message=_last_line(log) or f"exit code {rc}")
    return result_of(name, directory)


def _signal_name(number: int) -> str:
    try:
        return signal.Signals(number).name
    except ValueError:
        return f"signal {number}"


def _last_line(path: str) -> str:
    try:
        with open(path, encoding="utf-8", errors="replace") as fh:
            lines = [line.strip() for line in fh if line.strip() and not line.startswith("---")]
    except OSError:
        return ""
    return lines[-1] if lines else ""


@dataclass
class SweepOutcome:
    """The results of a sweep invocation: name -> result dict (see :func:`result_of`), with
    ``skipped`` True for members that were complete before it started."""

    results: dict = field(default_factory=dict)
    interrupted: bool = False

    def count(self, state: str) -> int:
        return sum(1 for r in self.results.values() if r["state"] == state)

    @property
    def failed(self) -> list:
        return [r for r in self.results.values() if r["state"] == "failed"]

    @property
    def exit_code(self) -> int:
        if self.failed:
            return ExitCode.FAILED
        if self.interrupted or self.count("interrupted") or len(self.results) != self.count("done"):
            return ExitCode.INTERRUPTED
        return ExitCode.OK


def prepare(sweep) -> dict:
    """Write the sweep record and every member's directory; name -> state before running
    (:func:`~taichigran.sweep.layout.prepare_member`)."""
    from .status import estimate

    layout.write_record(sweep, {m.name: estimate(m.config) for m in sweep.members if m.config is not None})
    return {m.name: layout.prepare_member(m, sweep.out_dir) for m in sweep.members}


def finished_before(sweep, states: dict) -> SweepOutcome:
    """The outcome so far: the members that are done (skipped) or failed at preparation."""
    out = SweepOutcome()
    for m in sweep.members:
        if states[m.name] in ("done", "failed"):
            out.results[m.name] = result_of(m.name, layout.member_dir(sweep.out_dir, m.name), skipped=True)
    return out


def submit(sweep, states: dict, client, resources=None) -> dict:
    """Submit the members still to do, in dependency order; name -> Future."""
    futures = {}
    token = uuid.uuid4().hex[:8]
    for m in sweep.members:
        if states[m.name] in ("done", "failed"):
            continue
        directory = layout.member_dir(sweep.out_dir, m.name)
        source = None
        if m.source is not None:
            source = futures.get(m.source) or result_of(m.source, layout.member_dir(sweep.out_dir, m.source))
        futures[m.name] = client.submit(run_member_task, directory, m.name, source, key=f"{m.name}-{token}",
                                        pure=False, resources=resources)
    return futures


def collect(sweep, futures: dict, outcome: SweepOutcome, on_result=None, on_tick=None, tick: float = 1.0) -> SweepOutcome:
    """Wait for the futures; ``on_result(result)`` for each member as it ends, ``on_tick()`` every
    ``tick`` seconds (the live view). A task that Dask itself gave up on (KilledWorker: its
    worker died too often) is a failed member."""
    pending = dict(futures)
    while pending:
        for name, fut in list(pending.items()):
            if not fut.done():
                continue
            directory = layout.member_dir(sweep.out_dir, name)
            try:
                result = fut.result()
            except Exception as exc:  # noqa: BLE001 - anything Dask raises ends this member only
                message = f"the Dask task failed: {type(exc).__name__}: {' '.join(str(exc).split())}"
                layout.write_status(directory, state="failed", exit_code=None, message=message)
                result = result_of(name, directory)
            outcome.results[name] = result
            del pending[name]
            if on_result is not None:
                on_result(result)
        if on_tick is not None:
            on_tick()
        if pending:
            time.sleep(tick)
    return outcome
