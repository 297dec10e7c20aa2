"""``taichigran sandbox PRESET``: an interactive GGUI window running a preset live (needs a display)."""

from __future__ import annotations

import os

from .common import add_set_option, load_preset_with_overrides

NAME = "sandbox"
HELP = "interactive GGUI window running a preset live (needs a display)"
DESCRIPTION = ("Run a preset live in a window: act on the bed (tap, motion kind, gravity, pour, intruder, "
               "removal), pick spheres, plot, record videos, script it with --console, and save what it "
               "recorded as a run directory that `taichigran resume` continues.")


def add_arguments(p) -> None:
    p.add_argument("preset", metavar="PRESET", help="preset file or bundled preset name (e.g. presets/quick.toml)")
    add_set_option(p, help="override a config key (TOML value), repeatable, e.g. --set particles.count=2000")
    p.add_argument("--out", metavar="DIR",
                   help="folder for saved runs (run-NN), screenshots, videos and sandbox_log.txt "
                        "(default runs/PRESET_NAME-sandbox)")
    p.add_argument("--size", default="1280x800", help="window size WIDTHxHEIGHT (default 1280x800)")
    p.add_argument("--steps-per-frame", type=int, default=0,
                   help="time steps between redraws (0 = adapt: drawing takes a fifth of the wall time)")
    p.add_argument("--frames", type=int, default=0, help="quit after this many frames (0 = run until closed)")
    p.add_argument("--console", action="store_true",
                   help="a Python shell in this terminal, bound to the running simulation (sb, sim, state, cfg)")


def run(args) -> int:
    from ..errors import InputError
    from ..render.compose import parse_size
    from ..sandbox.window import run_sandbox

    cfg = load_preset_with_overrides(args.preset, args.set)
    size = parse_size(args.size)
    if args.steps_per_frame < 0 or args.frames < 0:
        raise InputError("--steps-per-frame and --frames must be >= 0")
    name = os.path.splitext(os.path.basename(os.path.normpath(args.preset)))[0]
    out = args.out or os.path.join("runs", f"{name}-sandbox")
    return run_sandbox(cfg, name=name, out=out, size=size, steps_per_frame=args.steps_per_frame,
                       max_frames=args.frames, console=args.console)
