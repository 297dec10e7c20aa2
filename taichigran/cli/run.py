"""``taichigran run PRESET``: run a preset into a run directory, then analyze it."""

from __future__ import annotations

import os
import sys

from ..errors import ExitCode
from .common import add_set_option, load_preset_with_overrides, quiet_taichi

NAME = "run"
HELP = "run a preset into a run directory"
DESCRIPTION = ("Run a preset (a TOML file or the name of a bundled preset) into a run directory: "
               "config.toml, log.txt, trajectory.h5 (H5MD), checkpoint.h5; then analyze it.")


def add_arguments(p) -> None:
    p.add_argument("preset", metavar="PRESET", help="preset file or bundled preset name (see: taichigran presets)")
    add_set_option(p, help="override a config key (TOML value), repeatable: section.key, hooks.NAME.params.KEY")
    p.add_argument("--out", metavar="DIR", help="run directory (default runs/PRESET_NAME)")
    p.add_argument("--overwrite", action="store_true", help="replace the run files in an existing directory")
    p.add_argument("--quiet", action="store_true", help="no progress display")
    p.add_argument("--no-analyze", action="store_true",
                   help="do not run taichigran analyze at the end (= --set output.analyze=false; a resume keeps it)")


def run(args) -> int:
    from ..run.runner import Run

    cfg = load_preset_with_overrides(args.preset, args.set)
    if args.no_analyze:  # stored with the run (config.toml, checkpoint), so that a resume does the same
        cfg = cfg.replace({"output.analyze": False})
    out = args.out or default_out(args.preset)
    quiet_taichi(args.quiet)
    result = Run.create(cfg, out, overwrite=args.overwrite, quiet=args.quiet).execute()
    return finish(result, cfg.output.analyze, args.quiet)


def default_out(preset: str) -> str:
    """runs/PRESET_NAME; for DIR/config.toml of an earlier run, runs/DIR-repeat."""
    stem = os.path.splitext(os.path.basename(os.path.normpath(preset)))[0]
    if stem == "config":
        stem = os.path.basename(os.path.dirname(os.path.abspath(preset))) + "-repeat"
    return os.path.join("runs", stem)


def finish(result, analyze: bool, quiet: bool) -> int:
    """The exit code of an executed run (or resume); with ``analyze``, analyzes a run that just finished."""
    if result.status == "complete" and not quiet:
        print(f"taichigran: {result.message} [{result.directory}]", file=sys.stderr)
    if result.status == "interrupted":
        print(f"taichigran: {result.message}; continue with: taichigran resume {result.directory}", file=sys.stderr)
        return ExitCode.INTERRUPTED
    if result.status == "done" and analyze:
        analyze_after_run(result.directory, quiet)
    return ExitCode.OK


def analyze_after_run(directory: str, quiet: bool = False) -> None:
    """``taichigran analyze DIRECTORY`` with its defaults (no progress bars when ``quiet``). Whatever goes wrong in it is reported
    in one line (a bug: its traceback goes to log.txt) and does not change the run's exit code:
    the run itself is complete."""
    from .analyze import analyze_and_report
    from ..errors import InputError, one_line

    try:
        code = analyze_and_report([directory], quiet=quiet)
    except ImportError as exc:
        print(f"taichigran: the analysis is not available ({one_line(exc)}); the run itself is complete", file=sys.stderr)
        return
    except InputError as exc:
        print(f"taichigran analyze: error: {one_line(exc)}", file=sys.stderr)
        code = ExitCode.INPUT
    except Exception as exc:  # a bug in the analysis must not hide that the run itself is complete
        import traceback

        with open(os.path.join(directory, "log.txt"), "a", encoding="utf-8") as fh:
            fh.write("analysis failed:\n" + traceback.format_exc())
        print(f"taichigran analyze: {type(exc).__name__}: {one_line(exc)} (traceback in log.txt)", file=sys.stderr)
        code = 1
    if code:
        print(f"taichigran: the analysis failed (exit {int(code)}); the run is complete; retry with: "
              f"taichigran analyze {directory}", file=sys.stderr)
