"""``taichigran resume DIR``: continue an interrupted run from its checkpoint."""

from __future__ import annotations

import argparse

from .common import quiet_taichi
from .run import finish

NAME = "resume"
HELP = "continue an interrupted run from its checkpoint"
DESCRIPTION = ("Continue the run in DIR from checkpoint.h5; the result is bitwise identical to an uninterrupted "
               "run. A damaged checkpoint or trajectory ends with exit 2 and leaves every file as it was "
               "(config.toml is not read: the checkpoint holds the configuration).")


def add_arguments(p) -> None:
    p.add_argument("run_dir", metavar="DIR")
    p.add_argument("--quiet", action="store_true")
    p.add_argument("--allow-changed-hooks", action="store_true",
                   help="resume although a hook's module file changed since the run started (its copy is in DIR/hooks/)")
    p.add_argument("--analyze", action=argparse.BooleanOptionalAction, default=None,
                   help="analyze at the end (default: what the run was started with, output.analyze)")


def run(args) -> int:
    from ..run.runner import Run

    quiet_taichi(args.quiet)
    resumed = Run.resume(args.run_dir, quiet=args.quiet, allow_changed_code=args.allow_changed_hooks)
    analyze = resumed.cfg.output.analyze if args.analyze is None else args.analyze
    return finish(resumed.execute(), analyze, args.quiet)
