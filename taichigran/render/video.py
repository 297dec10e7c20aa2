"""Writing image sequences as video files with imageio + imageio-ffmpeg (its wheel ships ffmpeg)."""

from __future__ import annotations

import os

import numpy as np

from ..errors import InputError
from ..ui import progress_bar

VIDEO_SUFFIXES = (".mp4", ".mkv", ".mov", ".avi", ".webm", ".gif")


def check_video_path(path: str) -> str:
    """The lower-case suffix of a video file name; InputError for an unsupported one."""
    suffix = os.path.splitext(path)[1].lower()
    if suffix not in VIDEO_SUFFIXES:
        raise InputError(f"unsupported video format '{suffix or path}': use one of {', '.join(VIDEO_SUFFIXES)}")
    return suffix


def write_video(path: str, images, fps: float = 10.0, total: int | None = None, progress: bool = True,
                description: str = "rendering") -> int:
    """Write the (H,W,3) uint8 images of the iterable ``images`` to ``path`` at ``fps`` frames per
    second, with a progress bar over ``total`` frames (:func:`~taichigran.ui.progress_bar`:
    none when ``progress`` is False or stderr is not a terminal); returns the number of frames written.
    MP4 and the other ffmpeg formats need an even width and height (H.264, yuv420p)."""
    suffix = check_video_path(path)
    if not fps > 0:
        raise InputError(f"fps must be positive, got {fps}")
    try:
        import imageio.v2 as imageio
    except ImportError:
        raise InputError("videos need imageio and imageio-ffmpeg (taichigran's dependencies): "
                         "pip install imageio imageio-ffmpeg") from None
    if suffix == ".gif":
        writer = imageio.get_writer(path, mode="I", duration=1000.0 / fps, loop=0)
    else:
        try:
            import imageio_ffmpeg  # noqa: F401
        except ImportError:
            raise InputError("videos need imageio-ffmpeg: pip install imageio-ffmpeg") from None
        codec = "libvpx-vp9" if suffix == ".webm" else "libx264"
        writer = imageio.get_writer(path, fps=fps, codec=codec, quality=8, macro_block_size=1,
                                    pixelformat="yuv420p", ffmpeg_log_level="error")
    count = 0
    try:
        with progress_bar(description, total, quiet=not progress) as bar:
            for image in images:
                image = np.asarray(image)
                if suffix != ".gif" and (image.shape[0] % 2 or image.shape[1] % 2):
                    raise InputError(f"video frames need an even width and height, got {image.shape[1]}x{image.shape[0]}")
                writer.append_data(image)
                count += 1
                bar.advance()
    finally:
        writer.close()
    return count

