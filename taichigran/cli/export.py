"""``taichigran export RUN --format F``: a run's frames as a LAMMPS dump (also one for MDAnalysis),
extended XYZ or GSD."""

from __future__ import annotations

import os

from ..errors import ExitCode, InputError
from .common import frame_indices

NAME = "export"
HELP = "write a run's frames as a LAMMPS dump, extended XYZ or GSD (OVITO opens all three; MDAnalysis its own dump)"


def add_arguments(p) -> None:
    p.add_argument("run", metavar="RUN", help="run directory or trajectory.h5")
    from ..io.export import FORMATS

    p.add_argument("--format", required=True, choices=tuple(FORMATS))
    p.add_argument("--out", metavar="FILE", help="output file (default RUN/trajectory.dump, .xyz or .gsd)")
    p.add_argument("--frames", metavar="SEL",
                   help="all (default), K (negative from the end), first, last, or A:B[:C] (python slice of frame indices)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")


def run(args) -> int:
    from ..io.export import FORMATS, export_trajectory
    from ..io.h5md import TrajectoryReader
    from ..io.run_files import check_run_directory
    from ..ui import track

    check_run_directory(args.run)
    with TrajectoryReader(args.run) as tr:
        if tr.n_frames == 0:
            raise InputError(f"{tr.path} holds no frames")
        frames = frame_indices(args.frames or "all", tr.n_frames, "--frames")
        out = args.out or os.path.join(os.path.dirname(os.path.abspath(tr.path)), "trajectory" + FORMATS[args.format])
        count = export_trajectory(tr, frames, out, args.format,
                                  track=lambda items, what: track(items, what, quiet=args.quiet))
        dt = tr.config().run.dt if args.format == "lammps-dump-mdanalysis" else None
    print(f"exported {count} frame(s) of {tr.path} -> {out} ({args.format})")
    if dt is not None:  # MDAnalysis' LAMMPSDUMP reader takes the time as step * dt [ps]
        print(f"open it with MDAnalysis.Universe({out!r}, dt={dt * 1e12:.12g})  (dt in ps; Angstrom, ps)")
    return ExitCode.OK
