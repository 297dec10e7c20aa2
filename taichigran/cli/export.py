"""``taichigran export RUN --format F``: a run's frames as a LAMMPS dump (also one for MDAnalysis),
extended XYZ or GSD."""

from __future__ import annotations

import os

from ..errors import ExitCode, InputError

NAME = "export"
HELP = "write a run's frames as a LAMMPS dump, extended XYZ or GSD (OVITO opens all three; MDAnalysis its own dump)"


def add_arguments(p) -> None:
    p.add_argument("run", metavar="RUN", help="run directory or trajectory.h5")
    from ..io.export import FORMATS

    p.add_argument("--format", required=True, choices=tuple(FORMATS))
    p.add_argument("--out", metavar="FILE", help="output file (default RUN/trajectory.dump, .xyz or .gsd)")
    p.add_argument("--frames", metavar="SEL", help="all (default), K, or A:B[:C] (python slice of frame indices)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")


def parse_frames(text: str | None, n: int):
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


def run(args) -> int:
    from ..io.export import FORMATS, export_trajectory
    from ..io.h5md import TrajectoryReader
    from ..io.run_files import check_run_directory
    from ..ui import track

    check_run_directory(args.run)
    with TrajectoryReader(args.run) as tr:
        if tr.n_frames == 0:
            raise InputError(f"{tr.path} holds no frames")
        frames = parse_frames(args.frames, tr.n_frames)
        out = args.out or os.path.join(os.path.dirname(os.path.abspath(tr.path)), "trajectory" + FORMATS[args.format])
        count = export_trajectory(tr, frames, out, args.format,
                                  track=lambda items, what: track(items, what, quiet=args.quiet))
        dt = tr.config().run.dt if args.format == "lammps-dump-mdanalysis" else None
    print(f"exported {count} frame(s) of {tr.path} -> {out} ({args.format})")
    if dt is not None:  # MDAnalysis' LAMMPSDUMP reader takes the time as step * dt [ps]
        print(f"open it with MDAnalysis.Universe({out!r}, dt={dt * 1e12:.12g})  (dt in ps; Angstrom, ps)")
    return ExitCode.OK
