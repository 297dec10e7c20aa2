"""``taichigran export RUN --format F``: a run's frames as a LAMMPS dump or extended XYZ."""

from __future__ import annotations

import os

from ..errors import ExitCode, InputError

NAME = "export"
HELP = "write a run's frames as a LAMMPS dump or extended XYZ (OVITO opens both)"
EXTENSIONS = {"lammps-dump": ".dump", "xyz": ".xyz"}


def add_arguments(p) -> None:
    p.add_argument("run", metavar="RUN", help="run directory or trajectory.h5")
    p.add_argument("--format", required=True, choices=tuple(EXTENSIONS))
    p.add_argument("--out", metavar="FILE", help="output file (default RUN/trajectory.dump or .xyz)")
    p.add_argument("--frames", metavar="SEL", help="all (default), K, or A:B[:C] (python slice of frame indices)")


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
    """Write the frames to a temporary file and rename it: a failure (a damaged frame, a full
    disk) leaves no partial output."""
    from ..io import lammps
    from ..io.h5md import TrajectoryReader
    from ..io.run_files import check_run_directory

    check_run_directory(args.run)
    with TrajectoryReader(args.run) as tr:
        if tr.n_frames == 0:
            raise InputError(f"{tr.path} holds no frames")
        frames = parse_frames(args.frames, tr.n_frames)
        out = args.out or os.path.join(os.path.dirname(os.path.abspath(tr.path)), "trajectory" + EXTENSIONS[args.format])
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
            raise InputError(f"cannot write {out}: {exc.strerror or exc}") from None
        finally:
            if os.path.exists(tmp):
                os.remove(tmp)
    print(f"exported {len(frames)} frame(s) of {tr.path} -> {out} ({args.format})")
    return ExitCode.OK
