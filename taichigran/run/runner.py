"""The preset-driven run: phases, the event loop, checkpoints, signals, resume.

A run is the engine plus operations scheduled by triggers (:mod:`taichigran.run.operations`):
frames, observables and the (r)MSD accumulator. The loop advances ``sim.step(k)`` straight to the
next event step of any operation (or the next point of a fixed chunk grid, where it looks at
the wall clock: progress, periodic checkpoints, signals), so there is no Python per time step.

Phases: ``insert`` (random placement) and ``settle`` (sediment until at rest), or ``initial.from``
a saved run; then ``shake`` for shaking.duration. The shaking clock (``sim.shaking_steps``) is the
step axis of everything written.

>>> run = Run.create(cfg, "runs/quick")          # checks everything before touching the directory
>>> result = run.execute()                       # RunResult(status="done", ...)
>>> Run.resume("runs/quick").execute()           # after an interruption: bitwise the same result

User code (:mod:`taichigran.scripting.hooks`): the preset's ``[hooks]`` are loaded and checked
in :meth:`Run.create` before anything is written (force hooks are compiled into the engine, the
observables and callbacks become operations), their files are copied into ``RUN/hooks/`` with
their sha256, which the checkpoint keeps: :meth:`Run.resume` refuses a changed file unless
``allow_changed_code``. From Python, :meth:`Run.add_observable` and :meth:`Run.add_callback` add
more before :meth:`Run.execute` (on a resumed run, add them again: an observable's record goes
on). A callback may end the run cleanly (``ctx.stop()``: status
``done``, the last frame, observables and a checkpoint written); user code that raises or
returns NaN ends it as a SimulationError naming the hook and the step (the CLI exits 3; the data
written so far and the last checkpoint stay).

Faults: SIGINT/SIGTERM during shaking write a checkpoint, close the files and end with status
``interrupted`` (the CLI exits 130); during insertion/settling there is no consistent state to
save, so the run ends at once without a checkpoint. A blow-up (the engine's SimulationError:
NaN or a particle outside the container, naming the step and particle) closes the files, keeps the
last good checkpoint and propagates.
"""

from __future__ import annotations

import contextlib
import json
import os
import signal
import threading
import time
from dataclasses import dataclass

import numpy as np

from .. import __version__
from ..model.packing import REPORT_ORDER, report_text
from ..config import Config, config_from_toml
from ..errors import ExitCode, InputError, SimulationError, WriteError
from .directory import RunDirectoryLock, check_output_dir, load_run_config, prepare_output_dir, record_code
from .plan import Plan, record_throughput
from .operations import HookError, RecordObservable, RunCallback
from ..ui import COMPILING, Progress
from .log import RunLog
from .user_code import UserCode
from ..model.shaking import describe as describe_motion



@dataclass
class RunResult:
    """How :meth:`Run.execute` ended: status ``done``, ``interrupted`` or ``complete`` (nothing
    left to do), the run directory, the shaking step reached, and a one-line message."""

    status: str
    directory: str
    step: int
    message: str

    @property
    def exit_code(self) -> int:
        return ExitCode.INTERRUPTED if self.status == "interrupted" else ExitCode.OK


# ---- the run ----------------------------------------------------------------------------------------
class Run:
    """One preset-driven run in one directory. Build it with :meth:`create` (a new run) or
    :meth:`resume` (continue from ``checkpoint.h5``), then call :meth:`execute`.

    Attributes after construction: ``cfg``, ``plan`` (:class:`~taichigran.run.plan.Plan`), ``sim``,
    ``directory``, ``operations`` (list; append your own objects with ``trigger`` and ``act(ctx)``).
    """

    def __init__(self, cfg: Config, directory: str, plan: Plan, sim, *, quiet: bool = False, progress=None):
        self.cfg = cfg
        self.directory = directory
        self.plan = plan
        self.sim = sim
        self.progress = progress if progress is not None else Progress(quiet=quiet)
        self.log = RunLog(os.path.join(directory, "log.txt"), echo=self.progress.echo)
        self.writer = None
        self.lock = None  # the RunDirectoryLock, held until execute() ends
        self.msd = None
        self.operations: list = []
        self._observables_op = None
        self._initial = None
        self._fresh = True
        self._signal = None
        self._last_checkpoint_step = None
        self._wall_spent = 0.0
        self.user_code = UserCode()  # the observables and callbacks of the hooks and of add_*
        self._stop_request = None

    @property
    def trajectory_path(self) -> str:
        return os.path.join(self.directory, "trajectory.h5")

    @property
    def checkpoint_path(self) -> str:
        return os.path.join(self.directory, "checkpoint.h5")

    # ---- construction ---------------------------------------------------------------------------------
    @classmethod
    def create(cls, cfg: Config, directory, *, overwrite: bool = False, quiet: bool = False, progress=None) -> "Run":
        """Check everything (schedule, time step, initial.from source, output directory), then
        create the simulation and the directory. Nothing is written or removed before every check
        has passed; InputError names the first problem."""
        from ..model import stability

        directory = os.path.abspath(os.fspath(directory))
        if cfg.initial.source:
            cfg = cfg.replace({"initial.from": os.path.abspath(os.path.expanduser(cfg.initial.source))})
        plan = Plan.from_config(cfg)
        plan.check_memory()
        stability.check_time_step(cfg)
        if not cfg.initial.source:
            stability.check_time_step(cfg.settling_config())  # settle.xmu / settle.wall_xmu
        from ..engine.simulation import Simulation
        from ..scripting.hooks import load_hooks

        hooks = load_hooks(cfg)  # imports and checks the user code
        # checks dt against the drawn particle sizes, loads the motion and gravity, compiles the force hooks
        sim = Simulation(cfg, extra_forces=hooks.extra_forces())
        initial = None
        try:
            if cfg.initial.source:
                from .initial import load_initial_state

                initial = load_initial_state(cfg, sim.motion)
            check_output_dir(directory, overwrite)
            lock = prepare_output_dir(directory, overwrite)
        except BaseException:
            sim.close()
            raise
        try:
            with open(os.path.join(directory, "config.toml"), "w", encoding="utf-8") as fh:
                fh.write(cfg.to_toml())
            if initial is not None:
                from .initial import INITIAL_STATE_FILE

                with open(os.path.join(directory, INITIAL_STATE_FILE), "w", encoding="utf-8") as fh:
                    json.dump(initial.record, fh, indent=2)
            record_code(directory, hooks.records)
            run = cls(cfg, directory, plan, sim, quiet=quiet, progress=progress)
            run.user_code = UserCode.from_hooks(hooks)
        except BaseException:
            lock.release()
            raise
        run.lock = lock
        run._initial = initial
        run._fresh = True
        return run

    @classmethod
    def resume(cls, directory, *, quiet: bool = False, progress=None, allow_changed_code: bool = False) -> "Run":
        """Continue the run in ``directory`` from its checkpoint, bitwise as if never stopped.
        InputError when the directory, its config, checkpoint or trajectory is missing or damaged,
        when another process is using the directory, or when a hook's file changed since the run
        started (its sha256 differs from the checkpoint's) unless ``allow_changed_code``."""
        directory = os.path.abspath(os.fspath(directory))
        if not os.path.isdir(directory):
            raise InputError(f"run directory not found: {directory}")
        lock = RunDirectoryLock(directory)
        try:
            run = cls._resume_locked(directory, quiet=quiet, progress=progress, allow_changed_code=allow_changed_code)
        except BaseException:
            lock.release()
            raise
        run.lock = lock
        return run

    @classmethod
    def _resume_locked(cls, directory, *, quiet, progress, allow_changed_code=False) -> "Run":
        from ..io.checkpoint import load_checkpoint
        from ..io.h5md import TrajectoryWriter

        if not os.path.exists(os.path.join(directory, "checkpoint.h5")):
            load_run_config(directory)  # a clearer message for a folder that is no run at all
            raise InputError(
                f"{directory} has no checkpoint: the run stopped before shaking began; start it again with --overwrite"
            )
        ck = load_checkpoint(os.path.join(directory, "checkpoint.h5"))
        cfg = config_from_toml(ck.config_toml, "the checkpoint's config")
        cfg.base_dir = str(ck.run.get("base_dir", ""))  # where the preset's user code was found
        plan = Plan.from_config(cfg)
        if not os.path.exists(os.path.join(directory, "trajectory.h5")):
            raise InputError(f"{directory} has a checkpoint but no trajectory.h5")
        from ..engine.simulation import Simulation
        from ..scripting.hooks import load_hooks

        user_code = UserCode.from_hooks(load_hooks(cfg))
        user_code.check_unchanged(ck.run.get("code_sha256", {}), directory, allow_changed_code)
        # the checkpoint's radii size the engine's grid (a sandbox's record may hold other spheres than the config draws)
        sim = Simulation(cfg, extra_forces=user_code.hooks.extra_forces(), radii=ck.state["radius"])
        run = cls(cfg, directory, plan, sim, quiet=quiet, progress=progress)
        run.user_code = user_code
        run._fresh = False
        run._complete = bool(ck.run.get("complete", False))
        run._wall_spent = float(ck.run.get("wall_time", 0.0))
        if run._complete:
            run._resume_step = int(ck.run["shake_step"])
            return run
        try:
            sim.set_checkpoint(ck.engine)
            if int(sim.shaking_steps) != int(ck.run["shake_step"]):
                raise InputError("the checkpoint's engine and run clocks disagree")
            run.writer = TrajectoryWriter.open_existing(
                run.trajectory_path, frames=int(ck.writers["frames"]), observables=int(ck.writers["observables"]),
                user_observables={k: int(v) for k, v in ck.writers.get("user_observables", {}).items()},
            )
            if run.writer.rebuilt:
                run.log(f"trajectory.h5 was {run.writer.rebuilt}: rebuilt (copied object by object) before resuming")
            run._build_operations(radius=ck.state["radius"])
            if run.msd is not None:
                if ck.msd is None:
                    raise InputError("the checkpoint holds no msd accumulator")
                run.msd.load_state_dict(ck.msd)
                per_particle = {
                    q: [(w, p, run.msd.per_particle[q][w, p]) for w in range(len(run.msd.waiting_steps))
                        for p in range(len(run.msd.per_particle_lag_steps))]
                    for q in run.msd.per_particle
                }
                run.writer.write_msd(run.msd.means, packing_fraction=run.msd.packing_fraction, per_particle=per_particle)
        except BaseException:
            if run.writer is not None:
                run.writer.close()
            run.log.close()
            raise
        run._last_checkpoint_step = int(ck.run["shake_step"])
        return run

    # ---- user code --------------------------------------------------------------------------------
    def add_observable(self, name: str, func, *, unit: str = "", every: float = 0.0, at=(), params=None) -> None:
        """Record ``func(ctx, **params)`` (a number or a fixed-shape array) as ``/observables/NAME``
        every ``every`` s of shaking (default output.observable_interval) and at the times ``at``
        (before :meth:`execute`; see :class:`~taichigran.run.operations.EventContext` for ``ctx``).
        A resumed run records only the observables it started with: add each of them again, with
        the same trigger, and its record goes on where the interruption left it."""
        if getattr(self, "_started", None) is not None:
            raise InputError(f"{name}: observables must be added before the run executes")
        if self.writer is None:
            self.user_code.add("observable", name, func, every=every, at=at, params=params, unit=unit)
            return
        recorded = self.writer.user_observables_written
        if name not in recorded:
            raise InputError(f"{name}: the run being resumed did not record this observable (it records "
                             f"{', '.join(sorted(recorded)) or 'none of its own'}); a resumed run can add back only those")
        self.user_code.add("observable", name, func, every=every, at=at, params=params, unit=unit)
        new = [op for op in self.user_code.operations(self.plan, self.cfg, self.writer)
               if isinstance(op, RecordObservable) and op.name == name]
        first_callback = next((k for k, op in enumerate(self.operations) if isinstance(op, RunCallback)),
                              len(self.operations))
        self.operations[first_callback:first_callback] = new  # observables act before the callbacks

    def add_callback(self, name: str, func, *, every: float = 0.0, at=(), params=None) -> None:
        """Call ``func(ctx, **params)`` every ``every`` s of shaking and at the times ``at`` [s]."""
        self.user_code.add("callback", name, func, every=every, at=at, params=params)
        if self.writer is not None:
            self.operations += self.user_code.operations(self.plan, self.cfg, self.writer)[-1:]

    def _log_dropped_observables(self) -> None:
        """A log line for each observable the resumed run recorded before but not now (one added
        from Python and not added again)."""
        active = {op.name for op in self.operations if isinstance(op, RecordObservable)}
        for name in sorted(set(self.writer.user_observables_written) - active):
            self.log(f"observable {name} is not recorded after the resume (add it again with Run.add_observable "
                     f"before execute)")

    def _build_operations(self, radius) -> None:
        from .msd import MSDAccumulator
        from .observables import packing_fraction_centers
        from .operations import AccumulateMSD, WriteFrames, WriteObservables

        p, o = self.plan, self.cfg.output
        self.operations = []
        if p.waiting_steps and p.shake_steps > 0:
            self.msd = MSDAccumulator(
                dt=p.dt, n_steps=p.shake_steps, waiting_steps=p.waiting_steps,
                lags_per_decade=o.msd_lags_per_decade, per_particle_lag_steps=p.per_particle_lag_steps,
                radius=radius, body_point_radius=o.body_point_radius, packing_fraction=packing_fraction_centers,
            )
            self.operations.append(AccumulateMSD(self.msd, self.writer))
        self.operations.append(WriteFrames(self.writer, p.frame_trigger()))
        self._observables_op = WriteObservables(self.writer, p.observable_trigger())
        self.operations.append(self._observables_op)
        self.operations += self.user_code.operations(p, self.cfg, self.writer)

    # ---- execution --------------------------------------------------------------------------------------
    def execute(self, stop_at_step: int | None = None) -> RunResult:
        """Run the remaining phases. ``stop_at_step``: stop (as if interrupted: checkpoint, close)
        at the first loop boundary at or after this shaking step (for tests and batch slicing).
        Raises SimulationError on a blow-up."""
        started = time.monotonic()
        self._started = started
        self.sim.worker_count.log = self.log  # the engine's changes of its CPU worker count, and why
        try:
            with self._signal_handlers():
                if not self._fresh and getattr(self, "_complete", False):
                    return RunResult("complete", self.directory, self._resume_step, "the run is already complete")
                try:
                    if self._fresh:
                        self._start()
                    else:
                        self.log(f"resuming at shaking step {self.sim.shaking_steps} (t = {self.sim.shaking_time:.6g} s)")
                        self._log_dropped_observables()
                    return self._shake(stop_at_step, started)
                except KeyboardInterrupt:
                    self.progress.stop()
                    where = "settling" if self.writer is None else "shaking"
                    kept = (f"the last checkpoint (shaking step {self._last_checkpoint_step}) is kept"
                            if self._last_checkpoint_step is not None else "no checkpoint was written yet")
                    self.log(f"interrupted during {where}: {kept}")
                    return RunResult("interrupted", self.directory, int(self.sim.shaking_steps), f"interrupted; {kept}")
                except WriteError as exc:  # a full disk: the data written so far and the last checkpoint stay
                    self.progress.stop()
                    raise SimulationError(self._write_failed(exc)) from None
                except SimulationError as exc:
                    self.progress.stop()
                    kept = (f"the last good checkpoint (shaking step {self._last_checkpoint_step}) is kept"
                            if self._last_checkpoint_step is not None else "no checkpoint was written")
                    where = (f"at shaking t = {self.sim.shaking_time:.6g} s" if self.writer is not None
                             else "before shaking (insertion or settling)")
                    forces = [] if isinstance(exc, HookError) else list(getattr(self.sim, "extra_force_names", []))
                    if forces:
                        exc = f"{exc} (with the force hooks {', '.join(forces)} in the step: check them first)"
                    msg = f"{where}: {exc}; {kept}"
                    self.log(f"simulation failed {msg}")
                    raise SimulationError(msg) from None
        finally:
            self.progress.stop()
            if self.writer is not None:
                self.writer.close()
            self.log.close()
            close = getattr(self.sim, "close", None)
            if close is not None:
                close()  # hand the engine's fields and compiled kernels back for reuse
            if self.lock is not None:
                self.lock.release()

    def _write_failed(self, exc: WriteError) -> str:
        """The one line of a run stopped by a file it could not write (also written to log.txt
        when there is room), for the SimulationError the CLI turns into exit 3."""
        if self.writer is not None:
            try:
                self.writer.close()  # the trajectory is closed valid and its space reserve given back
            except WriteError:
                pass  # it was the checkpoint that failed, and now the trajectory too: it is closed all the same
        where = f"at shaking t = {self.sim.shaking_time:.6g} s" if self.writer is not None else "before shaking"
        if self._last_checkpoint_step is not None:
            k = self._last_checkpoint_step
            kept = (f"the last good checkpoint (shaking step {k}, t = {k * self.plan.dt:.6g} s) is kept; once there is "
                    f"room again, continue with: taichigran resume {self.directory}")
        else:
            kept = "no checkpoint was written: once there is room again, start the run again with --overwrite"
        msg = f"{where}: cannot write {exc.filename} ({exc.strerror}); {kept}"
        self.log(f"stopped {msg}")
        return msg

    def _start(self) -> None:
        """Phases insert + settle (or initial.from), start of shaking, the events at step 0."""
        from ..engine import protocol
        from ..model import stability

        cfg, sim, plan = self.cfg, self.sim, self.plan
        limit = sim.stability_limit()
        self.log(f"taichigran {__version__}: N = {sim.n}, dt = {plan.dt:g} s (stability limit {limit:.3g} s, "
                 f"pair contact time {stability.contact_time(cfg):.3g} s), shaking {cfg.shaking.duration:g} s = "
                 f"{plan.shake_steps} steps, {describe_motion(cfg.shaking, sim.gamma)}, "
                 f"xmu = {cfg.contact.xmu:g} / wall {cfg.wall.xmu:g}")
        for note in plan.notes:
            self.log(f"note: {note}")
        if sim.device.get("quick_compile"):
            self.log("note: TAICHIGRAN_QUICK_COMPILE is set: kernels compiled without advanced optimization "
                     "(quicker to start, each step slower)")
        self.log(f"output: {self.directory}")
        if self._initial is None:
            self._prepare()
        else:
            s = self._initial
            sim.set_state(position=s.position, velocity=s.velocity, angular_velocity=s.angular_velocity,
                          radius=s.radius, orientation=s.orientation)
            self.log(f"initial.from: {s.description}")
        protocol.start_shaking(sim)
        self._begin_shaking()

    def _begin_shaking(self) -> None:
        """At shaking step 0: open trajectory.h5, build the operations, act at step 0, checkpoint."""
        from ..io.h5md import TrajectoryWriter

        cfg, sim, plan = self.cfg, self.sim, self.plan
        radius = sim.get_state()["radius"]
        shapes = self.user_code.observable_shapes(self._context(0), plan, cfg) if self.user_code.has_observables else {}
        self.writer = TrajectoryWriter(
            self.trajectory_path, radius=radius, mass=sim.get_state()["mass"], config=cfg,
            msd_layout=None if not (plan.waiting_steps and plan.shake_steps > 0) else self._msd_layout(radius),
            user_observables=shapes, code=[r.as_dict() for r in self.user_code.records],
        )
        self._build_operations(radius)
        self._events(0)
        self._checkpoint()

    def _prepare(self) -> None:
        """Insert and settle (docs/model.md, "Protocol"): in the run's Simulation, or, when
        settle.xmu / settle.wall_xmu change the friction, in a Simulation of the settling config
        whose final state (positions, velocities, spins, orientations) the run's one takes over."""
        from ..engine import protocol
        from ..engine.simulation import Simulation

        cfg, sim = self.cfg, self.sim
        settling = cfg.settling_config()
        other = settling is not cfg
        if other:
            self.log(f"settle: with xmu = {settling.contact.xmu:g} / wall {settling.wall.xmu:g} (settle.xmu, "
                     f"settle.wall_xmu), then shaking with xmu = {cfg.contact.xmu:g} / wall {cfg.wall.xmu:g}")
            sim = Simulation(settling, extra_forces=self.user_code.hooks.extra_forces())
        try:
            self.progress.start("insert", total=None)
            t0 = time.monotonic()
            protocol.insert_particles(sim)
            how = "in the whole box, overlaps relaxed" if cfg.settle.placement == "overlapping" else "without overlap"
            self.log(f"insert: {sim.n} particles placed {how} in {time.monotonic() - t0:.2f} s")
            if self._signal is not None:
                raise KeyboardInterrupt
            self.progress.start("settle", total=cfg.settle.time or cfg.settle.max_time, note=COMPILING)
            t0 = time.monotonic()

            def on_settle(t, ke):
                self.progress.update(t, t)
                if self._signal is not None:
                    raise KeyboardInterrupt  # no consistent state to checkpoint before shaking

            t_settle = protocol.settle(sim, progress=on_settle)
            ke = protocol.kinetic_energy_ratio(sim)
            if cfg.settle.time > 0:
                self.log(f"settle: shaking starts after settle.time = {t_settle:.4g} s simulated, kinetic energy "
                         f"{ke:.3g} m g d per particle ({time.monotonic() - t0:.1f} s wall)")
            else:
                self.log(f"settle: at rest after {t_settle:.4g} s simulated, kinetic energy {ke:.3g} m g d per "
                         f"particle ({time.monotonic() - t0:.1f} s wall)")
            if other:
                s = sim.get_state()
                self.sim.set_state(position=s["position"], velocity=s["velocity"], angular_velocity=s["angular_velocity"],
                                   radius=s["radius"], orientation=s["orientation"])
        finally:
            if other:
                sim.close()

    def _msd_layout(self, radius) -> dict:
        from .msd import MSDAccumulator

        p, o = self.plan, self.cfg.output
        return MSDAccumulator(
            dt=p.dt, n_steps=p.shake_steps, waiting_steps=p.waiting_steps, lags_per_decade=o.msd_lags_per_decade,
            per_particle_lag_steps=p.per_particle_lag_steps, radius=radius, body_point_radius=o.body_point_radius,
        ).layout()

    def _context(self, step: int):
        from .operations import EventContext

        latest = self._observables_op.latest if self._observables_op is not None else {}
        return EventContext(self.sim, step, self.sim.shaking_time, observables=latest, log=self.log)

    def _events(self, step: int, everything: bool = False) -> None:
        """The operations whose trigger fires at ``step`` (``everything``: and the frame and all
        observables, wherever their triggers are)."""
        from .operations import RecordObservable, WriteFrames, WriteObservables

        ctx = self._context(step)
        for op in self.operations:
            if everything:  # each of these skips a step it has already written
                if isinstance(op, (WriteFrames, WriteObservables, RecordObservable)):
                    op.act(ctx)
            elif op.trigger(step):
                op.act(ctx)
        if ctx.stop_reason is not None and self._stop_request is None:
            self._stop_request = ctx.stop_reason

    def _next_event(self, step: int) -> int:
        candidates = [self.plan.shake_steps, self.plan.chunk_trigger().next_after(step)]
        candidates += [op.trigger.next_after(step) for op in self.operations]
        return min(c for c in candidates if c is not None and c > step)

    def _shake(self, stop_at_step, started) -> RunResult:
        sim, plan = self.sim, self.plan
        end = plan.shake_steps
        step = int(sim.shaking_steps)
        first_steps = not self._fresh or self._initial is not None  # no settling compiled the kernels
        self.progress.start("shake", total=end, completed=step, note=COMPILING if first_steps else "")
        every = self.cfg.output.checkpoint_every
        t_phase = time.monotonic()
        last_ck = t_phase
        step_phase = step
        while step < end:
            if self._signal is not None or (stop_at_step is not None and step >= stop_at_step):
                return self._stop(step, started)
            nxt = min(self._next_event(step), end)
            sim.step(nxt - step)
            step = int(sim.shaking_steps)
            if step != nxt:
                raise SimulationError(f"the engine's shaking clock reads {step}, expected {nxt}")
            self._events(step)
            if self._stop_request is not None:
                return self._finish_early(step, started, t_phase, step_phase)
            now = time.monotonic()
            rate = (step - step_phase) / max(now - t_phase, 1e-9)
            phi = self._observables_op.latest.get("packing_fraction_core") if self._observables_op else None
            self.progress.update(step, sim.shaking_time, rate=rate, phi=phi)
            if step >= end:
                break
            if self._signal is not None or (stop_at_step is not None and step >= stop_at_step):
                continue  # checkpoint and stop at the top of the loop
            if every > 0 and now - last_ck >= every:
                self._checkpoint(started)
                last_ck = time.monotonic()
        wall = time.monotonic() - t_phase
        self._checkpoint(started, complete=True)
        record_throughput(self.cfg, step - step_phase, wall)
        self.progress.stop()
        msg = f"done: {plan.shake_steps} shaking steps ({self.cfg.shaking.duration:g} s simulated)"
        if step > step_phase:
            msg += f", {(step - step_phase) / max(wall, 1e-9):,.0f} steps/s"
        if self._observables_op and self._observables_op.latest:  # every definition, named, the box-independent first
            latest = self._observables_op.latest
            msg += "; final packing fraction: " + report_text(
                {d: latest[f"packing_fraction_{d}"] for d in REPORT_ORDER if f"packing_fraction_{d}" in latest})
        self.log(msg)
        return RunResult("done", self.directory, step, msg)

    def _finish_early(self, step: int, started: float, t_phase: float, step_phase: int) -> RunResult:
        """A callback asked to stop: the frame, observables and (r)MSD at this step, a complete checkpoint."""
        self._events(step, everything=True)
        self._checkpoint(started, complete=True)
        record_throughput(self.cfg, step - step_phase, time.monotonic() - t_phase)
        self.progress.stop()
        msg = f"done: stopped at shaking step {step} (t = {self.sim.shaking_time:.6g} s) by a callback: {self._stop_request}"
        self.log(msg)
        return RunResult("done", self.directory, step, msg)

    def _stop(self, step: int, started: float) -> RunResult:
        """Checkpoint at a loop boundary and end as interrupted (a signal, or stop_at_step)."""
        self._checkpoint(started)
        self.progress.stop()
        t = self.sim.shaking_time
        if self._signal is not None:
            name = signal.Signals(self._signal).name
            self.log(f"{name}: checkpoint written at shaking step {step} (t = {t:.6g} s); "
                     f"continue with: taichigran resume {self.directory}")
            return RunResult("interrupted", self.directory, step, f"interrupted by {name} at step {step}; checkpoint written")
        self.log(f"stopped at shaking step {step} as requested; checkpoint written")
        return RunResult("interrupted", self.directory, step, f"stopped at step {step}; checkpoint written")

    # ---- checkpoints and signals ----------------------------------------------------------------------------
    def _checkpoint(self, started: float | None = None, complete: bool = False) -> None:
        from ..io.checkpoint import Checkpoint, save_checkpoint

        sim = self.sim
        started = started if started is not None else getattr(self, "_started", time.monotonic())
        wall = self._wall_spent + (time.monotonic() - started)
        state = sim.get_state()
        ck = Checkpoint(
            engine=sim.get_checkpoint(),
            state={k: (np.asarray(v) if isinstance(v, np.ndarray) else v) for k, v in state.items()},
            run={"phase": "done" if complete else "shake", "shake_step": int(sim.shaking_steps),
                 "engine_step": int(sim.step_count), "complete": bool(complete), "wall_time": float(wall),
                 "version": __version__, "base_dir": self.cfg.base_dir},
            msd=self.msd.state_dict() if self.msd is not None else None,
            writers=self._writer_counts(),
            config_toml=self.cfg.to_toml(),
        )
        if self.user_code.sha256:
            ck.run["code_sha256"] = self.user_code.sha256
        self.writer.flush()
        save_checkpoint(self.checkpoint_path, ck)
        self._last_checkpoint_step = int(sim.shaking_steps)

    def _writer_counts(self) -> dict:
        counts = {"frames": self.writer.frames_written, "observables": self.writer.observables_written}
        if self.writer.user_observables_written:
            counts["user_observables"] = self.writer.user_observables_written
        return counts

    @contextlib.contextmanager
    def _signal_handlers(self):
        if threading.current_thread() is not threading.main_thread():
            yield
            return

        def handler(signum, frame):
            if self._signal is None:
                self._signal = signum  # acted on at the next loop boundary (or settling check)
            else:
                raise KeyboardInterrupt  # a second signal: stop now, keep the last checkpoint

        previous = {s: signal.signal(s, handler) for s in (signal.SIGINT, signal.SIGTERM)}
        try:
            yield
        finally:
            for s, h in previous.items():
                signal.signal(s, h)
