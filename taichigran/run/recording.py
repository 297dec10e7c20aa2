"""A run driven from outside: the record of a Simulation that someone else steps (the sandbox).

:class:`LiveRun` is a :class:`~taichigran.run.runner.Run` whose loop belongs to the caller. It
starts at shaking step 0 of a Simulation the caller prepared (inserted, settled, shaking just
started), writes the run directory as ``taichigran run`` does at that point (config.toml,
hooks/, trajectory.h5 with step 0, checkpoint.h5), and then records whatever the caller's
:meth:`~LiveRun.advance` calls step through: the frames, observables, on-the-fly (r)MSD and
hooks at their trigger steps, exactly as the run loop would (any split of the steps gives the
same result, bitwise). :meth:`~LiveRun.save_as` writes a checkpoint and copies the directory:
``taichigran resume`` then continues it headless, bitwise as if the caller had gone on.

>>> protocol.start_shaking(sim)
>>> record = LiveRun.start(sim, "/tmp/record", hooks=hooks)
>>> record.advance(5000)                 # up to 5000 steps, acting at every event on the way
>>> record.save_as("runs/tried")         # taichigran resume runs/tried
>>> record.close()                       # the files; the Simulation stays the caller's
"""

from __future__ import annotations

import os
import shutil
import time

from ..errors import InputError
from .directory import check_output_dir, prepare_output_dir, record_code
from .plan import Plan
from ..ui import Progress
from .runner import Run
from .user_code import UserCode

#: what :meth:`LiveRun.save_as` copies from the record's directory (those that exist)
RUN_FILES = ("config.toml", "trajectory.h5", "checkpoint.h5", "log.txt", "hooks", "initial_state.json")


class LiveRun(Run):
    """The record of a Simulation stepped by its caller (see the module docstring). Attributes
    as :class:`~taichigran.run.runner.Run` (``cfg``, ``plan``, ``sim``, ``directory``, ``msd``
    the on-the-fly (r)MSD accumulator or None, ``operations``); the caller may replace ``sim``
    (same particles, same shaking clock: e.g. another motion kind carried over through a
    checkpoint) and ``cfg`` (the settings now: the next checkpoint stores them) between calls."""

    @classmethod
    def start(cls, sim, directory, *, hooks=None, overwrite: bool = True) -> "LiveRun":
        """Record ``sim`` (shaking, at shaking step 0) into ``directory`` with its config
        (``sim.cfg``) and ``hooks`` (the :class:`~taichigran.scripting.hooks.Hooks` whose force
        terms the Simulation was built with; default: loaded from the config). InputError for a
        plan the config cannot make or a directory that cannot be written."""
        if not sim.shaking or sim.shaking_steps != 0:
            raise InputError("a live run starts at shaking step 0 (call protocol.start_shaking first)")
        from ..scripting.hooks import load_hooks

        cfg = sim.cfg
        plan = Plan.from_config(cfg)
        hooks = hooks if hooks is not None else load_hooks(cfg)
        directory = os.path.abspath(os.fspath(directory))
        check_output_dir(directory, overwrite)
        lock = prepare_output_dir(directory, overwrite)
        try:
            with open(os.path.join(directory, "config.toml"), "w", encoding="utf-8") as fh:
                fh.write(cfg.to_toml())
            record_code(directory, hooks.records)
            run = cls(cfg, directory, plan, sim, quiet=True, progress=Progress(quiet=True))
        except BaseException:
            lock.release()
            raise
        run.lock = lock
        run.user_code = UserCode.from_hooks(hooks)
        run._fresh = False
        run._started = time.monotonic()
        run.log(f"live run: N = {sim.n}, dt = {plan.dt:g} s, shaking {cfg.shaking.duration:g} s = {plan.shake_steps} "
                f"steps, recorded from shaking step 0")
        run._begin_shaking()
        return run

    @property
    def step(self) -> int:
        """The shaking step recorded to (the end once :meth:`finish` wrote it, wherever the
        Simulation went on to)."""
        end = getattr(self, "_end_step", None)
        return int(self.sim.shaking_steps) if end is None else end

    @property
    def finished(self) -> bool:
        """The record reached shaking.duration, or a callback asked to stop."""
        return self.step >= self.plan.shake_steps or self._stop_request is not None

    @property
    def stop_request(self) -> str | None:
        """The reason a callback gave to stop (``ctx.stop``), or None."""
        return self._stop_request

    def advance(self, steps: int, deadline: float | None = None) -> int:
        """Step up to ``steps`` time steps, acting at every event step on the way (frames,
        observables, (r)MSD, hooks); fewer at the end of the record, when a callback asks to
        stop, or at the first event after ``deadline`` (a ``time.perf_counter()`` value: a
        caller that must come back in time). Returns the steps done."""
        start = step = self.step
        target = min(start + max(0, int(steps)), self.plan.shake_steps)
        while step < target and self._stop_request is None:
            nxt = min(self._next_event(step), target)
            self.sim.step(nxt - step)
            step = self.step
            self._events(step)
            if deadline is not None and time.perf_counter() > deadline:
                break
        return step - start

    def checkpoint(self) -> None:
        """Write checkpoint.h5 at the step reached (complete once :attr:`finished`), with ``cfg``;
        after :meth:`finish` the complete one stays (the Simulation may have gone on)."""
        if getattr(self, "_done", False):
            return
        if self._stop_request is not None:
            self._events(self.step, everything=True)  # as a run a callback stops: its last frame and observables
        self._checkpoint(complete=self.finished)

    def save_as(self, directory, *, overwrite: bool = False) -> str:
        """Checkpoint, then copy the record's files (:data:`RUN_FILES`) into ``directory``, a new
        run directory that ``taichigran resume`` continues. Returns its absolute path;
        InputError when it exists (unless ``overwrite``) or cannot be written."""
        directory = os.path.abspath(os.fspath(directory))
        if directory == self.directory:
            raise InputError(f"{directory} is the live record itself; save as another directory")
        check_output_dir(directory, overwrite)
        self.checkpoint()
        lock = prepare_output_dir(directory, overwrite)
        counts = self._writer_counts()
        self.writer.close()  # a closed file copies as a closed file (an open one reads as left by a killed writer)
        try:
            for name in RUN_FILES:
                source = os.path.join(self.directory, name)
                target = os.path.join(directory, name)
                if os.path.isdir(source):
                    shutil.copytree(source, target, dirs_exist_ok=True)
                elif os.path.isfile(source):
                    shutil.copyfile(source, target)
        finally:
            lock.release()
            self._reopen(counts)
        return directory

    def _reopen(self, counts: dict) -> None:
        """Open trajectory.h5 again where it was and hand it to the operations that write to it."""
        from ..io.h5md import TrajectoryWriter

        self.writer = TrajectoryWriter.open_existing(
            self.trajectory_path, frames=counts["frames"], observables=counts["observables"],
            user_observables=counts.get("user_observables", {}))
        for op in self.operations:
            if hasattr(op, "writer"):
                op.writer = self.writer

    def finish(self) -> None:
        """At the end of the record: the complete checkpoint and the last line of log.txt."""
        self.checkpoint()
        self._done = True
        self._end_step = int(self.sim.shaking_steps)
        self.log(f"done: shaking step {self.step} (t = {self.step * self.plan.dt:.6g} s)"
                 + (f", stopped by a callback: {self._stop_request}" if self._stop_request else ""))

    def close(self) -> None:
        """Close trajectory.h5 and log.txt and release the directory (the Simulation is left open)."""
        if self.writer is not None:
            self.writer.close()
            self.writer = None
        self.log.close()
        if self.lock is not None:
            self.lock.release()
            self.lock = None
