"""The interactive sandbox: a GGUI window that runs a preset live.

    taichigran sandbox presets/quick.toml            (or: python apps/sandbox.py presets/quick.toml)

The spheres are inserted, sediment, and the box starts shaking once the bed is at rest (the
criterion of :func:`taichigran.engine.protocol.at_rest`, checked after every redraw's steps), or
at once with S: the protocol of :mod:`taichigran.engine.protocol`, run live. Keys:

=========  ==================================================================
Space      pause / resume             N      one redraw's worth of steps (paused)
S          start shaking now          R      reset (new simulation from the preset)
C          next colour mode           X      next cut plane (none, y, x, z at mid-box)
P          screenshot (PNG)           Esc    quit
arrows     orbit the camera           + / -  zoom; left-drag in the view also orbits
=========  ==================================================================

The panel has sliders for the shaking amplitude and frequency (those of them the container motion
has: ``taps`` has no frequency) and the pair and wall friction (applied live; a friction the time
step cannot resolve is refused, with the reason shown), and shows t, phi (centres' bounding box,
the paper's definition), Gamma (where the motion defines one) and the speed. Below it,
live plots (:mod:`taichigran.app.plots`) of phi(t), the paper's definition beside the
box-independent bulk one, and of the kinetic energy; the "presets" window rebuilds the
simulation from any bundled preset (its particles, box and parameters; the device settings of
the command line are kept). The preset's ``[hooks]`` run too (:mod:`taichigran.app.hook_panel`):
the force hooks in the step, with a slider for each of their parameters, the observables'
latest values, the callbacks.
Needs a display (or Xvfb) and a Vulkan device; without a display it says so and points to
``taichigran render``.
"""

from __future__ import annotations

import os
import sys
import time

import numpy as np

from ..engine import protocol
from ..errors import InputError, SimulationError
from ..model.box import Box
from ..render.camera import fit_camera
from ..render.colors import COLOR_MODES, color_values, colormap, value_range
from ..render.frames import Frame
from ..render.scene import CutPlane, Scene
from ..run.progress import COMPILING

CUTS = ("none", "y", "x", "z")  # cut planes at mid-box, removing the side that faces the default camera
PANEL_WIDTH = 0.27  # fraction of the window
PRESETS_WIDTH = 0.17  # the presets window, at the top right
#: the motion parameters with a panel slider (where the motion has them): key -> (label, scale
#: from the parameter's unit to the slider's, slider range in the slider's unit)
SHAKING_SLIDERS = {"amplitude": ("A [um]", 1e6, (0.0, 60.0)), "frequency": ("f [Hz]", 1.0, (10.0, 300.0))}


def has_display() -> bool:
    """Whether a window can be shown: always on macOS/Windows, DISPLAY or WAYLAND_DISPLAY on Linux."""
    if sys.platform.startswith(("darwin", "win")):
        return True
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def run_sandbox(args) -> int:
    """``taichigran sandbox PRESET``: open the window and run until it is closed."""
    from ..config import load_preset, parse_override
    from ..render.compose import parse_size

    overrides = dict(parse_override(text) for text in (args.set or ()))
    cfg = load_preset(args.preset, overrides=overrides)
    size = parse_size(args.size)
    if not has_display():
        raise InputError("no display found (DISPLAY is not set): the sandbox needs a screen or a virtual one "
                         "(Xvfb); to make images and videos without a display, use: taichigran render RUN_DIR")
    from ..render.ggui import vulkan_available

    ok, reason = vulkan_available(cfg.run.arch)
    if not ok:
        raise InputError(f"the sandbox needs a Vulkan device for its GGUI window ({reason}); install a driver "
                         "(e.g. apt-get install mesa-vulkan-drivers) or use taichigran render RUN_DIR")
    sandbox = Sandbox(cfg, size=size, screenshots=args.screenshots, steps_per_frame=args.steps_per_frame,
                      max_frames=args.frames, name=os.path.splitext(os.path.basename(args.preset))[0])
    return sandbox.run()


class Sandbox:
    """The live simulation window.

    cfg: the resolved Config; size: window (width, height) [pixels]; screenshots: folder for
    P; steps_per_frame: time steps between redraws (0 = adapt: step for as long as a redraw takes,
    at least 1/30 s); max_frames: stop after this many redraws (0 = until the window is closed);
    log: where action messages go (one line each); name: the preset's name; plots: the
    :class:`~taichigran.app.plots.LivePlots` sampled after every redraw's steps.
    """

    def __init__(self, cfg, size=(1280, 800), screenshots=".", steps_per_frame=0, max_frames=0, log=None,
                 name="", plots=None):
        from ..config import bundled_presets
        from .plots import LivePlots

        self.cfg0 = cfg
        self.name = name
        self.presets = bundled_presets()
        self.plots = plots if plots is not None else LivePlots()
        self.size = tuple(size)
        self.screenshots = os.path.abspath(screenshots)
        self.fixed_steps = int(steps_per_frame)
        self.steps = self.fixed_steps or 20
        self.max_frames = int(max_frames)
        self.log = log or (lambda text: print(text, flush=True))
        self.paused = False
        self.mode = "height"
        self.cut = "none"
        self.message = ""
        self.shots = 0
        self.sim = None
        self.draw_time = 0.0
        self.compiling = False
        from ..scripting.hooks import load_hooks
        from .hook_panel import HookPanel

        self.hook_panel = HookPanel(load_hooks(cfg), log=self.log)

    # ---- simulation ------------------------------------------------------------------------------
    def reset(self):
        """A new simulation from the preset: insertion, then live settling."""
        from ..engine.simulation import Simulation

        if self.sim is not None:
            self.sim.close()
        self.sim = Simulation(self.cfg0, extra_forces=self.hook_panel.extra_forces())
        self.hook_panel.reset()
        protocol.insert_particles(self.sim)
        self.plots.clear()
        self.phase = "settling"
        self.reference = None
        self.rate = 0.0
        c = self.cfg0
        own = self.sim.motion.parameters()
        #: the values of the motion's parameters that have a slider (SHAKING_SLIDERS)
        self.shaking = {k: float(own[k]) for k in SHAKING_SLIDERS if k in own}
        self.gamma = self.sim.gamma
        self.xmu, self.wall_xmu = c.contact.xmu, c.wall.xmu

    def pick_preset(self, name: str) -> None:
        """Rebuild the simulation from the bundled preset ``name`` (keeping run.arch and
        run.threads: Taichi runs once per process); the reason in the panel when it is invalid."""
        from ..config import load_preset

        run = self.cfg0.run
        try:
            cfg = load_preset(self.presets[name], overrides={"run.arch": run.arch, "run.threads": run.threads})
        except InputError as exc:
            self.message = f"preset {name}: {exc}"
            self.log(self.message)
            return
        self.cfg0, self.name = cfg, name
        self.reset()
        self.fit_view()
        self.message = f"{name}: its first steps are slow, {COMPILING}"
        self.compiling = True  # one redraw shows the message before the steps that compile
        self.log(f"preset {name}: {self.sim.n} spheres in a {' x '.join(f'{v * 1e3:.3g}' for v in self.sim.box)} mm box")

    def fit_view(self) -> None:
        """Point the camera at the whole box (up to the insertion height while settling)."""
        box = np.asarray(self.cfg0.box.size, float)
        upper = np.array([box[0], box[1], max(box[2], self.sim.lid_height)])
        width, height = self.size
        self.camera = fit_camera("iso", np.zeros(3), upper, (1 - PANEL_WIDTH) * width / height, fov=30.0)

    def start_shaking(self):
        try:
            protocol.start_shaking(self.sim)
        except SimulationError as exc:
            self.message = str(exc)
            self.log(f"cannot start shaking: {exc}")
            return
        self.phase = "shaking"
        self.reference = None
        self.log("shaking started")

    def advance(self):
        """One redraw's worth of time steps; then the at-rest check while settling."""
        t0 = time.perf_counter()
        try:
            self.sim.step(self.steps)
        except SimulationError as exc:
            self.message = f"simulation failed: {exc} (R resets)"
            self.log(self.message)
            self.paused = True
            return
        elapsed = time.perf_counter() - t0
        self.rate = self.steps / max(elapsed, 1e-9)
        if not self.fixed_steps:  # step at least as long as a redraw takes, and at least 1/30 s
            target = max(1 / 30, self.draw_time)
            self.steps = int(min(max(self.steps * min(max(target / max(elapsed, 1e-9), 0.5), 2.0), 1), 200000))
        self.plots.sample(self.sim)
        self.hook_panel.after_steps(self.sim)
        if self.hook_panel.stop_reason is not None:
            self.message = f"stopped by a hook: {self.hook_panel.stop_reason} (Space resumes)"
            self.log(self.message)
            self.hook_panel.stop_reason = None
            self.paused = True
        if self.phase == "settling" and protocol.at_rest(self.sim):
            self.log(f"settled after {self.sim.time:.4g} s")
            self.start_shaking()

    def frame(self) -> Frame:
        """The current state as a render Frame."""
        from ..analysis.packing import packing_fraction_centers

        s = self.sim.get_state()
        lower, upper = self.sim.container_bounds()
        f = Frame(position=s["position"], radius=s["radius"], box=Box(lower, upper),
                  velocity=s["velocity"], angular_velocity=s["angular_velocity"], time=s["shaking_time"],
                  step=int(s["step"]), packing_fraction=packing_fraction_centers(s["position"], s["radius"]),
                  container_velocity=s["container_velocity"])
        if self.reference is None:
            self.reference = f
        return f

    # ---- actions ---------------------------------------------------------------------------------
    def key(self, key: str):
        """Act on a key press (GGUI key names)."""
        import taichi as ti

        if key == ti.ui.SPACE:
            self.paused = not self.paused
            self.log("paused" if self.paused else "resumed")
        elif key == "n":
            if self.paused:
                self.advance()
                self.log(f"stepped to t = {self.sim.time:.6g} s")
        elif key == "s":
            if self.phase == "settling":
                self.start_shaking()
        elif key == "r":
            self.reset()
            self.log("reset")
        elif key == "c":
            modes = list(COLOR_MODES)
            self.mode = modes[(modes.index(self.mode) + 1) % len(modes)]
            self.log(f"colour: {self.mode}")
        elif key == "x":
            self.cut = CUTS[(CUTS.index(self.cut) + 1) % len(CUTS)]
            self.log(f"cut: {self.cut}")
        elif key == "p":
            self.want_screenshot = True
        elif key in (ti.ui.LEFT, ti.ui.RIGHT):
            self.camera = self.camera.orbit(d_azimuth=10.0 if key == ti.ui.LEFT else -10.0)
        elif key in (ti.ui.UP, ti.ui.DOWN):
            self.camera = self.camera.orbit(d_elevation=8.0 if key == ti.ui.UP else -8.0)
        elif key in ("=", "+"):
            self.camera = self.camera.orbit(zoom=1.15)
        elif key == "-":
            self.camera = self.camera.orbit(zoom=1 / 1.15)
        elif key == ti.ui.ESCAPE:
            self.window.running = False

    def set_shaking(self, **values):
        """Change motion parameters live (amplitude [m], frequency [Hz]: only keys the motion has,
        :meth:`ContainerMotion.parameters <taichigran.engine.container.ContainerMotion.parameters>`)."""
        own = self.sim.motion.parameters()
        values = {k: float(v) for k, v in values.items() if k in own}
        if values:
            self.sim.set_shaking(**values)
            self.shaking.update({k: v for k, v in values.items() if k in self.shaking})
            self.gamma = self.sim.gamma

    def set_friction(self, xmu, wall_xmu):
        try:
            self.sim.set_friction(xmu=xmu, wall_xmu=wall_xmu)
            self.xmu, self.wall_xmu = xmu, wall_xmu
            self.message = ""
        except InputError as exc:
            self.message = f"friction refused: {exc}"
            self.log(self.message)

    def screenshot(self):
        os.makedirs(self.screenshots, exist_ok=True)
        while True:
            self.shots += 1
            path = os.path.join(self.screenshots, f"sandbox_{self.shots:04d}.png")
            if not os.path.exists(path):
                break
        self.window.save_image(path)
        self.log(f"screenshot saved to {path}")

    # ---- drawing ---------------------------------------------------------------------------------
    def scene(self, frame: Frame) -> Scene:
        values = color_values(self.mode, frame, self.reference)
        vmin, vmax = value_range(self.mode, values)
        color = colormap(COLOR_MODES[self.mode].cmap, values, vmin, vmax)
        scene = Scene(frame.position, frame.radius, color, frame.box.lower, frame.box.upper,
                      background=(0.96, 0.96, 0.97))
        if self.cut != "none":
            axis = "xyz".index(self.cut)
            mid = 0.5 * (frame.box.lower[axis] + frame.box.upper[axis])
            scene = scene.cut([CutPlane(axis, mid, keep_below=self.cut != "y")])
        return scene

    def panel(self, gui, frame: Frame):
        with gui.sub_window("taichigran sandbox", 0.0, 0.0, PANEL_WIDTH, 0.62) as w:
            w.text(f"{self.phase}{'  (paused)' if self.paused else ''}   N = {self.sim.n}")
            w.text(f"t = {frame.time:.4f} s (shaking)   sim {self.sim.time:.4f} s")
            gamma = "no Gamma" if self.gamma is None else f"Gamma = {self.gamma:.3f}"
            w.text(f"phi = {frame.packing_fraction:.4f}   {gamma}")
            w.text(f"{self.steps} steps/redraw, {self.rate:,.0f} steps/s")
            moved = {}
            for key, value in self.shaking.items():
                label, scale, (lo, hi) = SHAKING_SLIDERS[key]
                shown = float(np.float32(value * scale))  # the slider holds a float32: unmoved, it returns this
                new = w.slider_float(label, shown, lo, hi)
                if new != shown:
                    moved[key] = new / scale
            if moved:
                self.set_shaking(**moved)
            xmu = w.slider_float("friction", self.xmu, 0.0, 0.5)
            wall_xmu = w.slider_float("wall friction", self.wall_xmu, 0.0, 0.5)
            if (xmu, wall_xmu) != (self.xmu, self.wall_xmu):
                self.set_friction(xmu, wall_xmu)
            w.text(f"colour: {self.mode} (C)   cut: {self.cut} (X)")
            if w.button("resume (Space)" if self.paused else "pause (Space)"):
                self.key(" ")
            if w.button("step (N)"):
                self.key("n")
            if self.phase == "settling" and w.button("start shaking (S)"):
                self.key("s")
            if w.button("reset (R)"):
                self.key("r")
            if w.button("screenshot (P)"):
                self.key("p")
            w.text("arrows / drag: orbit   + -: zoom")
            for line in self.plots.legend():
                w.text(line)
            if self.message:
                w.text(self.message[:160], color=(0.8, 0.1, 0.1))
        rows = (34 + 25 * len(self.presets)) / self.window.get_window_shape()[1]  # a title bar and buttons, in pixels
        with gui.sub_window("presets", 1.0 - PRESETS_WIDTH, 0.0, PRESETS_WIDTH, min(1.0, rows)) as w:
            for name in self.presets:
                if w.button(("> " if name == self.name else "") + name):
                    self.pick_preset(name)

    def orbit_with_mouse(self):
        import taichi as ti

        x, y = self.window.get_cursor_pos()
        if self.window.is_pressed(ti.ui.LMB) and x > PANEL_WIDTH:
            if self._drag is not None:
                dx, dy = x - self._drag[0], y - self._drag[1]
                self.camera = self.camera.orbit(d_azimuth=-200.0 * dx, d_elevation=-120.0 * dy)
            self._drag = (x, y)
        else:
            self._drag = None

    # ---- main loop -------------------------------------------------------------------------------
    def run(self) -> int:
        """Open the window and loop: events, time steps, drawing. Returns 0."""
        import taichi as ti

        from ..engine.runtime import init_taichi
        from ..render.ggui import calibrate_radius, draw_scene, imgui_directory

        init_taichi(self.cfg0.run.arch, self.cfg0.run.threads)
        self.reset()
        self.fit_view()
        width, height = self.size
        self._drag = None
        self.want_screenshot = False
        frames = 0
        with imgui_directory():  # imgui.ini is written to the working directory on exit
            try:
                self.window = ti.ui.Window("taichigran sandbox", self.size, vsync=True, show_window=True)
            except RuntimeError as exc:
                raise InputError(f"cannot open the sandbox window: {str(exc).strip()}") from None
            canvas, ti_scene, ti_camera = self.window.get_canvas(), self.window.get_scene(), ti.ui.Camera()
            scale0 = calibrate_radius(self.window, canvas, ti_scene, ti_camera)
            aspect_bug = width != height and abs(scale0 * width / height - 1.0) < 0.06
            self.log(f"sandbox open: {self.sim.n} spheres, dt = {self.sim.dt:g} s; keys: Space N S R C X P arrows + - Esc")
            while self.window.running:
                for event in self.window.get_events(ti.ui.PRESS):
                    self.key(event.key)
                self.orbit_with_mouse()
                if not self.paused and not self.compiling:
                    self.advance()
                    if self.message.endswith(COMPILING):
                        self.message = ""
                self.compiling = False
                t_draw = time.perf_counter()
                frame = self.frame()
                w, h = self.window.get_window_shape()
                draw_scene(ti_scene, ti_camera, self.scene(frame), self.camera, max(1.0, h / 400.0),
                           radius_scale=h / w if aspect_bug else scale0)
                canvas.set_background_color((0.96, 0.96, 0.97))
                canvas.scene(ti_scene)
                self.plots.draw(canvas, lower=(0.005, 0.01), upper=(PANEL_WIDTH - 0.005, 0.36))
                self.panel(self.window.get_gui(), frame)
                self.hook_panel.draw(self.window.get_gui(), self.sim)
                if self.want_screenshot:
                    self.screenshot()
                    self.want_screenshot = False
                self.window.show()
                self.draw_time = time.perf_counter() - t_draw
                frames += 1
                if self.max_frames and frames >= self.max_frames:
                    break
            self.window.destroy()
        self.sim.close()
        self.log(f"sandbox closed after {frames} frames")
        return 0
