"""The sandbox's window: a GGUI view of the Lab's spheres, its controls and its live plots.

    taichigran sandbox presets/quick.toml [--console]      (or: python apps/sandbox.py ...)

Layout: the controls on the left (imgui), the spheres in the middle, the plots
(:mod:`taichigran.sandbox.plots`) on the right. Keys (GGUI names):

=========  =============================================================================
Space      pause / resume                   N      one redraw's steps (paused)
S          start shaking now                R      reset (insert the spheres again)
T          one tap                          M      next motion kind (sine, two-frequency, taps, horizontal)
O          pour spheres (the panel's count) I      intruder (the panel's size ratio) on the floor
W          save as run (``out/run-NN``)     P      screenshot (PNG and its state, JSON)
V          start / stop an MP4 recording    C      next colour mode      X   next cut plane
arrows     orbit                            + -    zoom                  Esc quit
=========  =============================================================================

Mouse: left-click a sphere to pick it (its id, coordination, speed, spin and height in the
panel, highlighted, its trajectory traced; click the background to let go), left-drag to orbit,
right-click to remove the spheres within the panel's radius of the sphere under the cursor.

Between redraws the window steps the Lab for a while: with ``steps_per_frame`` 0, the steps of
a redraw take five times as long as the rest of the redraw, so that drawing stays within about
a fifth of the wall time while shaking (and at least 1/30 s); the console's statements run between the two
(:meth:`Lab.drain <taichigran.sandbox.lab.Lab.drain>`). Drawing is kept cheap: only the spheres
that may be seen are drawn (:func:`taichigran.sandbox.view.front_layer`), and the plots' axes
are drawn again only when their limits change.
"""

from __future__ import annotations

import collections
import json
import math
import os
import sys
import time

import numpy as np

from ..errors import InputError
from ..model.box import Box
from ..render.colors import COLOR_MODES, color_values, colormap, value_range
from ..render.frames import Frame
from ..render.scene import CutPlane, Scene
from . import view
from .lab import G0, MOTION_KINDS, TAP_KIND

CUTS = ("none", "y", "x", "z")  # cut planes at mid-box, removing the side that faces the default camera
PANEL_WIDTH = 0.26  # the controls, a fraction of the window's width
PLOTS_WIDTH = 0.30  # the plots, on the right
BACKGROUND = (0.96, 0.96, 0.97)
PICKED_COLOR = (1.0, 0.0, 0.85)
TRACE_POINTS = 400
#: the motion keys with a slider: key -> (label, scale from SI to the slider's unit, range there)
SHAKING_SLIDERS = {"amplitude": ("A [um]", 1e6, (0.0, 60.0)), "frequency": ("f [Hz]", 1.0, (10.0, 300.0)),
                   "amplitude2": ("A2 [um]", 1e6, (0.0, 60.0)), "frequency2": ("f2 [Hz]", 1.0, (10.0, 600.0)),
                   "tap_duration": ("tap [ms]", 1e3, (0.5, 20.0)), "tap_period": ("period [ms]", 1e3, (1.0, 200.0))}
VIDEO_FPS = 10.0
#: the closing line's speeds leave out the first redraws while shaking (the kernels compile at
#: the first steps, and the steps per redraw adapt)
SUMMARY_SKIP = 3
#: the steps between two redraws take this many times the rest of the last redraw (drawing,
#: events, the state's copy; at least 1/30 s): five, so that drawing keeps within a fifth of the
#: wall time also when the steps fall short of their target
STEP_TO_DRAW = 5.0


def has_display() -> bool:
    """Whether a window can be shown: always on macOS/Windows, DISPLAY or WAYLAND_DISPLAY on Linux."""
    if sys.platform.startswith(("darwin", "win")):
        return True
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def run_sandbox(cfg, *, name: str = "", out: str = ".", size=(1280, 800), steps_per_frame: int = 0,
                max_frames: int = 0, console: bool = False) -> int:
    """``taichigran sandbox PRESET``: open the window on the Config ``cfg`` (the preset's
    ``name``) and run until it is closed (or ``max_frames`` redraws); ``out``: the folder for
    saved runs, screenshots, videos and the sandbox log; size (width, height) [pixels];
    steps_per_frame: time steps between redraws (0 = adapt); console: a Python shell in the
    terminal (:mod:`taichigran.sandbox.console`). Returns 0."""
    if not has_display():
        raise InputError("no display found (DISPLAY is not set): the sandbox needs a screen or a virtual one "
                         "(Xvfb); to make images and videos without a display, use: taichigran render RUN_DIR")
    from ..render.ggui import vulkan_available

    ok, reason = vulkan_available(cfg.run.arch)
    if not ok:
        raise InputError(f"the sandbox needs a Vulkan device for its GGUI window ({reason}); install a driver "
                         "(e.g. apt-get install mesa-vulkan-drivers) or use taichigran render RUN_DIR")
    from .lab import Lab

    lab = Lab(cfg, name=name, out=out)
    window = SandboxWindow(lab, size=size, steps_per_frame=steps_per_frame, max_frames=max_frames,
                           console=console)
    return window.run()


class VideoRecording:
    """An MP4 written frame by frame (imageio-ffmpeg, as :mod:`taichigran.render.video`): one frame
    per redraw, played at ``fps``."""

    def __init__(self, path: str, fps: float = VIDEO_FPS):
        from ..render.video import check_video_path

        check_video_path(path)
        try:
            import imageio.v2 as imageio
            import imageio_ffmpeg  # noqa: F401
        except ImportError:
            raise InputError("recording needs imageio and imageio-ffmpeg: pip install imageio imageio-ffmpeg") from None
        self.path = path
        self.frames = 0
        self._writer = imageio.get_writer(path, fps=fps, codec="libx264", quality=8, macro_block_size=1,
                                          pixelformat="yuv420p", ffmpeg_log_level="error")

    def add(self, image: np.ndarray) -> None:
        h, w = image.shape[:2]
        self._writer.append_data(np.ascontiguousarray(image[: h - h % 2, : w - w % 2]))  # H.264 needs even sizes
        self.frames += 1

    def close(self) -> None:
        self._writer.close()


class SandboxWindow:
    """The window on a :class:`~taichigran.sandbox.lab.Lab` (see the module docstring).

    size: (width, height) [pixels]; steps_per_frame: time steps between redraws (0 = adapt);
    max_frames: stop after this many redraws (0 = until closed); console: open the shell;
    plots: the :class:`~taichigran.sandbox.plots.LivePlots`."""

    def __init__(self, lab, size=(1280, 800), steps_per_frame: int = 0, max_frames: int = 0, console: bool = False,
                 plots=None):
        from ..config import bundled_presets
        from .plots import LivePlots

        self.lab = lab
        self.size = tuple(int(v) for v in size)
        self.fixed_steps = int(steps_per_frame)
        self.steps = self.fixed_steps or 20
        self.max_frames = int(max_frames)
        self.console = console
        self.plots = plots if plots is not None else LivePlots()
        self.presets = bundled_presets()
        self.paused = False
        self.mode = "height"
        self.cut = "none"
        self.orbit = (0.0, 0.0, 1.0)
        self.picked = None  # a particle id
        self.trace = collections.deque(maxlen=TRACE_POINTS)
        self.pour_count = 100
        self.size_ratio = 3.0
        self.removal_radius = 2.0  # [diameters]
        self.video = None
        self.shots = 0
        self.frames = 0
        self.step_time = 0.0
        self.draw_time = 0.0
        #: the last redraw's wall time [s] besides its steps (drawing, events, the state's copy)
        self.other_time = 0.0
        self.rate = 0.0
        self.fps = 0.0
        self._frame_steps = 0
        self.shaking_frames: list = []  # (steps, step time, draw time, wall time) of each redraw while shaking
        self._want_shot = False
        self._press = None
        self._drag = None
        self._records = 0
        self._n = 0
        self._last_frame = None

    # ---- keys and mouse ---------------------------------------------------------------------
    def key(self, key: str) -> None:
        """Act on a key press (GGUI key names)."""
        import taichi as ti

        lab = self.lab
        if key == ti.ui.SPACE:
            self.paused = not self.paused
            lab.log("paused" if self.paused else "resumed")
        elif key == "n":
            if self.paused:
                self.advance()
                lab.log(f"stepped to t = {lab.time:.6g} s")
        elif key == "s":
            lab.start_shaking()
        elif key == "r":
            lab.reset()
            self.after_new_simulation()
            lab.log("reset")
        elif key == "t":
            lab.tap()
        elif key == "m":
            kind = lab.settings.shaking.kind
            nxt = MOTION_KINDS[(MOTION_KINDS.index(kind) + 1) % len(MOTION_KINDS)] if kind in MOTION_KINDS else "sine"
            lab.set_motion(nxt)
        elif key == "o":
            lab.pour(self.pour_count)
        elif key == "i":
            lab.add_intruder(self.size_ratio)
        elif key == "w":
            self.save_run()
        elif key == "p":
            self._want_shot = True
        elif key == "v":
            self.toggle_video()
        elif key == "c":
            modes = list(COLOR_MODES)
            self.mode = modes[(modes.index(self.mode) + 1) % len(modes)]
            lab.log(f"colour: {self.mode}")
        elif key == "x":
            self.cut = CUTS[(CUTS.index(self.cut) + 1) % len(CUTS)]
            lab.log(f"cut: {self.cut}")
        elif key in (ti.ui.LEFT, ti.ui.RIGHT):
            self._orbit(d_az=10.0 if key == ti.ui.LEFT else -10.0)
        elif key in (ti.ui.UP, ti.ui.DOWN):
            self._orbit(d_el=8.0 if key == ti.ui.UP else -8.0)
        elif key in ("=", "+"):
            self._orbit(zoom=1.15)
        elif key == "-":
            self._orbit(zoom=1 / 1.15)
        elif key == ti.ui.ESCAPE:
            self.window.running = False

    def _orbit(self, d_az=0.0, d_el=0.0, zoom=1.0) -> None:
        a, e, z = self.orbit
        self.orbit = (a + d_az, max(-80.0, min(80.0, e + d_el)), z * zoom)

    def in_view(self, x: float) -> bool:
        """Whether a cursor x (fraction of the width) lies over the spheres (not the panel or plots)."""
        return PANEL_WIDTH < x < 1.0 - PLOTS_WIDTH

    def mouse(self, presses) -> None:
        """Clicks (pick, remove) and drags (orbit): GGUI reports presses as events (keys LMB, RMB)
        and the buttons' state; a press whose button is up again with the cursor (nearly) where
        it was is a click."""
        import taichi as ti

        x, y = self.window.get_cursor_pos()  # fractions, y up from the bottom
        down = self.window.is_pressed(ti.ui.LMB)
        for key in presses:
            if key == ti.ui.LMB and self.in_view(x):
                self._press = self._drag = (x, y)
            elif key == ti.ui.RMB and self.in_view(x):
                self.remove_at(x, y)
        if self._press is not None and not down:
            if abs(x - self._press[0]) + abs(y - self._press[1]) < 0.004:
                self.click(*self._press)
            self._press = self._drag = None
        elif self._drag is not None and down:
            dx, dy = x - self._drag[0], y - self._drag[1]
            if dx or dy:
                self._orbit(d_az=-200.0 * dx, d_el=-120.0 * dy)
                self._drag = (x, y)
                self._press = (-1.0, -1.0)  # a drag, not a click

    def sphere_at(self, x: float, y: float) -> int | None:
        """The id of the visible sphere under the cursor (fractions, y up), or None."""
        frame, keep, _ = self._last_frame
        width, height = self.window.get_window_shape()
        origin, direction = view.click_ray(self.camera, x * width, (1.0 - y) * height, width, height)
        return view.first_hit(origin, direction, frame.position, frame.radius, keep)

    def click(self, x: float, y: float) -> None:
        """Pick the sphere under the cursor (the background lets go)."""
        hit = self.sphere_at(x, y)
        self.picked = hit
        self.trace.clear()
        if hit is None:
            self.lab.log("pick: none")
            return
        p = self.lab.pick(hit)
        self.lab.log(f"picked sphere {p.id}: height {p.height * 1e3:.4g} mm, coordination {p.coordination}, "
                     f"speed {p.speed * 1e3:.4g} mm/s, spin {p.spin:.4g} rad/s")

    def remove_at(self, x: float, y: float) -> None:
        hit = self.sphere_at(x, y)
        if hit is None:
            self.lab.refuse("remove: no sphere under the cursor")
            return
        center = self._last_frame[0].position[hit]
        if self.lab.remove_near(center, self.removal_radius * self.lab.preset.particles.diameter):
            self.after_new_simulation()

    # ---- actions --------------------------------------------------------------------------------
    def after_new_simulation(self) -> None:
        """A new Simulation (reset, edit): picks and traces go; a new record is marked."""
        self.picked = None
        self.trace.clear()
        self._check_record()

    def _check_record(self) -> None:
        """Mark a record that began since the last redraw; forget a pick whose ids may have moved."""
        if self.lab.sim.n != self._n:
            self._n = self.lab.sim.n
            self.picked = None
            self.trace.clear()
        record = self.lab.record
        if record is not None and id(record) != self._records:
            self._records = id(record)
            self.plots.mark(self.lab.time - self.lab.sim.shaking_time)

    def save_run(self) -> None:
        try:
            self.lab.save_run()
        except InputError as exc:
            self.lab.refuse(f"save as run: {exc}")

    def toggle_video(self) -> None:
        if self.video is not None:
            self.video.close()
            self.lab.log(f"video saved to {self.video.path} ({self.video.frames} frames at {VIDEO_FPS:g} fps)")
            self.video = None
            return
        path = self._numbered("video", ".mp4")
        try:
            self.video = VideoRecording(path)
        except InputError as exc:
            self.lab.refuse(str(exc))
            return
        self.lab.log(f"recording video to {path} (V stops)")

    def _numbered(self, stem: str, suffix: str) -> str:
        os.makedirs(self.lab.out, exist_ok=True)
        k = 1
        while os.path.exists(os.path.join(self.lab.out, f"{stem}-{k:04d}{suffix}")):
            k += 1
        return os.path.join(self.lab.out, f"{stem}-{k:04d}{suffix}")

    def screenshot(self) -> None:
        """The window as PNG, and its state beside it (JSON: times, N, packing fraction, the settings)."""
        path = self._numbered("screenshot", ".png")
        self.window.save_image(path)
        lab, frame = self.lab, self._last_frame[0]
        state = {"time": lab.time, "shaking_time": lab.shaking_time, "step": int(lab.sim.step_count), "n": lab.sim.n,
                 "packing_fraction_centers": float(frame.packing_fraction), "preset": lab.name,
                 "picked": self.picked, "record_step": lab.record.step if lab.record is not None else None,
                 "settings_toml": lab.settings.to_toml()}
        with open(os.path.splitext(path)[0] + ".json", "w", encoding="utf-8") as fh:
            json.dump(state, fh, indent=1)
        lab.log(f"screenshot saved to {path}")

    def pick_preset(self, name: str) -> None:
        """Start again from the bundled preset ``name`` (keeping run.arch and run.threads)."""
        from ..config import load_preset

        run = self.lab.preset.run
        try:
            cfg = load_preset(self.presets[name], overrides={"run.arch": run.arch, "run.threads": run.threads})
        except InputError as exc:
            self.lab.refuse(f"preset {name}: {exc}")
            return
        self.lab.name = name
        self.lab.reset(cfg)
        self.plots.clear()
        self.after_new_simulation()
        self.lab.message = f"{name}: its first steps compile the kernels"

    # ---- stepping -------------------------------------------------------------------------------
    def advance(self) -> None:
        """One redraw's steps; with adaptive steps, the next redraw's count (drawing a fifth of the time)."""
        t0 = time.perf_counter()
        target = max(1 / 30, STEP_TO_DRAW * max(self.draw_time, self.other_time))
        done = self.lab.advance(self.steps, deadline=None if self.fixed_steps else t0 + 2.0 * target)
        if done == 0:
            self.paused = True
        elapsed = time.perf_counter() - t0
        self.step_time = elapsed
        self.rate = done / max(elapsed, 1e-9)
        self._frame_steps = done if self.lab.phase == "shaking" else 0
        if not self.fixed_steps and done:
            factor = min(max(target / max(elapsed, 1e-9), 0.5), 10.0)  # up quickly from the first redraws' 20 steps
            self.steps = int(min(max(done * factor, 1), 5_000_000))

    # ---- drawing --------------------------------------------------------------------------------
    def frame(self, state) -> Frame:
        from ..analysis.packing import packing_fraction_centers

        lower, upper = self.lab.sim.container_bounds()
        return Frame(position=state["position"], radius=state["radius"], box=Box(lower, upper),
                     velocity=state["velocity"], angular_velocity=state["angular_velocity"],
                     time=state["shaking_time"], step=int(state["step"]),
                     packing_fraction=packing_fraction_centers(state["position"], state["radius"]),
                     container_velocity=state["container_velocity"])

    def scene(self, frame: Frame, width: int, height: int) -> tuple[Scene, np.ndarray]:
        """The spheres to draw (those a cut keeps that may be seen) and the mask of those a cut keeps."""
        lower, upper = np.asarray(frame.box.lower), np.asarray(frame.box.upper)
        self.camera = view.view_camera("iso", np.zeros(3), np.asarray(self.lab.sim.box), width, height,
                                       PANEL_WIDTH, 1.0 - PLOTS_WIDTH, orbit=self.orbit)
        keep = np.ones(len(frame.radius), bool)
        if self.cut != "none":
            axis = "xyz".index(self.cut)
            keep &= CutPlane(axis, 0.5 * (lower[axis] + upper[axis]), keep_below=self.cut != "y").keep(frame.position)
        drawn = view.front_layer(frame.position, frame.radius, self.camera, width, height, keep)
        if self.picked is not None and self.picked < len(drawn):
            drawn[self.picked] = True
        values = color_values(self.mode, frame, None)
        vmin, vmax = value_range(self.mode, values)
        color = colormap(COLOR_MODES[self.mode].cmap, values, vmin, vmax)
        if self.picked is not None and self.picked < len(color):
            color[self.picked] = PICKED_COLOR
        scene = Scene(frame.position[drawn], frame.radius[drawn], color[drawn], lower, upper, background=BACKGROUND)
        self.drawn = int(drawn.sum())
        return scene, keep

    def background_image(self, width: int, height: int) -> np.ndarray:
        """(width, height, 4) uint8, x-major and y up as GGUI's canvas: the plots on the right."""
        if getattr(self, "_canvas_image", None) is None or self._canvas_image.shape[:2] != (width, height):
            self._canvas_image = np.empty((width, height, 4), np.uint8)
            self._canvas_image[:] = np.round(np.array([*BACKGROUND, 1.0]) * 255).astype(np.uint8)
        pw = int(round(PLOTS_WIDTH * width))
        plots = self.plots.image(pw, height)  # (height, pw, 4), top row first
        self._canvas_image[width - pw:] = np.transpose(plots, (1, 0, 2))[:, ::-1]
        return self._canvas_image

    def panel(self, gui) -> None:
        lab, sim = self.lab, self.lab.sim
        with gui.sub_window("taichigran sandbox", 0.0, 0.0, PANEL_WIDTH, 0.74) as w:
            paused = "  (paused)" if self.paused else ""
            w.text(f"{lab.name}: {lab.phase}{paused}   N = {sim.n}")
            shaking = f"   shaking t = {lab.shaking_time:.4f} s" if lab.shaking_time is not None else ""
            w.text(f"t = {lab.time:.4f} s{shaking}")
            gamma = sim.gamma
            phi = self._last_frame[0].packing_fraction if self._last_frame else math.nan
            w.text(f"phi = {phi:.4f}   " + ("no Gamma" if gamma is None else f"Gamma = {gamma:.3f}"))
            w.text(f"{self.steps} steps/redraw, {self.rate:,.0f} steps/s, {self.fps:.2g} fps")
            if lab.record is not None:
                r = lab.record
                w.text(f"record: step {min(r.step, r.plan.shake_steps):,} / {r.plan.shake_steps:,}"
                       + (" (complete)" if r.finished else ""))
            w.text(f"colour: {self.mode} (C)   cut: {self.cut} (X)   drawn: {getattr(self, 'drawn', 0)}")
            if self.picked is not None and self.picked < sim.n:
                p = lab.pick(self.picked, self._last_frame[2])
                w.text(f"sphere {p.id}: height {p.height * 1e3:.4g} mm, r = {p.radius * 1e6:.3g} um")
                w.text(f"  coordination {p.coordination}, speed {p.speed * 1e3:.3g} mm/s, spin {p.spin:.3g} rad/s")
            if lab.message:
                w.text(lab.message[:200], color=(0.8, 0.1, 0.1))
            kind = lab.settings.shaking.kind
            w.text(f"motion: {'single tap' if kind == TAP_KIND else kind} (M)")
            own = sim.motion.parameters()
            moved = {}
            for key, (label, scale, (lo, hi)) in SHAKING_SLIDERS.items():
                if key not in own or (kind == TAP_KIND and key == "frequency"):
                    continue
                shown = float(np.float32(own[key] * scale))  # the slider holds a float32: unmoved, it returns this
                new = w.slider_float(label, shown, lo, hi)
                if new != shown:
                    moved[key] = new / scale
            if moved:
                lab.set_shaking(**moved)
            c = lab.settings
            xmu = w.slider_float("friction", float(np.float32(c.contact.xmu)), 0.0, 0.5)
            wall = w.slider_float("wall friction", float(np.float32(c.wall.xmu)), 0.0, 0.5)
            if (xmu, wall) != (float(np.float32(c.contact.xmu)), float(np.float32(c.wall.xmu))):
                lab.set_friction(xmu=xmu, wall_xmu=wall)
            if c.gravity.schedule == "constant":
                g = float(np.float32(c.gravity.g / G0))
                new = w.slider_float("g / g0", g, 0.0, 2.0)
                if new != g:
                    lab.set_gravity(new * G0)
            for kind_name in MOTION_KINDS:
                if w.button(("> " if kind_name == kind else "") + kind_name):
                    lab.set_motion(kind_name)
            if w.button("tap (T)"):
                self.key("t")
            self.pour_count = w.slider_int("pour count", self.pour_count, 1, max(10, sim.n))
            if w.button("pour (O)"):
                self.key("o")
            self.size_ratio = w.slider_float("intruder d / d0", self.size_ratio, 0.5, 6.0)
            if w.button("intruder (I)"):
                self.key("i")
            self.removal_radius = w.slider_float("right-click removes [d]", self.removal_radius, 0.5, 10.0)
            if w.button("save as run (W)"):
                self.key("w")
            if lab.phase == "settling" and w.button("start shaking (S)"):
                self.key("s")
            if lab.phase == "shaking" and w.button("new record from here"):
                lab.new_record()
                self.after_new_simulation()
            if w.button("resume (Space)" if self.paused else "pause (Space)"):
                self.paused = not self.paused
            if w.button("stop video (V)" if self.video is not None else "record video (V)"):
                self.key("v")
            if w.button("screenshot (P)"):
                self.key("p")
            if w.button("reset (R)"):
                self.key("r")
        rows = (34 + 25 * len(self.presets)) / self.window.get_window_shape()[1]
        with gui.sub_window("presets", 0.0, 1.0 - min(0.25, rows), PANEL_WIDTH, min(0.25, rows)) as w:
            for name in self.presets:
                if w.button(("> " if name == lab.name else "") + name):
                    self.pick_preset(name)

    def draw_trace(self, ti_scene, frame: Frame) -> None:
        """The picked sphere's path (its centres after each redraw) as a line."""
        import taichi as ti

        if self.picked is None or self.picked >= len(frame.radius):
            return
        self.trace.append(frame.position[self.picked].astype(np.float32))
        if len(self.trace) < 2:
            return
        points = np.asarray(self.trace)
        segments = np.repeat(points, 2, axis=0)[1:-1]
        vertices = ti.Vector.ndarray(3, ti.f32, len(segments))
        vertices.from_numpy(segments)
        ti_scene.lines(vertices, width=2.0, color=PICKED_COLOR)

    # ---- main loop ------------------------------------------------------------------------------
    def run(self) -> int:
        """Open the window and loop: events, the console's statements, steps, drawing. Returns 0."""
        import taichi as ti

        from ..engine.runtime import init_taichi
        from ..render.ggui import calibrate_radius, draw_scene, imgui_directory, window_image

        lab = self.lab
        init_taichi(lab.preset.run.arch, lab.preset.run.threads)
        lab.reset()
        width, height = self.size
        shell = None
        with imgui_directory():  # imgui.ini is written to the working directory on exit
            try:
                self.window = ti.ui.Window("taichigran sandbox", self.size, vsync=False, show_window=True)
            except RuntimeError as exc:
                raise InputError(f"cannot open the sandbox window: {str(exc).strip()}") from None
            canvas, ti_scene, ti_camera = self.window.get_canvas(), self.window.get_scene(), ti.ui.Camera()
            scale0 = calibrate_radius(self.window, canvas, ti_scene, ti_camera)
            aspect_bug = width != height and abs(scale0 * width / height - 1.0) < 0.06
            image = ti.Vector.field(4, ti.u8, shape=(width, height))
            lab.log(f"sandbox open: {lab.sim.n} spheres, dt = {lab.sim.dt:g} s; keys: Space N S R T M O I W P V C X "
                    f"arrows + - Esc; click picks, right-click removes; files in {lab.out}")
            if self.console:
                from .console import Console

                shell = Console(lab)
                shell.start()
            started = time.perf_counter()
            try:
                while self.window.running:
                    t_frame = time.perf_counter()
                    presses = [e.key for e in self.window.get_events(ti.ui.PRESS)]
                    for key in presses:
                        if key not in (ti.ui.LMB, ti.ui.RMB, ti.ui.MMB):
                            self.key(key)
                    if self._last_frame is not None:
                        self.mouse(presses)
                    lab.drain()  # the console's statements, between steps
                    if not self.paused:
                        self.advance()
                    self._check_record()
                    t_draw = time.perf_counter()
                    state = lab.sim.get_state()
                    frame = self.frame(state)
                    self.plots.sample(lab, state=state)
                    w, h = self.window.get_window_shape()
                    if (w, h) != (width, height):
                        width, height = w, h
                        image = ti.Vector.field(4, ti.u8, shape=(width, height))
                    scene, keep = self.scene(frame, width, height)
                    self._last_frame = (frame, keep, state)
                    image.from_numpy(self.background_image(width, height))
                    canvas.set_background_color(BACKGROUND)
                    canvas.set_image(image)  # before the scene is declared: after it, GGUI drops the spheres
                    draw_scene(ti_scene, ti_camera, scene, self.camera, max(1.0, height / 400.0),
                               radius_scale=height / width if aspect_bug else scale0)
                    self.draw_trace(ti_scene, frame)
                    canvas.scene(ti_scene)
                    gui = self.window.get_gui()
                    self.panel(gui)
                    from .hook_panel import draw_hooks

                    draw_hooks(gui, lab, y0=0.70, width=PANEL_WIDTH)
                    if self._want_shot:
                        self.screenshot()
                        self._want_shot = False
                    if self.video is not None:
                        self.video.add(window_image(self.window))
                    self.window.show()
                    now = time.perf_counter()
                    self.draw_time = now - t_draw
                    self.other_time = max(now - t_frame - self.step_time, 0.0)
                    self.fps = 1.0 / max(now - t_frame, 1e-9)
                    self.frames += 1
                    if lab.phase == "shaking" and not self.paused and self._frame_steps:
                        self.shaking_frames.append((self._frame_steps, self.step_time, self.draw_time, now - t_frame))
                    if self.max_frames and self.frames >= self.max_frames:
                        break
            finally:
                if shell is not None:
                    shell.close()
                if self.video is not None:
                    self.toggle_video()
                self.window.destroy()
        wall = time.perf_counter() - started
        lab.log(self.summary(wall))
        lab.close()
        return 0

    def summary(self, wall: float) -> str:
        """The closing line: frames, and while shaking (after the first :data:`SUMMARY_SKIP`
        redraws) the frame rate, the steps per second and the share of the wall time drawing."""
        line = f"sandbox closed after {self.frames} frames ({wall:.0f} s)"
        frames = self.shaking_frames[SUMMARY_SKIP:]
        if frames:
            steps, step_time, draw_time, total = (sum(f[k] for f in frames) for k in range(4))
            line += (f"; while shaking ({len(frames)} redraws after the first {SUMMARY_SKIP}): "
                     f"{len(frames) / total:.2f} frames/s, {steps / max(step_time, 1e-9):,.0f} steps/s stepping, "
                     f"{steps / total:,.0f} steps/s overall, drawing {100 * draw_time / total:.0f}% of the wall time, "
                     f"{draw_time / len(frames):.3f} s a redraw (N = {self.lab.sim.n}, {self.size[0]}x{self.size[1]}, "
                     f"{getattr(self, 'drawn', 0)} spheres drawn)")
        return line
