"""The ``taichigran`` command: one parser, one module per command, one map from errors to exit codes.

Every command is a module of this package with ``NAME``, ``HELP``, ``add_arguments(parser)`` and
``run(args) -> int``; :data:`COMMANDS` lists them. A command module imports only light things at
its top; what it needs to work (Taichi, matplotlib, the renderer, LAMMPS) it imports inside
``run``, so that ``presets`` and ``info`` never import Taichi, and only the chosen command's
``add_arguments`` is called. A command whose dependencies cannot be imported ends with one line
(exit 2) and does not affect the others.

Exit codes (:class:`taichigran.errors.ExitCode`): 0 done; 2 bad input (InputError) or a missing,
damaged or unreadable file (DamagedFileError, OSError; one line on stderr naming it, no traceback);
3 the simulation failed (blow-up; the last good checkpoint is kept); 130 interrupted (a checkpoint
is written during shaking).
"""

from __future__ import annotations

import argparse
import sys

from ..errors import REPORTED, ExitCode, exit_status
from . import analyze, bench, export, info, presets, render, resume, run, sandbox, sweep

#: the commands, in the order ``taichigran --help`` lists them
COMMANDS = (run, resume, presets, info, export, analyze, render, sandbox, sweep, bench)


class Parser(argparse.ArgumentParser):
    """argparse with its errors as one line and exit 2 (its convention, without the usage block)."""

    def error(self, message):
        self.exit(ExitCode.INPUT, f"{self.prog}: error: {message}\n")


def build_parser(only: str | None = None) -> argparse.ArgumentParser:
    """The parser of every command; ``only``: the one command whose options are added (the others
    are listed with their help line), None: all of them."""
    from .. import __version__

    parser = Parser(prog="taichigran", description="Taichi DEM of vibrated granular compaction: presets, runs, "
                    "H5MD output, (r)MSD, analysis and rendering.")
    parser.add_argument("--version", action="version", version=f"taichigran {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=Parser)
    for command in COMMANDS:
        p = sub.add_parser(command.NAME, help=command.HELP, description=getattr(command, "DESCRIPTION", command.HELP),
                           formatter_class=getattr(command, "FORMATTER", argparse.HelpFormatter))
        if only is None or only == command.NAME:
            command.add_arguments(p)
            p.set_defaults(handler=command.run)
    return parser


def _command_name(argv) -> str | None:
    """The command a command line asks for (its first positional word), if it is one."""
    first = next((a for a in argv if not a.startswith("-")), None)
    return first if first in {c.NAME for c in COMMANDS} else None


def main(argv=None) -> int:
    """Entry point of the console script (and of ``python -m taichigran``); returns the exit code."""
    argv = list(sys.argv[1:] if argv is None else argv)
    name = _command_name(argv)
    prefix = f"taichigran {name}" if name else "taichigran"
    try:
        parser = build_parser(only=name)
        args = parser.parse_args(argv)
        if not getattr(args, "handler", None):
            parser.print_help()
            return ExitCode.OK
        return int(args.handler(args) or 0)
    except REPORTED as exc:  # one line and an exit code (errors.exit_status)
        code, message = exit_status(exc)
        print(f"{prefix if code == ExitCode.INPUT else 'taichigran'}: {message}", file=sys.stderr)
        return code


__all__ = ["COMMANDS", "ExitCode", "build_parser", "main"]
