"""The ``taichigran`` command.

Subcommands of this module: ``run``, ``resume``, ``presets``, ``info``, ``export``. Those of the
other parts of the package plug in through a ``register(subparsers)`` function that adds a
parser and sets ``func`` (called with the parsed arguments, returning an exit code):
``taichigran.analysis.report`` (analyze), ``taichigran.render.cli`` (render, sandbox),
``taichigran.bench`` (bench). They are imported only when their command (or ``--help``) is asked
for, and a part that fails to import does not break the rest.

Exit codes: 0 done, 2 bad input (one line on stderr, no traceback), 3 the simulation failed
(blow-up; the last good checkpoint is kept), 130 interrupted (checkpoint written).

Taichi is imported only by ``run`` and ``resume``.
"""

from __future__ import annotations

import argparse
import contextlib
import glob
import importlib
import os
import sys

from .errors import InputError, SimulationError

EXIT_OK, EXIT_INPUT, EXIT_SIMULATION, EXIT_INTERRUPTED = 0, 2, 3, 130

PLUGINS = (
    ("taichigran.analysis.report", ("analyze",)),
    ("taichigran.render.cli", ("render", "sandbox")),
    ("taichigran.bench", ("bench",)),
)
OWN_COMMANDS = ("run", "resume", "presets", "info", "export")


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # one line, exit 2 (argparse's convention, without the usage block)
        self.exit(EXIT_INPUT, f"{self.prog}: error: {message}\n")


def _overrides(pairs) -> dict:
    from .config import parse_override

    out = {}
    for text in pairs or ():
        key, value = parse_override(text)
        out[key] = value
    return out


def _load(preset, sets):
    from .config import load_preset

    return load_preset(preset, overrides=_overrides(sets))


def _default_out(preset: str) -> str:
    stem = os.path.splitext(os.path.basename(os.path.normpath(preset)))[0]
    if stem == "config":  # DIR/config.toml of an earlier run
        stem = os.path.basename(os.path.dirname(os.path.abspath(preset))) + "-repeat"
    return os.path.join("runs", stem)


# ---- run / resume ---------------------------------------------------------------------------------------
def _taichi_banner(quiet: bool):
    """Taichi prints a version banner on import; --quiet turns it off (its one "Starting on
    arch" line at initialization cannot be switched off without hiding stdout from it)."""
    if quiet:
        os.environ.setdefault("ENABLE_TAICHI_HEADER_PRINT", "False")
    return contextlib.nullcontext()


def _cmd_run(args) -> int:
    from .run.runner import Run

    cfg = _load(args.preset, args.set)
    out = args.out or _default_out(args.preset)
    with _taichi_banner(args.quiet):
        run = Run.create(cfg, out, overwrite=args.overwrite, quiet=args.quiet)
    result = run.execute()
    return _finish(result, args, cfg)


def _cmd_resume(args) -> int:
    from .run.runner import Run

    with _taichi_banner(args.quiet):
        run = Run.resume(args.run_dir, quiet=args.quiet)
    result = run.execute()
    return _finish(result, args, run.cfg)


def _finish(result, args, cfg) -> int:
    if result.status == "complete" and not args.quiet:
        print(f"taichigran: {result.message} [{result.directory}]", file=sys.stderr)
    if result.status == "interrupted":
        print(f"taichigran: {result.message}; continue with: taichigran resume {result.directory}", file=sys.stderr)
        return EXIT_INTERRUPTED
    if result.status == "done" and not args.no_analyze and cfg.output.analyze:
        return _analyze_after_run(result.directory, args.quiet)
    return EXIT_OK


def _analyze_after_run(directory: str, quiet: bool) -> int:
    parser = _Parser(prog="taichigran")
    sub = parser.add_subparsers(dest="command")
    if not _register_plugin(sub, "taichigran.analysis.report"):
        print("taichigran: the analysis is not available; the run itself is complete", file=sys.stderr)
        return EXIT_OK
    args = parser.parse_args(["analyze", directory])
    try:
        code = args.func(args) or 0
    except InputError as exc:
        print(f"taichigran analyze: error: {_one_line(exc)}", file=sys.stderr)
        code = EXIT_INPUT
    except Exception as exc:  # a bug in the analysis must not hide that the run itself is complete
        import traceback

        with open(os.path.join(directory, "log.txt"), "a", encoding="utf-8") as fh:
            fh.write("analysis failed:\n" + traceback.format_exc())
        print(f"taichigran analyze: {type(exc).__name__}: {_one_line(exc)} (traceback in log.txt)", file=sys.stderr)
        code = 1
    if code:
        print(f"taichigran: the analysis failed (exit {code}); the run is complete; retry with: "
              f"taichigran analyze {directory}", file=sys.stderr)
    return EXIT_OK


# ---- presets / info -------------------------------------------------------------------------------------
def _fmt_seconds(s: float) -> str:
    if s < 90:
        return f"{s:.0f} s"
    if s < 5400:
        return f"{s / 60:.0f} min"
    if s < 172800:
        return f"{s / 3600:.1f} h"
    return f"{s / 86400:.1f} d"


def _fmt_bytes(b: float) -> str:
    for unit in ("B", "kB", "MB", "GB", "TB"):
        if b < 1000 or unit == "TB":
            return f"{b:.0f} {unit}" if unit == "B" else f"{b:.1f} {unit}"
        b /= 1000.0
    return ""


def _cmd_presets(args) -> int:
    from .config import load_preset, presets_dir
    from .run.plan import Plan

    paths = sorted(glob.glob(os.path.join(presets_dir(), "*.toml")))
    rows = []
    for path in paths:
        name = os.path.splitext(os.path.basename(path))[0]
        try:
            cfg = load_preset(path)
            plan = Plan.from_config(cfg)
        except InputError as exc:
            rows.append((name, "-", "-", "-", f"(invalid: {exc})"))
            continue
        sim_time = plan.settle_estimate + cfg.shaking.duration
        wall = plan.wall_time_estimate()
        rows.append((name, f"{cfg.particles.count:,}", f"{sim_time:.3g} s", "~" + _fmt_seconds(wall["total"]),
                     cfg.output.description))
    if not rows:
        print(f"no presets in {presets_dir()}")
        return EXIT_OK
    from rich.console import Console
    from rich.table import Table

    table = Table(title=f"presets in {presets_dir()}", title_justify="left", show_edge=False)
    for col, kw in (("name", {"style": "bold"}), ("N", {"justify": "right"}), ("simulated", {"justify": "right"}),
                    ("est. wall", {"justify": "right"}), ("description", {})):
        table.add_column(col, **kw)
    for row in rows:
        table.add_row(*row)
    Console(width=max(110, Console().width)).print(table)
    from .run.plan import seconds_per_step

    print(f"simulated = settling (estimated) + shaking; wall-time estimates: {seconds_per_step(cfg)[1]}")
    return EXIT_OK


def _cmd_info(args) -> int:
    from .model import stability
    from .run.plan import Plan

    cfg = _load(args.preset, args.set)
    plan = Plan.from_config(cfg)
    limit, spring = stability.stability_limit(cfg)
    wall = plan.wall_time_estimate()
    mem = plan.memory_bytes()
    o = cfg.output
    print(cfg.to_toml())
    lines = [
        ("description", o.description or "-"),
        ("particles", f"{cfg.particles.count:,}, d = {cfg.particles.diameter:g} m, box {cfg.box.size} m"),
        ("time step", f"dt = {cfg.run.dt:g} s; stability limit {limit:.3g} s ({spring} spring); "
                      f"dt / limit = {cfg.run.dt / limit:.2f}" + ("  UNSTABLE" if cfg.run.dt >= limit else "")),
        ("contact time", f"pair {stability.contact_time(cfg):.3g} s = {stability.contact_time(cfg) / cfg.run.dt:.0f} steps"),
        ("shaking", f"A = {cfg.shaking.amplitude:g} m, f = {cfg.shaking.frequency:g} Hz, Gamma = {cfg.gamma:.3g}, "
                    f"xmu = {cfg.contact.xmu:g} (wall {cfg.wall.xmu:g})"),
        ("steps", f"settle ~{plan.settle_steps_estimate:,} (~{plan.settle_estimate:.3g} s, at most "
                  f"{cfg.settle.max_time:g} s) + shake {plan.shake_steps:,} ({cfg.shaking.duration:g} s)"
                  if not cfg.initial.source else
                  f"shake {plan.shake_steps:,} ({cfg.shaking.duration:g} s), starting from {cfg.initial.source}"
                  + (f" at phi >= {cfg.initial.at_packing_fraction:g}" if cfg.initial.at_packing_fraction else "")),
        ("output", f"{plan.n_frames} frames (every {plan.frame_every:,} steps), {plan.n_observables:,} observable rows, "
                   f"(r)MSD at {len(plan.waiting_steps)} waiting times x {plan.n_lags} lags"),
        ("memory", f"~{_fmt_bytes(mem['total'])} (engine {_fmt_bytes(mem['engine'])}, (r)MSD {_fmt_bytes(mem['msd'])})"),
        ("disk", f"trajectory.h5 ~{_fmt_bytes(plan.disk_bytes())} (before compression)"),
        ("cost", f"~{_fmt_seconds(wall['total'])} wall ({wall['seconds_per_step'] * 1e3:.3g} ms per step, "
                 f"{wall['source']}; arch {cfg.run.arch}, threads {cfg.run.threads or 'all'})"),
    ]
    for note in plan.notes:
        lines.append(("note", note))
    width = max(len(k) for k, _ in lines)
    for k, v in lines:
        print(f"# {k:<{width}}  {v}")
    return EXIT_INPUT if cfg.run.dt >= limit else EXIT_OK


# ---- export ---------------------------------------------------------------------------------------------
def _parse_frames(text: str | None, n: int):
    """'all' / None, an index 'K', or a slice 'A:B[:C]' (negative counts from the end)."""
    if text in (None, "", "all"):
        return range(n)
    try:
        if ":" in text:
            parts = [int(p) if p.strip() else None for p in text.split(":")]
            if len(parts) > 3:
                raise ValueError
            return range(n)[slice(*parts)]
        k = int(text)
    except ValueError:
        raise InputError(f"--frames expects all, K or A:B[:C], got {text!r}") from None
    if not -n <= k < n:
        raise InputError(f"--frames {k} is out of range: the trajectory has {n} frames")
    return [k % n]


def _cmd_export(args) -> int:
    from .io import lammps
    from .io.h5md import TrajectoryReader

    ext = {"lammps-dump": ".dump", "xyz": ".xyz"}[args.format]
    src = args.run
    with TrajectoryReader(src) as tr:
        if tr.n_frames == 0:
            raise InputError(f"{tr.path} holds no frames")
        frames = _parse_frames(args.frames, tr.n_frames)
        out = args.out or os.path.join(os.path.dirname(os.path.abspath(tr.path)), "trajectory" + ext)
        folder = os.path.dirname(os.path.abspath(out))
        if not os.path.isdir(folder) or not os.access(folder, os.W_OK):
            raise InputError(f"cannot write {out}: {folder} is not a writable directory")
        ids = tr.ids + 1  # LAMMPS ids start at 1

        def gen():
            for i in frames:
                f = tr.frame(i)
                lo, hi = f.box_offset, f.box_offset + f.box_edges
                yield {"step": f.step, "time": f.time, "box": [[lo[k], hi[k]] for k in range(3)],
                       "position": f.position, "radius": tr.radius, "velocity": f.velocity,
                       "angular_velocity": f.angular_velocity, "id": ids}

        writer = lammps.write_dump if args.format == "lammps-dump" else lammps.write_xyz
        tmp = out + ".tmp"
        try:
            writer(tmp, gen())
            os.replace(tmp, out)
        except OSError as exc:
            if os.path.exists(tmp):
                os.remove(tmp)
            raise InputError(f"cannot write {out}: {exc.strerror or exc}") from None
        count = len(frames)
    print(f"exported {count} frame(s) of {tr.path} -> {out} ({args.format})")
    return EXIT_OK


# ---- parser ---------------------------------------------------------------------------------------------
_PLUGIN_ERRORS: dict = {}


def _register_plugin(subparsers, module: str) -> bool:
    try:
        mod = importlib.import_module(module)
        register = getattr(mod, "register")
    except Exception as exc:  # a missing or broken part must not break the CLI
        _PLUGIN_ERRORS[module] = _one_line(exc) or type(exc).__name__
        return False
    register(subparsers)
    return True


def build_parser(plugins: bool | str = True) -> argparse.ArgumentParser:
    """The argparse parser; ``plugins``: True registers every plug-in, a module name only that one,
    False none."""
    from . import __version__

    parser = _Parser(prog="taichigran", description="Taichi DEM of vibrated granular compaction: presets, runs, "
                     "H5MD output, (r)MSD, analysis and rendering.")
    parser.add_argument("--version", action="version", version=f"taichigran {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)

    p = sub.add_parser("run", help="run a preset into a run directory",
                       description="Run a preset (a TOML file or the name of a bundled preset) into a run directory: "
                       "config.toml, log.txt, trajectory.h5 (H5MD), checkpoint.h5; then analyze it.")
    p.add_argument("preset", metavar="PRESET", help="preset file or bundled preset name (see: taichigran presets)")
    p.add_argument("--set", action="append", metavar="KEY=VALUE", help="override a config key (TOML value), repeatable")
    p.add_argument("--out", metavar="DIR", help="run directory (default runs/PRESET_NAME)")
    p.add_argument("--overwrite", action="store_true", help="replace the run files in an existing directory")
    p.add_argument("--quiet", action="store_true", help="no progress display")
    p.add_argument("--no-analyze", action="store_true", help="do not run taichigran analyze at the end")
    p.set_defaults(func=_cmd_run)

    p = sub.add_parser("resume", help="continue an interrupted run from its checkpoint",
                       description="Continue the run in DIR from checkpoint.h5; the result is bitwise identical to "
                       "an uninterrupted run.")
    p.add_argument("run_dir", metavar="DIR")
    p.add_argument("--quiet", action="store_true")
    p.add_argument("--no-analyze", action="store_true")
    p.set_defaults(func=_cmd_resume)

    p = sub.add_parser("presets", help="list the bundled presets with N, simulated and estimated wall time")
    p.set_defaults(func=_cmd_presets)

    p = sub.add_parser("info", help="resolved config, stability limit, steps, memory and cost of a preset")
    p.add_argument("preset", metavar="PRESET")
    p.add_argument("--set", action="append", metavar="KEY=VALUE")
    p.set_defaults(func=_cmd_info)

    p = sub.add_parser("export", help="write a run's frames as a LAMMPS dump or extended XYZ (OVITO opens both)")
    p.add_argument("run", metavar="RUN", help="run directory or trajectory.h5")
    p.add_argument("--format", required=True, choices=("lammps-dump", "xyz"))
    p.add_argument("--out", metavar="FILE", help="output file (default RUN/trajectory.dump or .xyz)")
    p.add_argument("--frames", metavar="SEL", help="all (default), K, or A:B[:C] (python slice of frame indices)")
    p.set_defaults(func=_cmd_export)

    for module, _commands in PLUGINS:
        if plugins is True or plugins == module:
            _register_plugin(sub, module)
    return parser


def _plugins_for(argv) -> bool | str:
    """Which plug-ins a command line needs: none for this module's commands."""
    first = next((a for a in argv if not a.startswith("-")), None)
    if first in OWN_COMMANDS:
        return False
    for module, commands in PLUGINS:
        if first in commands:
            return module
    return True


def main(argv=None) -> int:
    """Entry point of the console script; returns the exit code."""
    argv = list(sys.argv[1:] if argv is None else argv)
    wanted = _plugins_for(argv)
    parser = build_parser(plugins=wanted)
    if isinstance(wanted, str) and wanted in _PLUGIN_ERRORS:
        first = next(a for a in argv if not a.startswith("-"))
        print(f"taichigran: error: the command '{first}' is not available: {wanted} cannot be imported "
              f"({_PLUGIN_ERRORS[wanted]})", file=sys.stderr)
        return EXIT_INPUT
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        first = next((a for a in argv if not a.startswith("-")), None)
        if first is not None:
            print(f"taichigran: error: the command '{first}' is not available in this installation", file=sys.stderr)
            return EXIT_INPUT
        parser.print_help()
        return EXIT_OK
    try:
        return int(args.func(args) or 0)
    except InputError as exc:
        print(f"taichigran: error: {_one_line(exc)}", file=sys.stderr)
        return EXIT_INPUT
    except SimulationError as exc:
        print(f"taichigran: simulation failed {_one_line(exc)}", file=sys.stderr)
        return EXIT_SIMULATION
    except KeyboardInterrupt:
        print("taichigran: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED


def _one_line(exc) -> str:
    return " ".join(str(exc).split())


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
