"""From frames to finished images: colours, cut planes, a fixed camera, the 3-D view, the overlay.

>>> from taichigran.render import FrameRenderer, Trajectory, get_renderer
>>> with Trajectory("runs/quick") as traj:
...     fr = FrameRenderer(get_renderer("auto"), size=(1280, 720), color="height", view="iso")
...     fr.prepare([traj[0], traj[-1]], reference=traj[0])
...     image = fr.render(traj[-1])            # (720, 1280, 3) uint8
"""

from __future__ import annotations

import numpy as np

from ..errors import InputError
from .camera import Camera, fit_camera
from .colors import check_mode, color_values, colormap, value_range
from .frames import Frame
from .overlay import LABEL_LINES, colorbar_panel, draw_label, font_pixels, frame_label, panel_width
from .scene import Scene


def parse_size(text: str) -> tuple[int, int]:
    """(width, height) from ``"WxH"``; InputError unless both are integers in [16, 8192]."""
    try:
        w, h = (int(v) for v in str(text).lower().split("x"))
    except ValueError:
        raise InputError(f"bad size '{text}': expected WIDTHxHEIGHT in pixels, e.g. 1280x720") from None
    if not (16 <= w <= 8192 and 16 <= h <= 8192):
        raise InputError(f"bad size '{text}': width and height must be within 16..8192 pixels")
    return w, h


class FrameRenderer:
    """Renders frames with fixed settings, so that the frames of a video match.

    renderer: a back-end (:func:`~taichigran.render.backends.get_renderer`); size: (width,
    height) of the finished image [pixels]; color: a colour mode (:data:`~taichigran.render.colors.COLOR_MODES`);
    cuts: :class:`~taichigran.render.scene.CutPlane` s; view: a camera name or "AZ,EL";
    color_range: (vmin, vmax) in SI units, or None to take it from the frames given to
    :meth:`prepare`; cmap: colour map name (None = the mode's); overlay: draw the colour bar and
    the label; fov: vertical field of view [degrees].
    """

    def __init__(self, renderer, size=(1280, 720), color="height", cuts=(), view="iso", color_range=None,
                 cmap=None, overlay=True, fov=20.0):
        self.renderer = renderer
        self.width, self.height = int(size[0]), int(size[1])
        self.mode = color
        self.spec = check_mode(color)
        self.cuts = tuple(cuts)
        self.view = view
        self.cmap = cmap or self.spec.cmap
        self.overlay = overlay and self.width >= 4 * panel_width(self.height)
        self.fov = fov
        self.color_range = tuple(color_range) if color_range is not None else None
        if self.color_range is not None and not self.color_range[1] > self.color_range[0]:
            raise InputError(f"colour range {self.color_range} must have vmax > vmin")
        self.reference: Frame | None = None
        self.camera: Camera | None = None
        self._panel = None

    @property
    def view_size(self) -> tuple[int, int]:
        """(width, height) of the 3-D view (the image less the colour-bar panel) [pixels]."""
        return (self.width - (panel_width(self.height) if self.overlay else 0), self.height)

    def prepare(self, frames, reference: Frame | None = None):
        """Fix the camera (fitted to the union of the frames' container boxes), the colour range
        (from the frames' values, unless given) and the displacement reference (default: the
        first frame). ``frames``: a few representative Frames."""
        frames = list(frames)
        if not frames:
            raise InputError("nothing to render: no frames")
        self.reference = reference if reference is not None else frames[0]
        lower = np.min([f.box.lower for f in frames], axis=0)
        upper = np.max([f.box.upper for f in frames], axis=0)
        w, h = self.view_size
        label_margin = 2.0 * LABEL_LINES * font_pixels(h) / h if self.overlay else 0.0
        self.camera = fit_camera(self.view, lower, upper, w / h, fov=self.fov, margin_vertical=0.06 + label_margin)
        if self.color_range is None:
            self.color_range = value_range(self.mode, [self._visible_values(f) for f in frames])
        self._panel = None
        return self

    def _visible_values(self, frame: Frame) -> np.ndarray:
        values = color_values(self.mode, frame, self.reference)
        keep = np.ones(len(values), bool)
        for plane in self.cuts:
            keep &= plane.keep(frame.position)
        return values[keep]

    def scene(self, frame: Frame) -> Scene:
        """The :class:`Scene` of a frame: coloured spheres, cut planes applied, its container box."""
        if self.camera is None:
            self.prepare([frame])
        values = color_values(self.mode, frame, self.reference)
        vmin, vmax = self.color_range
        scene = Scene(frame.position, frame.radius, colormap(self.cmap, values, vmin, vmax), frame.box.lower, frame.box.upper)
        return scene.cut(self.cuts)

    def render(self, frame: Frame, label: str | None = None) -> np.ndarray:
        """The finished (height, width, 3) uint8 image of a frame. ``label``: the text at the top
        left (default: time and packing fraction of the frame)."""
        scene = self.scene(frame)
        w, h = self.view_size
        view = self.renderer.render(scene, self.camera, w, h)
        if not self.overlay:
            return view
        if label is None:
            label = frame_label(frame.time, frame.packing_fraction)
        if label:
            view = draw_label(view, label)
        if self._panel is None:
            vmin, vmax = self.color_range
            self._panel = colorbar_panel(h, self.width - w, self.cmap, vmin, vmax, self.spec.label, self.spec.unit,
                                         background=scene.background)
        return np.concatenate([view, self._panel], axis=1)
