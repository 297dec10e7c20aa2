"""The ``taichigran render`` and ``taichigran sandbox`` subcommands.

``register(subparsers)`` adds both to the main CLI's argparse subparsers; ``main(args)`` runs the
parsed arguments and returns the exit code (2 with one line on stderr for bad input). Also
runnable alone: ``python -m taichigran.render.cli render RUN_DIR ...``.
"""

from __future__ import annotations

import argparse
import os
import sys

from ..errors import InputError

RENDER_HELP = "render frames of a run as PNG images or a video (works without a display)"
SANDBOX_HELP = "interactive GGUI window running a preset live (needs a display)"


def register(subparsers) -> None:
    """Add the ``render`` and ``sandbox`` subcommands to an argparse subparsers object."""
    from ..config import ARCHS
    from .camera import VIEWS
    from .colors import COLOR_MODES

    p = subparsers.add_parser("render", help=RENDER_HELP, description=RENDER_HELP)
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
    p.set_defaults(func=main, render_command="render")

    s = subparsers.add_parser("sandbox", help=SANDBOX_HELP, description=SANDBOX_HELP)
    s.add_argument("preset", metavar="PRESET", help="preset TOML file (e.g. presets/quick.toml)")
    s.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="override a config key, e.g. --set particles.count=2000 (repeatable)")
    s.add_argument("--size", default="1280x800", help="window size WIDTHxHEIGHT (default 1280x800)")
    s.add_argument("--screenshots", default=".", help="folder for screenshots (key P; default: current folder)")
    s.add_argument("--steps-per-frame", type=int, default=0, help="time steps between redraws (0 = adapt: step as long as a redraw takes)")
    s.add_argument("--frames", type=int, default=0, help="quit after this many frames (0 = run until closed)")
    s.set_defaults(func=main, render_command="sandbox")


def main(args) -> int:
    """Run a parsed ``render`` or ``sandbox`` command; the exit code (2: bad input, one line)."""
    try:
        if getattr(args, "render_command", "render") == "sandbox":
            from ..app.sandbox import run_sandbox

            return run_sandbox(args)
        return render_command(args)
    except InputError as exc:
        print(f"taichigran {getattr(args, 'render_command', 'render')}: error: {exc}", file=sys.stderr)
        return 2


def _parse_range(text):
    if text is None:
        return None
    try:
        lo, hi = (float(v) for v in text.split(","))
    except ValueError:
        raise InputError(f"bad --range '{text}': expected VMIN,VMAX, e.g. 0,0.002") from None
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


def render_command(args) -> int:
    """``taichigran render``: write PNG(s) and/or a video of the selected frames."""
    from rich.console import Console

    from .backends import get_renderer
    from .compose import FrameRenderer, parse_size
    from .frames import Trajectory
    from .scene import parse_cuts
    from .video import check_video_path, write_video

    from .camera import parse_view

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
    with Trajectory(args.run_dir) as traj:
        indices = traj.frame_indices(args.frame if args.frame is not None else ("all" if args.video else "last"))
        if not indices:
            raise InputError(f"--frame {args.frame} selects no frames (the trajectory has {len(traj)})")
        pngs = _png_paths(args.out, args.run_dir, indices) if (args.out or not args.video) else []
        renderer = get_renderer(args.backend, arch=args.arch)
        try:
            note = f" (GGUI unavailable: {renderer.fallback_reason})" if renderer.fallback_reason else ""
            console.print(f"rendering {len(indices)} frame(s) with the {renderer.name} back-end: {renderer.description}{note}")
            fr = FrameRenderer(renderer, size=size, color=args.color, cuts=cuts, view=args.camera,
                               color_range=color_range, cmap=args.cmap, overlay=not args.no_overlay, fov=args.fov)
            fr.prepare([traj[i] for i in _sample(indices)], reference=traj[0])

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
    return 0


def _write_png(path: str, image) -> None:
    from PIL import Image  # pillow comes with matplotlib

    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    Image.fromarray(image).save(path)


def _consume(images, total: int, progress: bool) -> None:
    from .video import _progress

    with _progress(progress, total, "rendering") as advance:
        for _ in images:
            advance()


def build_parser() -> argparse.ArgumentParser:
    """A parser with just the render and sandbox subcommands (for ``python -m``)."""
    parser = argparse.ArgumentParser(prog="taichigran")
    register(parser.add_subparsers(dest="command", required=True))
    return parser


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main(build_parser().parse_args()))
