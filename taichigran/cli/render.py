"""``taichigran render RUN_DIR``: frames of a run as PNG images or a video (works without a display)."""

from __future__ import annotations

import os

from ..errors import ExitCode, InputError
from .common import frame_indices, numbers

NAME = "render"
HELP = "render frames of a run as PNG images or a video (works without a display)"
DESCRIPTION = HELP


def add_arguments(p) -> None:
    from ..config import ARCHS
    from ..render.camera import VIEWS
    from ..render.colors import COLOR_MODES

    p.add_argument("run_dir", metavar="RUN_DIR", help="run directory (or its trajectory.h5)")
    p.add_argument("--frame", default=None,
                   help="frame index (negative from the end), first, last, all, or START:STOP[:STEP] "
                        "(default: last for images, all for --video)")
    p.add_argument("--out", default=None,
                   help="PNG to write (several frames: '{index}' in the name, or _NNNNN is appended); "
                        "default RUN_DIR/render/frame_NNNNN.png unless --video is given")
    p.add_argument("--video", default=None, help="video file to write (.mp4, .mkv, .mov, .avi, .webm, .gif)")
    p.add_argument("--fps", type=float, default=10.0, help="video frames per second (default 10)")
    p.add_argument("--color", default="height", choices=list(COLOR_MODES), help="colour mode (default height)")
    p.add_argument("--range", default=None, metavar="VMIN,VMAX", help="colour range in SI units (default: from the frames)")
    p.add_argument("--cmap", default=None, help="matplotlib colour map (default: per colour mode)")
    p.add_argument("--cut", action="append", default=[], metavar="AXIS=VALUE",
                   help="remove the spheres with AXIS > VALUE [m] (x=, y=, z=; 'x<VALUE' removes the other side); repeatable")
    p.add_argument("--camera", default="iso", help=f"view: {', '.join(VIEWS)}, or AZIMUTH,ELEVATION in degrees (default iso)")
    p.add_argument("--fov", type=float, default=20.0, help="vertical field of view [degrees] (default 20)")
    p.add_argument("--size", default="1280x720", help="image size WIDTHxHEIGHT in pixels (default 1280x720)")
    p.add_argument("--backend", default="auto", choices=["auto", "ggui", "raster"],
                   help="auto: GGUI when a Vulkan device works, else the Taichi rasterizer")
    p.add_argument("--arch", default="cpu", choices=list(ARCHS), help="Taichi arch for rendering (default cpu)")
    p.add_argument("--no-overlay", action="store_true", help="no colour bar and no time/phi label")
    p.add_argument("--quiet", action="store_true", help="no progress bar")


def _parse_range(text):
    if text is None:
        return None
    lo, hi = numbers(text, "--range", count=2)
    if not hi > lo:
        raise InputError(f"bad --range '{text}': VMAX must be larger than VMIN")
    return lo, hi


def _png_paths(out: str | None, run_dir: str, indices: list[int]) -> list[str]:
    if out is None:
        base = run_dir if os.path.isdir(run_dir) else os.path.dirname(os.path.abspath(run_dir))
        out = os.path.join(base, "render", "frame_{index:05d}.png")
    if not out.lower().endswith(".png"):
        raise InputError(f"--out '{out}' must be a .png file name")
    if "{" in out:
        try:
            return [out.format(index=i) for i in indices]
        except (KeyError, IndexError, ValueError):
            raise InputError(f"--out '{out}': the only placeholder allowed is {{index}}") from None
    if len(indices) == 1:
        return [out]
    stem = out[:-4]
    return [f"{stem}_{i:05d}.png" for i in indices]


def _sample(indices: list[int], k: int = 8) -> list[int]:
    if len(indices) <= k:
        return list(indices)
    picks = {indices[round(j * (len(indices) - 1) / (k - 1))] for j in range(k)}
    return sorted(picks)


def run(args) -> int:
    """Write PNG(s) and/or a video of the selected frames."""
    from rich.console import Console

    from ..io.run_files import check_run_directory
    from ..render.backends import get_renderer
    from ..render.camera import parse_view
    from ..render.compose import FrameRenderer, parse_size
    from ..render.frames import Trajectory
    from ..render.scene import parse_cuts
    from ..render.video import check_video_path, write_video

    console = Console(stderr=True, soft_wrap=True, highlight=False)
    size = parse_size(args.size)
    parse_view(args.camera)
    cuts = parse_cuts(args.cut)
    color_range = _parse_range(args.range)
    if args.video is not None:
        check_video_path(args.video)
        if not args.fps > 0:
            raise InputError(f"--fps must be positive, got {args.fps:g}")
        if not args.video.lower().endswith(".gif") and (size[0] % 2 or size[1] % 2):
            raise InputError(f"--size {args.size}: video frames need an even width and height")
    check_run_directory(args.run_dir)
    with Trajectory(args.run_dir) as traj:
        indices = frame_indices(args.frame if args.frame is not None else ("all" if args.video else "last"), len(traj), "--frame")
        if not indices:
            raise InputError(f"--frame {args.frame} selects no frames (the trajectory has {len(traj)})")
        pngs = _png_paths(args.out, args.run_dir, indices) if (args.out or not args.video) else []
        renderer = get_renderer(args.backend, arch=args.arch)
        try:
            fr = FrameRenderer(renderer, size=size, color=args.color, cuts=cuts, view=args.camera,
                               color_range=color_range, cmap=args.cmap, overlay=not args.no_overlay, fov=args.fov)
            fr.prepare([traj[i] for i in _sample(indices)], reference=traj[0])
            note = f" (GGUI unavailable: {renderer.fallback_reason})" if renderer.fallback_reason else ""
            console.print(f"rendering {len(indices)} frame(s) with the {renderer.name} back-end: {renderer.description}{note}")

            def images():
                for k, i in enumerate(indices):
                    image = fr.render(traj[i])
                    if pngs:
                        _write_png(pngs[k], image)
                    yield image

            if args.video is not None:
                os.makedirs(os.path.dirname(os.path.abspath(args.video)), exist_ok=True)
                n = write_video(args.video, images(), fps=args.fps, total=len(indices), progress=not args.quiet)
                console.print(f"wrote {args.video} ({n} frames, {args.fps:g} fps)")
            else:
                _consume(images(), len(indices), progress=not args.quiet and len(indices) > 1)
            if pngs:
                console.print(f"wrote {pngs[0]}" if len(pngs) == 1 else f"wrote {len(pngs)} images {pngs[0]} .. {pngs[-1]}")
        finally:
            renderer.close()
    return ExitCode.OK


def _write_png(path: str, image) -> None:
    from PIL import Image  # pillow comes with matplotlib

    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    Image.fromarray(image).save(path)


def _consume(images, total: int, progress: bool) -> None:
    from ..ui import track

    for _ in track(images, "rendering", total=total, quiet=not progress):
        pass
