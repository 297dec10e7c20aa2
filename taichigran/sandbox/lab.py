"""The sandbox's experiment, without its window: a Simulation run live, what acts on it, its
record and its log.

A :class:`Lab` runs the protocol of :mod:`taichigran.engine.protocol` live: the spheres are
inserted and sediment; shaking starts once the bed is at rest (or on request). From the first
shaking step on, the lab *records* a run (a :class:`~taichigran.run.recording.LiveRun` in a
scratch directory: frames, observables, the on-the-fly (r)MSD and the hooks, as ``taichigran
run`` writes them); :meth:`Lab.save_run` hands that record over as a run directory that
``taichigran resume`` continues headless, bitwise as if the window had gone on.

What acts on the bed, each a change entered in the log (:attr:`Lab.changes`, with the sandbox
time, the record's shaking time and the wall clock):

- live, on the same record (parameters of the compiled step): the motion's amplitude,
  frequency and other keys, the friction, gravity (a constant g), the force hooks' parameters;
- with another engine carried over through a checkpoint (contact histories, clocks and record
  kept; the spheres move with the container from the old motion to the new one): another motion
  kind, a single tap (:mod:`taichigran.sandbox.tap`);
- with a new set of spheres (:mod:`taichigran.sandbox.edits`: pour, an intruder, removing a
  region): a new Simulation from the edited spheres in the container frame, contact histories
  cleared (as ``initial.from``); while shaking, the record begins again at shaking time 0.

All of it happens between steps, on the thread that steps (the window's): the console
(:mod:`taichigran.sandbox.console`) queues its commands with :meth:`Lab.submit`, and the window
runs them with :meth:`Lab.drain` between its redraws.
"""

from __future__ import annotations

import math
import os
import queue
import shutil
import tempfile
import time
from dataclasses import dataclass

import numpy as np

from ..engine import protocol
from ..errors import InputError, SimulationError
from ..model.shaking import KIND_KEYS
from . import edits
from .tap import NO_TAP

#: the built-in kinds the sandbox switches between, and the keys it sets for them when the
#: preset has none: (A, f) -> {key: value}
MOTION_KINDS = ("sine", "two-frequency", "taps", "horizontal")
#: the sandbox's single tap, a user motion class
TAP_KIND = "taichigran.sandbox.tap:Tap"
#: sphere-centre distance [in diameters] below which two spheres count as neighbours (the
#: coordination of a picked sphere, as the render colour mode)
NEIGHBOUR_TOLERANCE = 1.02
#: standard gravity [m/s^2]: the unit of the gravity slider
G0 = 9.81


def kind_defaults(kind: str, amplitude: float, frequency: float) -> dict:
    """The [shaking] keys of ``kind`` for a switch from a motion of ``amplitude`` A [m] and
    ``frequency`` f [Hz] (a preset of another kind has none of its own): two-frequency adds
    A/2 at 2f; taps are half-sine taps of duration 1/(2f) every 4/f; horizontal and sine take
    A and f."""
    if kind == "two-frequency":
        return {"amplitude": amplitude, "frequency": frequency, "phase": 0.0, "amplitude2": 0.5 * amplitude,
                "frequency2": 2.0 * frequency, "phase2": 0.0}
    if kind == "taps":
        return {"amplitude": amplitude, "tap_duration": 0.5 / frequency, "tap_period": 4.0 / frequency}
    if kind in ("sine", "horizontal"):
        return {"amplitude": amplitude, "frequency": frequency, "phase": 0.0}
    raise InputError(f"the sandbox switches between the motion kinds {', '.join(MOTION_KINDS)}, not {kind!r}")


@dataclass(frozen=True)
class Change:
    """One entry of the sandbox log: ``time`` [s] since the sandbox started (simulated),
    ``shaking_time`` [s] on the record's clock (None while settling), ``wall`` (time.time()),
    ``text``."""

    time: float
    shaking_time: float | None
    wall: float
    text: str

    def line(self) -> str:
        clock = f"shaking t = {self.shaking_time:.6f} s" if self.shaking_time is not None else "settling"
        stamp = time.strftime("%H:%M:%S", time.localtime(self.wall))
        return f"[{stamp}] t = {self.time:.6f} s ({clock}): {self.text}"


@dataclass(frozen=True)
class Picked:
    """A sphere looked at: ``id``, ``position`` (3,) [m], ``radius`` [m], ``coordination``
    (neighbours within 1.02 (r_i + r_j)), ``speed`` [m/s] (relative to the container), ``spin``
    |omega| [rad/s], ``height`` [m] above the floor."""

    id: int
    position: np.ndarray
    radius: float
    coordination: int
    speed: float
    spin: float
    height: float


class Lab:
    """The live experiment of one preset (see the module docstring).

    cfg: the resolved Config; name: the preset's name; out: the folder for saved runs, the
    sandbox log (``sandbox_log.txt``), screenshots and videos; log: where messages go (one line
    each; default print). Call :meth:`reset` to start (insert the spheres), then :meth:`advance`.
    Attributes: ``sim`` (the Simulation now), ``record`` (the LiveRun, or None while settling),
    ``phase`` ("settling" or "shaking"), ``changes`` (the log: :class:`Change`), ``intruder``
    (its particle id, or None), ``message`` (the last refusal or failure, for the window).
    """

    def __init__(self, cfg, *, name: str = "", out: str = ".", log=None):
        from ..scripting.hooks import load_hooks

        self.preset = cfg
        self.name = name or "sandbox"
        self.out = os.path.abspath(out)
        self.log = log or (lambda text: print(text, flush=True))
        self.hooks = load_hooks(cfg)
        self.sim = None
        self.record = None
        self.phase = "settling"
        self.changes: list[Change] = []
        self.intruder = None
        self.message = ""
        self.user_plots: dict = {}  # name -> (func(ctx) -> number, unit)
        self.saved: list[str] = []
        self._time0 = 0.0  # sandbox time [s] at step 0 of the current Simulation
        self._scratch = None
        self._rng = np.random.default_rng(cfg.run.seed + 7919)  # the poured spheres' sizes and places
        self._pending: queue.Queue = queue.Queue()
        self._log_file = None
        self._unrecorded: set = set()  # observable hooks added since the record began (no dataset in it)

    # ---- state --------------------------------------------------------------------------------
    @property
    def settings(self):
        """The Config now: the preset with every change (the Simulation's, which follows them)."""
        return self.sim.cfg

    @property
    def time(self) -> float:
        """Simulated time [s] since the sandbox started (continuous across new Simulations)."""
        return self._time0 + self.sim.time

    @property
    def shaking_time(self) -> float | None:
        return self.sim.shaking_time if self.phase == "shaking" else None

    @property
    def recording(self) -> bool:
        """A record is being written (shaking, before its end)."""
        return self.record is not None and not self.record.finished

    def note(self, text: str) -> None:
        """Enter a change in the log (and the record's log.txt, and ``out/sandbox_log.txt``)."""
        change = Change(self.time if self.sim is not None else 0.0, self.shaking_time, time.time(), text)
        self.changes.append(change)
        self.log(change.line())
        if self.record is not None and self.record.writer is not None:
            self.record.log(f"sandbox: {change.line()}")
        if self._log_file is None:
            os.makedirs(self.out, exist_ok=True)
            self._log_file = open(os.path.join(self.out, "sandbox_log.txt"), "a", encoding="utf-8")
        self._log_file.write(change.line() + "\n")
        self._log_file.flush()

    def refuse(self, text: str) -> None:
        """A request that could not be done: the reason in ``message`` and the log (no change)."""
        self.message = text
        self.log(text)

    # ---- the run of the protocol --------------------------------------------------------------
    def reset(self, cfg=None) -> None:
        """A new Simulation from the preset (or ``cfg``): the spheres inserted, settling; with
        ``initial.from``, its state, shaking at once (as ``taichigran run`` does)."""
        from ..engine.simulation import Simulation
        from ..scripting.hooks import load_hooks

        if cfg is not None:
            self.hooks = load_hooks(cfg)
            self.preset = cfg
        self._end_record()
        if self.sim is not None:
            self._time0 += self.sim.time
            self.sim.close()
            self.sim = None
        self.phase = "settling"
        self.intruder = None
        self.message = ""
        box = " x ".join(f"{v * 1e3:.3g}" for v in self.preset.box.size)
        if not self.preset.initial.source:
            self.sim = Simulation(self.preset, extra_forces=self.hooks.extra_forces())
            protocol.insert_particles(self.sim)
            self.note(f"{self.name}: {self.sim.n} spheres inserted in a {box} mm box")
            return
        from ..run.initial import load_initial_state

        cfg = self.preset.replace({"initial.from": os.path.abspath(os.path.expanduser(self.preset.initial.source))})
        self.sim = Simulation(cfg, extra_forces=self.hooks.extra_forces())
        s = load_initial_state(cfg, self.sim.motion)
        self.sim.close()
        self.sim = Simulation(cfg, extra_forces=self.hooks.extra_forces(), radii=s.radius)  # its spheres' sizes
        self.sim.set_state(position=s.position, velocity=s.velocity, angular_velocity=s.angular_velocity,
                           radius=s.radius, orientation=s.orientation)
        self.note(f"{self.name}: {self.sim.n} spheres in a {box} mm box from initial.from: {s.description}")
        self.start_shaking()  # as a run does: the state is a bed to shake

    def advance(self, steps: int, deadline: float | None = None) -> int:
        """Step ``steps`` time steps (recording them while a record runs: then fewer when its
        events pass ``deadline``, a ``time.perf_counter()`` value); while settling, start
        shaking once the bed is at rest. Returns the steps done (a failure: 0, with ``message``)."""
        steps = max(1, int(steps))
        try:
            if self.recording:
                done = self.record.advance(steps, deadline)
                if self.record.finished:
                    self._finish_record()
                    if done < steps and self.record.stop_request is None:
                        self.sim.step(steps - done)  # after the record's end: on, unrecorded
                        done = steps
            else:
                self.sim.step(steps)
                done = steps
        except SimulationError as exc:
            self.refuse(f"simulation failed: {exc} (reset to go on)")
            return 0
        if self.phase == "settling" and protocol.at_rest(self.sim):
            self.note(f"settled after {self.sim.time:.4g} s")
            self.start_shaking()
        return done

    def start_shaking(self) -> None:
        """Lower the lid and start the shaking clock; the record begins (at shaking step 0)."""
        if self.phase == "shaking":
            return
        try:
            protocol.start_shaking(self.sim)
        except SimulationError as exc:
            self.refuse(f"cannot start shaking: {exc}")
            return
        self.phase = "shaking"
        self._begin_record()

    def _begin_record(self) -> None:
        from ..run.recording import LiveRun

        self._end_record()
        self._unrecorded = set()
        self._scratch = tempfile.mkdtemp(prefix="taichigran-sandbox-")
        try:
            self.record = LiveRun.start(self.sim, os.path.join(self._scratch, "record"), hooks=self.hooks)
        except InputError as exc:
            self.record = None
            self.refuse(f"the shaking runs unrecorded: {exc}")
            return
        self.note(f"shaking started; recording {self.settings.shaking.duration:g} s of shaking "
                  f"({self.record.plan.shake_steps} steps, N = {self.sim.n})")

    def _finish_record(self) -> None:
        self.record.cfg = self._record_settings()
        self.record.finish()
        why = (f"a callback stopped it: {self.record.stop_request}" if self.record.stop_request
               else f"shaking.duration = {self.settings.shaking.duration:g} s")
        self.note(f"the record is complete ({why}); the shaking goes on unrecorded (save as run keeps the record)")
        if self.record.stop_request:
            self.message = f"stopped by a callback: {self.record.stop_request}"

    def _end_record(self) -> None:
        if self.record is not None:
            self.record.close()
            self.record = None
        if self._scratch is not None:
            shutil.rmtree(self._scratch, ignore_errors=True)
            self._scratch = None

    def new_record(self) -> None:
        """Begin the record again from the state now, at shaking time 0 (an edit of nothing)."""
        if self.phase != "shaking":
            self.refuse("the record begins with the shaking (start shaking first)")
            return
        self.edit(lambda spheres: (spheres, "a new record from the state now"))

    def close(self) -> None:
        """End the record (its scratch files go), close the Simulation and the log."""
        self._end_record()
        if self.sim is not None:
            self.sim.close()
        if self._log_file is not None:
            self._log_file.close()
            self._log_file = None

    # ---- the console's queue ------------------------------------------------------------------
    def submit(self, func) -> "queue.Queue":
        """Queue ``func()`` to run between steps (on the stepping thread, :meth:`drain`); returns a
        queue that receives ``(True, result)`` or ``(False, exception)`` when it has run."""
        answer: queue.Queue = queue.Queue(maxsize=1)
        self._pending.put((func, answer))
        return answer

    def drain(self) -> int:
        """Run every queued function now (between steps); returns how many ran."""
        count = 0
        while True:
            try:
                func, answer = self._pending.get_nowait()
            except queue.Empty:
                return count
            try:
                answer.put((True, func()))
            except BaseException as exc:  # the console shows it; the window goes on
                answer.put((False, exc))
            count += 1

    # ---- live changes (the same record) -------------------------------------------------------
    def set_shaking(self, **values) -> None:
        """Change parameters of the motion live (amplitude [m], frequency [Hz], ... of its kind);
        keys the motion does not have are left out."""
        own = self.sim.motion.parameters()
        values = {k: float(v) for k, v in values.items() if k in own and float(v) != float(own[k])}
        if not values:
            return
        try:
            self.sim.set_shaking(**values)
        except (InputError, ValueError) as exc:
            self.refuse(f"shaking refused: {exc}")
            return
        self.note("shaking: " + ", ".join(f"{k} {own[k]:g} -> {v:g}" for k, v in values.items()))

    def set_friction(self, xmu=None, wall_xmu=None) -> None:
        """The Coulomb coefficients, pair and wall (a friction the time step cannot resolve is refused)."""
        c = self.settings
        old = {"xmu": c.contact.xmu, "wall_xmu": c.wall.xmu}
        new = {k: float(v) for k, v in (("xmu", xmu), ("wall_xmu", wall_xmu)) if v is not None and float(v) != old[k]}
        if not new:
            return
        try:
            self.sim.set_friction(**new)
        except InputError as exc:
            self.refuse(f"friction refused: {exc}")
            return
        self.note("friction: " + ", ".join(f"{k} {old[k]:g} -> {v:g}" for k, v in new.items()))

    def set_gravity(self, g: float) -> None:
        """A constant gravity g [m/s^2] along -z (0 to 2 g0 on the slider)."""
        old = self.settings.gravity.g
        if float(g) == old:
            return
        try:
            self.sim.set_gravity(g)
        except InputError as exc:
            self.refuse(f"gravity refused: {exc}")
            return
        self.note(f"gravity: g {old:g} -> {float(g):g} m/s^2 ({float(g) / G0:.3g} g0)")

    def set_force_parameter(self, name: str, key: str, value: float) -> None:
        """The parameter ``key`` of the force hook ``name`` (``hooks.NAME``), live."""
        old = self.sim.force_parameters(name).get(key)
        if old is not None and float(value) == float(old):
            return
        try:
            self.sim.set_force_parameters(name, **{key: float(value)})
        except InputError as exc:
            self.refuse(f"{name}: {exc}")
            return
        self.note(f"{name}: {key} {old:g} -> {float(value):g}")

    # ---- another engine, same spheres and clocks ----------------------------------------------
    def _replace_engine(self, cfg, extra_forces=None) -> None:
        """Carry the state over to a new Simulation of ``cfg`` (another motion, other force
        terms) through a checkpoint: contact histories, clocks and the record go on; the spheres
        move with the container from the old motion's place and velocity to the new one's."""
        from ..engine.simulation import Simulation

        old = self.sim
        ck = old.get_checkpoint()
        radii = np.asarray(ck["state/radius"])
        new = Simulation(cfg, extra_forces=self.hooks.extra_forces() if extra_forces is None else extra_forces,
                         radii=radii)
        if old.shaking:
            t = old.shaking_time
            du, dv = np.zeros(3), np.zeros(3)
            du[new.motion.axis] += new.motion.offset_py(t)
            dv[new.motion.axis] += new.motion.velocity_py(t)
            du -= old.container_offset_vector()
            dv -= old.container_velocity_vector()
            ck["state/position"] = np.asarray(ck["state/position"]) + du
            ck["state/velocity"] = np.asarray(ck["state/velocity"]) + dv
            ck["neighbors/x_ref"] = np.asarray(ck["neighbors/x_ref"]) + du  # the list's displacement reference
        for key in [k for k in ck if k.startswith("motion/")]:
            del ck[key]
        params = new.motion.parameters()
        ck.update({f"motion/{k}": float(v) for k, v in params.items()})
        ck.update(amplitude=new.motion.amplitude, frequency=new.motion.frequency, phase=new.motion.phase)
        try:
            new.set_checkpoint(ck)
        except BaseException:
            new.close()
            raise
        old.close()
        self.sim = new
        if self.record is not None:
            self.record.sim = new
            self.record.cfg = self._record_settings()

    def set_motion(self, kind: str, **values) -> None:
        """Switch the container motion to the built-in ``kind`` (:data:`MOTION_KINDS`), with its
        keys ``values`` (default: those of the preset's kind if it is ``kind``, else
        :func:`kind_defaults` from the motion's amplitude and frequency now)."""
        cfg = self.settings
        if kind == cfg.shaking.kind and not values:
            return
        own = self.sim.motion.parameters()
        amplitude = float(own.get("amplitude", self.preset.shaking.amplitude)) or self.preset.shaking.amplitude
        frequency = float(own.get("frequency", 0.0)) or self.preset.shaking.frequency
        if kind == self.preset.shaking.kind:
            keys = {k: getattr(self.preset.shaking, k) for k in KIND_KEYS[kind]}
            keys.update({k: v for k, v in (("amplitude", amplitude), ("frequency", frequency)) if k in keys})
        else:
            keys = kind_defaults(kind, amplitude, frequency)
        keys.update(values)
        try:
            new_cfg = cfg.replace({"shaking.kind": kind, **{f"shaking.{k}": v for k, v in keys.items()}})
            self._replace_engine(new_cfg)
        except (InputError, SimulationError) as exc:
            self.refuse(f"motion {kind} refused: {exc}")
            return
        shown = ", ".join(f"{k} = {v:g}" for k, v in keys.items())
        self.note(f"motion: {cfg.shaking.kind} -> {kind} ({shown})")

    def tap(self, amplitude: float | None = None, duration: float | None = None) -> None:
        """One tap now: a half-sine pulse of the container (the ``taps`` kind's) of ``amplitude``
        A [m] and ``duration`` tau [s] (default: the motion's amplitude; its tap_duration, or
        half its period 1/(2f)), starting at the next step; at rest after it. The motion becomes
        the single tap (:mod:`taichigran.sandbox.tap`) if it is not yet."""
        if self.phase != "shaking":
            self.refuse("a tap needs the shaking clock: start shaking first (the lid is lowered then)")
            return
        own = self.sim.motion.parameters()
        amplitude = float(amplitude if amplitude is not None else own.get("amplitude", self.preset.shaking.amplitude))
        if duration is None:
            duration = own.get("tap_duration") or 0.5 / (own.get("frequency") or self.preset.shaking.frequency)
        duration = float(duration)
        start = (self.sim.shaking_steps + 1) * self.sim.dt
        if self.settings.shaking.kind != TAP_KIND:
            try:
                cfg = self.settings.replace({"shaking.kind": TAP_KIND, "shaking.amplitude": amplitude,
                                             "shaking.tap_duration": duration, "shaking.tap_start": NO_TAP})
                self._replace_engine(cfg)
            except (InputError, SimulationError) as exc:
                self.refuse(f"tap refused: {exc}")
                return
        self.sim.set_shaking(amplitude=amplitude, tap_duration=duration, tap_start=start)
        peak = amplitude * (math.pi / duration) ** 2
        self.note(f"tap: A = {amplitude * 1e6:.3g} um, tau = {duration * 1e3:.3g} ms at shaking t = {start:.6f} s "
                  f"(peak acceleration {peak / G0:.2f} g0)")

    def add_force_hook(self, name: str, spec: str, params=None) -> None:
        """Compile the force ``spec`` ("module:func", a ``@ti.func`` as a preset's ``force =``)
        into the step as ``hooks.NAME`` (another engine, carried over); it goes into the saved
        preset and the record's checkpoint."""
        self._add_hook(name, {"force": spec, "params": dict(params or {})})

    def add_callback(self, name: str, spec: str, every: float = 0.0, at=(), params=None) -> None:
        """Call ``spec`` ("module:func", f(ctx, **params)) every ``every`` s of shaking and at the
        times ``at`` [s], from now on in the record (and in the run it is saved as)."""
        self._add_hook(name, {"callback": spec, "every": float(every), "at": list(at), "params": dict(params or {})})

    def add_observable(self, name: str, spec: str, every: float = 0.0, unit: str = "", params=None) -> None:
        """Plot the observable ``spec`` ("module:func", f(ctx, **params) -> number) live; it goes
        into the saved preset (sandbox.toml) as ``[hooks.NAME]``. A record holds the observables
        it began with: this one is recorded from the next record on."""
        self._add_hook(name, {"observable": spec, "every": float(every), "unit": unit, "params": dict(params or {})})

    def _add_hook(self, name: str, table: dict) -> None:
        from ..config import from_dict
        from ..scripting.hooks import load_hooks

        data = self.settings.to_dict()
        hooks = dict(data.get("hooks", {}))
        if name in hooks:
            raise InputError(f"hooks.{name} exists already")
        hooks[name] = {k: v for k, v in table.items() if v not in (0.0, "", [], {})}
        data["hooks"] = hooks
        cfg = from_dict(data)
        cfg.base_dir = self.settings.base_dir or os.getcwd()
        loaded = load_hooks(cfg)  # InputError naming what is wrong
        hook = next(h for h in loaded.all if h.name == name)
        if hook.kind == "force":
            self._replace_engine(cfg, extra_forces=loaded.extra_forces())
        else:
            self.sim.cfg = cfg
        if hook.kind == "observable" and self.record is not None:
            self._unrecorded.add(name)
        if self.record is not None:
            self.record.cfg = self._record_settings()
        self.hooks = loaded
        if hook.kind == "callback" and self.record is not None:
            self.record.add_callback(name, hook.obj, every=hook.hook.every, at=hook.hook.at, params=hook.hook.params)
        if hook.kind == "observable":
            self.plot(name, lambda ctx, f=hook.obj, p=dict(hook.hook.params): f(ctx, **p), unit=hook.hook.unit)
        self.note(f"hook {name}: {hook.kind} {hook.source.spec if hasattr(hook.source, 'spec') else ''}".rstrip())

    def _record_settings(self):
        """The settings as the record's checkpoint stores them: without the observables added
        since it began (the record has no dataset for them)."""
        cfg = self.settings
        if not self._unrecorded:
            return cfg
        from ..config import from_dict

        data = cfg.to_dict()
        data["hooks"] = {k: v for k, v in data.get("hooks", {}).items() if k not in self._unrecorded}
        out = from_dict(data)
        out.base_dir = cfg.base_dir
        return out

    def plot(self, name: str, func, unit: str = "") -> None:
        """Plot ``func(ctx)`` (a number; ``ctx`` as a hook's: ctx.sim, ctx.state, ctx.time) live,
        sampled after every redraw's steps; a function from the console is plotted only (it is
        no hook in a module, so not saved)."""
        if not callable(func):
            raise InputError(f"plot {name}: needs a function f(ctx) -> number")
        self.user_plots[str(name)] = (func, unit)
        self.note(f"plot {name}" + (f" [{unit}]" if unit else ""))

    # ---- a new set of spheres -------------------------------------------------------------------
    def edit(self, change) -> bool:
        """Apply ``change(spheres) -> (spheres, text)`` (:class:`~taichigran.sandbox.edits.Spheres`
        in the container frame) and go on with a new Simulation of those spheres: contact
        histories cleared; while shaking, the record begins again at shaking time 0 (the spheres
        carried into the new container's frame). Returns False when refused (``message``)."""
        from ..engine.simulation import Simulation

        if self.phase != "shaking":
            self.refuse("the spheres can be edited once the lid is lowered: start shaking first")
            return False
        old = self.sim
        spheres = edits.Spheres.from_state(old.get_state())
        try:
            spheres, text = change(spheres)
        except InputError as exc:
            self.refuse(str(exc))
            return False
        if spheres.n < 1:
            self.refuse("that would leave no spheres")
            return False
        cfg = self.settings.replace({"particles.count": spheres.n, "initial.from": ""})  # these spheres are no file's
        if cfg.shaking.kind == TAP_KIND:
            cfg = cfg.replace({"shaking.tap_start": NO_TAP})  # the new clock starts with no tap due
        try:
            new = Simulation(cfg, extra_forces=self.hooks.extra_forces(), radii=spheres.radius)
        except InputError as exc:
            self.refuse(f"{text}: refused: {exc}")
            return False
        v0 = np.zeros(3)  # at shaking time 0 of the new clock the container moves at w'(0)
        v0[new.motion.axis] = new.motion.velocity_py(0.0)
        spheres = spheres.moved(v0)
        try:
            new.set_state(position=spheres.position, velocity=spheres.velocity,
                          angular_velocity=spheres.angular_velocity, orientation=spheres.orientation,
                          radius=spheres.radius)
        except InputError as exc:
            new.close()
            self.refuse(f"{text}: refused: {exc}")
            return False
        self._end_record()
        self._time0 += old.time
        old.close()
        self.sim = new
        self.note(f"{text} (N = {new.n})")
        self.phase = "settling"
        self.start_shaking()
        if self.phase == "shaking" and self.record is not None:
            self.note("the record began again at shaking t = 0 (save as run before an edit keeps the one before)")
        return True

    def pour(self, count: int) -> bool:
        """Pour ``count`` spheres of the preset's sizes from above the bed (they fall in)."""
        count = int(count)
        if count < 1:
            self.refuse("pour: the count must be at least 1")
            return False
        from ..model.insertion import draw_radii

        radii = draw_radii(self.preset.replace({"particles.count": count}), self._rng)
        lid = self._lid()
        intruder = self.intruder

        def change(spheres):
            return edits.pour(spheres, radii, self.sim.box, lid, self._rng), f"poured {count} spheres"

        ok = self.edit(change)
        if ok:
            self.intruder = intruder  # appended after the intruder: its id stays
        return ok

    def add_intruder(self, size_ratio: float, where: str = "bottom") -> bool:
        """An intruder sphere of ``size_ratio`` times the preset's diameter, in the middle of the
        box: on the floor (``"bottom"``, the spheres in its way removed: the Brazil-nut start)
        or dropped on the bed (``"top"``). Its height is plotted; its id is :attr:`intruder`."""
        size_ratio = float(size_ratio)
        if not size_ratio > 0:
            self.refuse("intruder: the size ratio must be positive")
            return False
        radius = 0.5 * size_ratio * self.preset.particles.diameter
        found = {}

        def change(spheres):
            if self.intruder is not None:  # one intruder at a time: the old one goes
                keep = np.ones(spheres.n, bool)
                keep[self.intruder] = False
                spheres = spheres.keep(keep)
            out, index = edits.intruder(spheres, radius, self.sim.box, self._lid(), where)
            found["id"] = index
            return out, f"intruder: diameter {size_ratio:g} d ({2e3 * radius:.3g} mm) at the {where}"

        ok = self.edit(change)
        if ok:
            self.intruder = found["id"]
        return ok

    def remove_near(self, center, radius: float) -> bool:
        """Remove the spheres whose centre lies within ``radius`` [m] of ``center`` (3,) [m, lab frame]."""
        u = self.sim.container_offset_vector()
        return self.remove(lambda s: edits.inside_sphere(s, np.asarray(center) - u, radius),
                           f"within {radius * 1e3:.3g} mm of ({', '.join(f'{c * 1e3:.3g}' for c in center)}) mm")

    def remove_box(self, lower, upper) -> bool:
        """Remove the spheres whose centre lies in the box [lower, upper] [m] (the container's frame)."""
        return self.remove(lambda s: edits.inside_box(s, lower, upper),
                           f"in [{', '.join(f'{c * 1e3:.3g}' for c in lower)}]..[{', '.join(f'{c * 1e3:.3g}' for c in upper)}] mm")

    def remove(self, region, where: str = "in a region") -> bool:
        """Remove the spheres ``region(spheres)`` marks ((N,) bool; the container frame)."""
        intruder = self.intruder
        kept = {}

        def change(spheres):
            gone = np.asarray(region(spheres), dtype=bool)
            if not gone.any():
                raise InputError(f"no sphere {where}")
            kept["mask"] = ~gone
            return spheres.keep(~gone), f"removed {int(gone.sum())} spheres {where}"

        ok = self.edit(change)
        if ok and intruder is not None:
            mask = kept["mask"]
            self.intruder = int(np.count_nonzero(mask[:intruder])) if mask[intruder] else None
        return ok

    def _lid(self) -> float:
        """The lid's height [m] now: box.size[2] while shaking, the insertion height before."""
        return float(self.sim.lid_height)

    # ---- looking ------------------------------------------------------------------------------
    def pick(self, index: int, state: dict | None = None) -> Picked:
        """What the window shows of sphere ``index`` (its id)."""
        s = state if state is not None else self.sim.get_state()
        x, r = s["position"], s["radius"]
        i = int(index)
        distance = np.linalg.norm(x - x[i], axis=1)
        neighbours = int(np.count_nonzero(distance < NEIGHBOUR_TOLERANCE * (r + r[i]))) - 1
        v = s["velocity"][i] - s["container_velocity_vector"]
        return Picked(id=i, position=x[i].copy(), radius=float(r[i]), coordination=neighbours,
                      speed=float(np.linalg.norm(v)), spin=float(np.linalg.norm(s["angular_velocity"][i])),
                      height=float(x[i, 2] - s["container_offset_vector"][2]))

    def intruder_height(self, state: dict | None = None) -> float:
        """The intruder's height [m] above the floor (NaN without one)."""
        if self.intruder is None:
            return math.nan
        s = state if state is not None else self.sim.get_state()
        return float(s["position"][self.intruder, 2] - s["container_offset_vector"][2])

    # ---- hand it to a run ---------------------------------------------------------------------
    def save_run(self, directory=None, overwrite: bool = False) -> str:
        """Write the record as a run directory (default ``out/run-NN``): the record's files
        (config.toml and trajectory.h5 as the record began, checkpoint.h5 with the settings now,
        log.txt, hooks/), ``sandbox.toml`` (the preset with every change: the settings now) and
        ``sandbox_log.txt`` (the changes, in order, with their times). ``taichigran resume
        DIR`` continues it. Returns its path; InputError before the shaking began."""
        if self.record is None:
            raise InputError("nothing to save yet: the record begins with the shaking (S starts it)")
        if directory is None:
            k = 1
            while os.path.exists(os.path.join(self.out, f"run-{k:02d}")):
                k += 1
            directory = os.path.join(self.out, f"run-{k:02d}")
        self.record.cfg = self._record_settings()
        path = self.record.save_as(directory, overwrite=overwrite)
        from ..run.directory import record_code

        record_code(path, self.hooks.records)  # hooks added since the record began
        with open(os.path.join(path, "sandbox.toml"), "w", encoding="utf-8") as fh:
            fh.write(f"# the settings of the sandbox at shaking t = {self.sim.shaking_time:.6f} s "
                     f"(the record's step {self.record.step}) "
                     f"(the preset {self.name} with every change; its log: sandbox_log.txt)\n")
            fh.write(self.settings.to_toml())
        self.saved.append(path)
        complete = " (complete)" if self.record.finished else ""
        self.note(f"saved as run {path} at shaking step {self.record.step}{complete} "
                  f"(continue with: taichigran resume {path})")
        with open(os.path.join(path, "sandbox_log.txt"), "w", encoding="utf-8") as fh:
            for change in self.changes:
                fh.write(change.line() + "\n")
        return path
