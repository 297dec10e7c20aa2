"""``taichigran sandbox PRESET``: an interactive GGUI window running a preset live (needs a display)."""

from __future__ import annotations

NAME = "sandbox"
HELP = "interactive GGUI window running a preset live (needs a display)"


def add_arguments(p) -> None:
    p.add_argument("preset", metavar="PRESET", help="preset TOML file (e.g. presets/quick.toml)")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="override a config key, e.g. --set particles.count=2000 (repeatable)")
    p.add_argument("--size", default="1280x800", help="window size WIDTHxHEIGHT (default 1280x800)")
    p.add_argument("--screenshots", default=".", help="folder for screenshots (key P; default: current folder)")
    p.add_argument("--steps-per-frame", type=int, default=0,
                   help="time steps between redraws (0 = adapt: step as long as a redraw takes)")
    p.add_argument("--frames", type=int, default=0, help="quit after this many frames (0 = run until closed)")


def run(args) -> int:
    from ..app.sandbox import run_sandbox

    return run_sandbox(args)
