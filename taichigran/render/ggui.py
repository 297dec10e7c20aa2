"""The Taichi GGUI back-end: an off-screen Vulkan window (``ti.ui.Window(show_window=False)``).

GGUI needs a Vulkan device (a GPU driver, or Mesa's software rasterizer lavapipe from the
Debian/Ubuntu package ``mesa-vulkan-drivers``). Creating a window without one can abort the
whole process, so :func:`vulkan_available` asks a subprocess first and caches the answer.

GGUI's Dear ImGui writes ``imgui.ini`` into the working directory when a window is destroyed;
:func:`imgui_directory` moves that into a private temporary directory.
"""

from __future__ import annotations

import atexit
import contextlib
import glob
import hashlib
import json
import math
import os
import shutil
import subprocess
import sys
import tempfile
import weakref

import numpy as np

from ..io.cache import cache_dir
from .camera import Camera
from .scene import Scene

AMBIENT = 0.32

_probe_memo: dict = {}
_imgui_tmp: str | None = None


def _at_exit():
    """Destroy the window still open (its imgui.ini goes to the private directory), then remove
    that directory."""
    _OffscreenWindow.destroy()
    if _imgui_tmp is not None:
        shutil.rmtree(_imgui_tmp, ignore_errors=True)


atexit.register(_at_exit)


@contextlib.contextmanager
def imgui_directory():
    """Run the block with the working directory set to a private temporary directory, so that
    GGUI's imgui.ini never lands in the user's folders (the directory is removed at exit)."""
    global _imgui_tmp
    if _imgui_tmp is None or not os.path.isdir(_imgui_tmp):
        _imgui_tmp = tempfile.mkdtemp(prefix="taichigran-imgui-")
    cwd = os.getcwd()
    os.chdir(_imgui_tmp)
    try:
        yield _imgui_tmp
    finally:
        os.chdir(cwd)


_PROBE = """
import taichi as ti
ti.init(arch=getattr(ti, {arch!r}), log_level=ti.ERROR)
window = ti.ui.Window("probe", (16, 16), show_window=False)
canvas = window.get_canvas()
scene = window.get_scene()
camera = ti.ui.Camera()
camera.position(0.0, 0.0, 3.0)
scene.set_camera(camera)
centers = ti.Vector.ndarray(3, ti.f32, 1)
scene.particles(centers, radius=0.5, color=(1.0, 0.0, 0.0))
canvas.scene(scene)
image = window.get_image_buffer_as_numpy()
assert image.shape[:2] == (16, 16) and image[8, 8, 0] > 0.05 > image[8, 8, 1], image[8, 8]
window.destroy()
print("vulkan-ok")
"""

_ICD_DIRS = (
    "/usr/share/vulkan/icd.d",
    "/usr/local/share/vulkan/icd.d",
    "/etc/vulkan/icd.d",
    os.path.expanduser("~/.local/share/vulkan/icd.d"),
)


def _fingerprint(arch: str) -> str:
    """What the probe's answer depends on: Taichi version, arch, Vulkan loader variables and
    the installed ICD (driver) manifests."""
    import taichi

    parts = [str(taichi.__version__), arch, sys.executable]
    parts += [f"{k}={os.environ.get(k, '')}" for k in ("VK_ICD_FILENAMES", "VK_DRIVER_FILES", "VK_ADD_DRIVER_FILES", "LD_LIBRARY_PATH")]
    for d in _ICD_DIRS:
        for path in sorted(glob.glob(os.path.join(d, "*.json"))):
            try:
                parts.append(f"{path}:{os.stat(path).st_mtime_ns}")
            except OSError:
                pass
    return hashlib.sha256("\n".join(parts).encode()).hexdigest()[:24]


def _cache_file() -> str:
    return os.path.join(cache_dir(), "vulkan-probe.json")


def vulkan_available(arch: str = "cpu", refresh: bool = False, timeout: float = 120.0) -> tuple[bool, str]:
    """(True, "") when a GGUI off-screen window can be created with Taichi arch ``arch``, else
    (False, reason). Asked once in a subprocess, then remembered (in this process and in
    vulkan-probe.json of :func:`taichigran.io.cache.cache_dir`, keyed by the installed Vulkan drivers)."""
    key = _fingerprint(arch)
    if not refresh and key in _probe_memo:
        return _probe_memo[key]
    path = _cache_file()
    cache = {}
    if not refresh:
        try:
            with open(path) as fh:
                cache = json.load(fh)
            if key in cache:
                _probe_memo[key] = tuple(cache[key])
                return _probe_memo[key]
        except (OSError, ValueError):
            cache = {}
    with tempfile.TemporaryDirectory(prefix="taichigran-probe-") as tmp:
        try:
            proc = subprocess.run(
                [sys.executable, "-c", _PROBE.format(arch=arch)],
                cwd=tmp, capture_output=True, text=True, timeout=timeout,
            )
            ok = proc.returncode == 0 and "vulkan-ok" in proc.stdout
            reason = "" if ok else _last_line(proc.stderr + proc.stdout) or f"probe exited with {proc.returncode}"
        except subprocess.TimeoutExpired:
            ok, reason = False, f"Vulkan probe did not finish in {timeout:g} s"
    _probe_memo[key] = (ok, reason)
    try:
        os.makedirs(os.path.dirname(path), exist_ok=True)
        cache[key] = [ok, reason]
        with open(path, "w") as fh:
            json.dump(cache, fh)
    except OSError:
        pass
    return ok, reason


def _last_line(text: str) -> str:
    lines = [ln.strip() for ln in text.splitlines() if ln.strip() and not ln.startswith("[Taichi]")]
    return lines[-1] if lines else ""


class _OffscreenWindow:
    """The one off-screen GGUI window of this process, shared by all GGUIRenderers.

    GGUI windows cannot coexist: destroying one breaks the others (Taichi 1.7 crashes on the
    next frame). So there is a single window, recreated when another size is asked for, and
    destroyed when its last user closes (or at exit), inside :func:`imgui_directory`.
    """

    window = None
    size = None
    users: "weakref.WeakSet" = weakref.WeakSet()

    @classmethod
    def acquire(cls, user, width: int, height: int):
        import taichi as ti

        cls.users.add(user)
        if cls.window is not None and cls.size == (width, height):
            return cls
        cls.destroy()
        with imgui_directory():
            cls.window = ti.ui.Window("taichigran", (width, height), show_window=False, vsync=False)
        cls.size = (width, height)
        cls.canvas = cls.window.get_canvas()
        cls.scene = cls.window.get_scene()
        cls.camera = ti.ui.Camera()
        cls.radius_scale = calibrate_radius(cls.window, cls.canvas, cls.scene, cls.camera)
        return cls

    @classmethod
    def release(cls, user):
        cls.users.discard(user)
        if not len(cls.users):
            cls.destroy()

    @classmethod
    def destroy(cls):
        if cls.window is not None:
            with imgui_directory():
                cls.window.destroy()
            cls.window = None
            cls.size = None


class GGUIRenderer:
    """Renders a :class:`~taichigran.render.scene.Scene` in an off-screen GGUI window.

    arch, threads: passed to ``init_taichi``; line_width: wireframe width in pixels
    (0 = height / 400, at least 1; Vulkan drivers may draw lines 1 pixel wide regardless).
    Call :meth:`close` (or use ``with``) when done; the window (one per process, shared by all
    GGUIRenderers) is destroyed when the last renderer closes.
    """

    name = "ggui"
    description = "Taichi GGUI (Vulkan, off-screen)"

    def __init__(self, arch: str = "cpu", threads: int = 0, line_width: float = 0.0):
        from ..engine.runtime import init_taichi

        init_taichi(arch, threads)
        self.line_width = line_width

    def render(self, scene: Scene, camera: Camera, width: int, height: int) -> np.ndarray:
        """The scene through the camera as an (height, width, 3) uint8 RGB image."""
        w = _OffscreenWindow.acquire(self, width, height)
        draw_scene(w.scene, w.camera, scene, camera, self.line_width or max(1.0, height / 400.0),
                   radius_scale=w.radius_scale)
        w.canvas.set_background_color(tuple(float(c) for c in scene.background))
        w.canvas.scene(w.scene)
        return window_image(w.window)

    def close(self):
        """Stop using the shared window (destroyed when no renderer uses it any more)."""
        _OffscreenWindow.release(self)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def calibrate_radius(window, canvas, ti_scene, ti_camera) -> float:
    """The factor to multiply sphere radii by so that GGUI draws them at their true size.

    Taichi 1.7's particle shader sizes the sphere impostors with the window's width where the
    height belongs, so spheres come out width/height times too large. This renders one sphere in
    the window, measures its diameter in pixels and compares it with the projection."""
    width, height = window.get_window_shape()
    camera = Camera(eye=(0.0, 0.0, 4.0), target=(0.0, 0.0, 0.0), up=(0.0, 1.0, 0.0), fov=45.0)
    radius = 0.25 * 4.0 * math.tan(math.radians(22.5))  # a quarter of the half-height
    probe = Scene(np.zeros((1, 3)), [radius], (1.0, 0.0, 0.0), (-1e-3, -1e-3, -1e-3), (1e-3, 1e-3, 1e-3))
    draw_scene(ti_scene, ti_camera, probe, camera, 1.0)
    canvas.set_background_color((0.0, 0.0, 0.0))
    canvas.scene(ti_scene)
    image = window_image(window)
    row = image[height // 2, :, 0] > 8
    measured = float(np.count_nonzero(row))
    expected = 2.0 * radius / (4.0 * math.tan(math.radians(22.5))) * 0.5 * height
    if measured < 4:
        return 1.0
    ratio = expected / measured
    for known in (1.0, height / width):  # snap to the two explanations within the pixel error
        if abs(ratio / known - 1.0) < 0.06:
            return known
    return ratio


def draw_scene(ti_scene, ti_camera, scene: Scene, camera: Camera, line_width: float, radius_scale: float = 1.0):
    """Declare spheres, box edges, lights and camera of ``scene`` in the GGUI scene ``ti_scene``
    (shared with the interactive sandbox); radii are multiplied by ``radius_scale``
    (see :func:`calibrate_radius`)."""
    import taichi as ti

    right, up, forward = camera.basis()
    ti_camera.position(*map(float, camera.eye))
    ti_camera.lookat(*map(float, camera.target))
    ti_camera.up(*map(float, up))
    ti_camera.fov(float(camera.fov))
    ti_camera.z_near(0.1 * camera.distance)
    ti_camera.z_far(10.0 * camera.distance)
    ti_scene.set_camera(ti_camera)
    ti_scene.ambient_light((AMBIENT, AMBIENT, AMBIENT))
    light = np.asarray(camera.eye) + camera.distance * (0.55 * up - 0.35 * right)
    ti_scene.point_light(tuple(map(float, light)), (1.0 - AMBIENT, 1.0 - AMBIENT, 1.0 - AMBIENT))
    if scene.n:
        centers = ti.Vector.ndarray(3, ti.f32, scene.n)
        centers.from_numpy(scene.position.astype(np.float32))
        colors = ti.Vector.ndarray(3, ti.f32, scene.n)
        colors.from_numpy(scene.color.astype(np.float32))
        radii = ti.ndarray(ti.f32, scene.n)
        radii.from_numpy((scene.radius * radius_scale).astype(np.float32))
        ti_scene.particles(centers, radius=float(scene.radius.mean() * radius_scale), per_vertex_color=colors,
                           per_vertex_radius=radii)
    segments = scene.box_segments().reshape(-1, 3).astype(np.float32)
    vertices = ti.Vector.ndarray(3, ti.f32, len(segments))
    vertices.from_numpy(segments)
    ti_scene.lines(vertices, width=float(line_width), color=tuple(float(c) for c in scene.box_color))


def window_image(window) -> np.ndarray:
    """The window's colour buffer as an (height, width, 3) uint8 RGB image, top row first."""
    buffer = window.get_image_buffer_as_numpy()  # (width, height, 4), bottom row first
    rgb = np.transpose(buffer[:, :, :3], (1, 0, 2))[::-1]
    return np.round(np.clip(rgb, 0.0, 1.0) * 255.0).astype(np.uint8)
