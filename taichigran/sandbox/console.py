"""``taichigran sandbox PRESET --console``: a Python shell in the terminal, bound to the running
simulation.

The shell reads and compiles on its own thread, but every statement *runs on the window's
thread, between two steps*: it is queued with :meth:`Lab.submit
<taichigran.sandbox.lab.Lab.submit>` and the window's loop runs the queue
(:meth:`~taichigran.sandbox.lab.Lab.drain`) after each redraw's steps, as Yade's shell does.
So the shell and the window never touch the Taichi fields at the same time, and whatever a
statement changes is there at the next step and the next redraw. The shell waits for its
statement to have run (at most one redraw's steps).

Bound names (refreshed before every statement):

- ``sb``: the :class:`~taichigran.sandbox.lab.Lab` (``sb.tap()``, ``sb.set_motion("taps")``,
  ``sb.set_gravity(0.5 * 9.81)``, ``sb.pour(200)``, ``sb.add_intruder(3)``,
  ``sb.remove_box(lo, hi)``, ``sb.plot("name", f)``, ``sb.add_callback(...)``,
  ``sb.add_observable(...)``, ``sb.save_run()``, ``sb.changes``);
- ``sim``: the :class:`~taichigran.engine.simulation.Simulation` now (``sim.set_shaking``,
  ``sim.set_friction``, ``sim.get_state()``, ...); changes made through it are logged too;
- ``state``: ``sim.get_state()`` (numpy, id order); ``cfg``: the settings now (the preset with
  every change); ``np``; ``analysis``: :mod:`taichigran.analysis` (``analysis.packing.PackingFraction``,
  ``analysis.msd``, ...).
"""

from __future__ import annotations

import code
import queue
import sys
import threading

BANNER = """taichigran sandbox console: statements run between two steps of the window's simulation.
  sb     the sandbox: sb.tap(), sb.set_motion("taps"), sb.set_gravity(4.9), sb.pour(100),
         sb.add_intruder(3), sb.remove_box(lower, upper), sb.plot("name", lambda ctx: ...),
         sb.add_observable("name", "module:func"), sb.save_run(), sb.changes
  sim    the Simulation (sim.set_shaking(frequency=60), sim.set_friction(xmu=0.3), ...)
  state  sim.get_state() now; cfg the settings now; np; analysis (taichigran.analysis)
Ctrl-D leaves the shell (the window goes on)."""


def settings_fingerprint(lab) -> dict:
    """What the shell may change on the simulation without the lab's methods, to log it:
    the motion's parameters, friction, gravity and the force terms' parameters."""
    sim = lab.sim
    out = {f"shaking.{k}": float(v) for k, v in sim.motion.parameters().items()}
    out["contact.xmu"], out["wall.xmu"] = sim.cfg.contact.xmu, sim.cfg.wall.xmu
    out["gravity"] = tuple(float(g) for g in sim.gravity_now())
    for name in sim.extra_force_names:
        for key, value in sim.force_parameters(name).items():
            out[f"{name}.{key}"] = value
    return out


class Shell(code.InteractiveConsole):
    """The interactive console whose statements run through the lab's queue."""

    def __init__(self, lab, closed: threading.Event):
        super().__init__(locals={}, filename="<sandbox>")
        self.lab = lab
        self.closed = closed

    def bind(self) -> None:
        """Refresh the bound names (on the stepping thread)."""
        import numpy as np

        import taichigran.analysis as analysis

        lab = self.lab
        self.locals.update(sb=lab, sim=lab.sim, cfg=lab.settings, state=lab.sim.get_state(), np=np,
                           analysis=analysis)

    def runcode(self, compiled) -> None:
        answer = self.lab.submit(lambda: self._execute(compiled))
        while not self.closed.is_set():
            try:
                answer.get(timeout=0.2)
                return
            except queue.Empty:
                continue
        self.write("the window was closed: the statement did not run\n")

    def _execute(self, compiled) -> None:
        """On the stepping thread: run one statement; a change it made to the simulation
        outside the lab's methods (``sim.set_shaking``, ...) is entered in the log."""
        self.bind()
        before = settings_fingerprint(self.lab)
        count = len(self.lab.changes)
        try:
            exec(compiled, self.locals)
        except SystemExit:
            self.write("exit() would close the window too; Ctrl-D leaves the shell\n")
        except BaseException:
            self.showtraceback()
        after = settings_fingerprint(self.lab)
        changed = [f"{k} {before.get(k)} -> {v}" for k, v in after.items() if before.get(k) != v]
        if changed and len(self.lab.changes) == count:  # not entered by the lab's own methods
            self.lab.note("console: " + ", ".join(changed))


class Console:
    """The shell on a daemon thread (its input from the terminal); :meth:`close` when the window closes."""

    def __init__(self, lab, banner: str = BANNER):
        self.closed = threading.Event()
        self.shell = Shell(lab, self.closed)
        self.banner = banner
        self.thread = threading.Thread(target=self._interact, name="taichigran-console", daemon=True)

    def start(self) -> None:
        self.thread.start()

    def _interact(self) -> None:
        try:
            self.shell.interact(banner=self.banner, exitmsg="console closed; the window goes on")
        except (EOFError, KeyboardInterrupt, OSError):
            pass
        sys.stdout.flush()

    def close(self) -> None:
        self.closed.set()
