"""The sweep directory on disk, and the state of each member in it.

::

    SWEEP_DIR/
      sweep.toml              the sweep file as given (to reproduce the sweep)
      sweep.json              the expansion: every member's name, family, parameters, source,
                              directory and cost estimate (read by --status and the analysis)
      MEMBER/                 one run directory per member (taichigran.run's files, plus:)
        member.toml           the member's resolved config (base preset + its overrides)
        status.json           what the member process last reported: state (running, done,
                              failed, interrupted), phase, simulated time, message, exit code
        member.log            the member process's output, one block per attempt
        .member.lock          held (flock) by the member process while it runs

A member is ``done`` when its status says so, ``failed`` likewise (a re-run tries it again),
``running`` while its lock is held, ``resumable`` when it has a checkpoint, else ``new``.
"""

from __future__ import annotations

import json
import os
import time

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10
    import tomli as tomllib

from ..errors import ExitCode, InputError
from ..io.files import written

RECORD = "sweep.json"
SWEEP_COPY = "sweep.toml"
MEMBER_CONFIG = "member.toml"
STATUS = "status.json"
MEMBER_LOG = "member.log"
LOCK = ".member.lock"
CHECKPOINT = "checkpoint.h5"
#: keys a member's config may change between invocations without being another run
RUNTIME_KEYS = (("run", "threads"),)


# ---- the sweep record --------------------------------------------------------------------------
def write_record(sweep, estimates: dict) -> None:
    """sweep.toml and sweep.json of an expanded sweep; ``estimates``: name -> {settle, shake} [s]."""
    os.makedirs(sweep.out_dir, exist_ok=True)
    record = {
        "version": 1,
        "sweep_file": sweep.path,
        "description": sweep.description,
        "members": [{"name": m.name, "family": m.family, "parameters": m.parameters, "source": m.source,
                     "directory": member_dir(sweep.out_dir, m.name), "error": m.error,
                     "estimate": estimates.get(m.name)} for m in sweep.members],
    }
    _write_text(os.path.join(sweep.out_dir, SWEEP_COPY), sweep.text)
    _write_text(os.path.join(sweep.out_dir, RECORD), json.dumps(record, indent=1))


def read_record(sweep_dir) -> dict:
    """The sweep.json of a sweep directory; InputError when it is none."""
    path = os.path.join(os.fspath(sweep_dir), RECORD)
    if not os.path.isdir(sweep_dir):
        raise InputError(f"sweep directory not found: {sweep_dir}")
    try:
        with open(path, encoding="utf-8") as fh:
            record = json.load(fh)
    except FileNotFoundError:
        raise InputError(f"{sweep_dir} is not a sweep directory (no {RECORD})") from None
    except (OSError, ValueError) as exc:
        raise InputError(f"{path} is unreadable: {exc}") from None
    for m in record.get("members", []):  # the directory may have moved since
        m["directory"] = member_dir(sweep_dir, m["name"])
    return record


def is_sweep_dir(path) -> bool:
    return os.path.isfile(os.path.join(os.fspath(path), RECORD))


def member_dir(sweep_dir, name: str) -> str:
    return os.path.join(os.path.abspath(os.fspath(sweep_dir)), name)


# ---- a member's status ---------------------------------------------------------------------------
def read_status(directory) -> dict:
    """status.json of a member ({} when absent or unreadable: it is rewritten atomically, so
    unreadable means written by something else)."""
    try:
        with open(os.path.join(directory, STATUS), encoding="utf-8") as fh:
            data = json.load(fh)
        return data if isinstance(data, dict) else {}
    except (OSError, ValueError):
        return {}


def write_status(directory, replace: bool = False, **fields) -> dict:
    """Update status.json (atomically) with ``fields``, over the previous content unless ``replace``."""
    data = {} if replace else read_status(directory)
    data.update(fields)
    data["updated"] = time.time()
    _write_text(os.path.join(directory, STATUS), json.dumps(data))
    return data


def _write_text(path: str, text: str) -> None:
    with written(path) as tmp:  # a full disk leaves the previous file, and no temporary one
        with open(tmp, "w", encoding="utf-8") as fh:
            fh.write(text)


class MemberLock:
    """The member's lock file, held with ``flock`` by the process that runs it; the kernel drops it
    when that process ends, however it ends. (No ``flock``: every acquire succeeds.)"""

    def __init__(self, directory):
        self.path = os.path.join(directory, LOCK)
        self._fd = None

    def acquire(self, timeout: float = 0.0, poll: float = 0.25) -> bool:
        """Take the lock, waiting up to ``timeout`` seconds; False when another process holds it."""
        try:
            import fcntl
        except ImportError:
            return True
        fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
        deadline = time.monotonic() + timeout
        while True:
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
                self._fd = fd
                return True
            except BlockingIOError:
                if time.monotonic() >= deadline:
                    os.close(fd)
                    return False
                time.sleep(poll)
            except OSError:  # a file system without flock: unguarded
                os.close(fd)
                return True

    def release(self) -> None:
        if self._fd is not None:
            os.close(self._fd)
            self._fd = None


def lock_held(directory) -> bool:
    """Whether a process is running the member now."""
    if not os.path.exists(os.path.join(directory, LOCK)):
        return False
    lock = MemberLock(directory)
    free = lock.acquire(timeout=0.0)
    lock.release()
    return not free


def member_state(directory) -> str:
    """done, failed, running, resumable or new (see the module docstring)."""
    if not os.path.isdir(directory):
        return "new"
    state = read_status(directory).get("state")
    if state in ("done", "failed"):
        return state
    if lock_held(directory):
        return "running"
    if os.path.exists(os.path.join(directory, CHECKPOINT)):
        return "resumable"
    return "new"


# ---- preparing a member --------------------------------------------------------------------------
def prepare_member(member, sweep_dir) -> str:
    """Make the member's directory ready to run and return its state: write member.toml (or the
    error of an invalid member), keep a finished member untouched, retry a failed one, and
    restart a member whose parameters changed since it started (its checkpoint would continue
    the old run). A done member whose parameters changed is reported failed, not re-run."""
    directory = member_dir(sweep_dir, member.name)
    os.makedirs(directory, exist_ok=True)
    if member.error is not None:
        with open(os.path.join(directory, MEMBER_LOG), "a", encoding="utf-8") as fh:
            fh.write(f"taichigran: error: {member.error}\n")
        write_status(directory, replace=True, state="failed", exit_code=ExitCode.INPUT, message=member.error)
        return "failed"
    state = member_state(directory)
    new_toml = member.config.to_toml()
    path = os.path.join(directory, MEMBER_CONFIG)
    old_toml = open(path, encoding="utf-8").read() if os.path.exists(path) else None
    changed = old_toml is not None and not same_run(old_toml, new_toml)
    if state == "running":
        return state
    if state == "done":
        if changed:
            message = (f"{directory} holds a finished run of other parameters than the sweep file now gives; "
                       "remove the directory to run it again")
            write_status(directory, state="failed", exit_code=ExitCode.INPUT, message=message)
            return "failed"
        return state
    if changed and os.path.exists(os.path.join(directory, CHECKPOINT)):
        os.remove(os.path.join(directory, CHECKPOINT))  # the old run's state: start the new one afresh
        state = "new"
    if old_toml != new_toml:
        _write_text(path, new_toml)
    if state == "failed":
        os.remove(os.path.join(directory, STATUS))
        state = "resumable" if os.path.exists(os.path.join(directory, CHECKPOINT)) else "new"
    return state


def same_run(toml_a: str, toml_b: str) -> bool:
    """Whether two resolved configs describe the same run (they may differ in RUNTIME_KEYS)."""
    a, b = tomllib.loads(toml_a), tomllib.loads(toml_b)
    for section, key in RUNTIME_KEYS:
        a.get(section, {}).pop(key, None)
        b.get(section, {}).pop(key, None)
    return a == b
