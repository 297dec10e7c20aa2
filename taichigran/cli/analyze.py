"""``taichigran analyze RUN_DIR...``: the paper's figures and summary.json (numpy and matplotlib, no Taichi)."""

from __future__ import annotations

import os

from ..errors import ExitCode, InputError
from .common import numbers

NAME = "analyze"
HELP = "figures and summary.json from run directories"
DESCRIPTION = ("Write the paper's figures (PNG, PDF) and summary.json for one run or an ensemble of runs "
               "(runs differing only by seed are averaged).")


def add_arguments(p) -> None:
    from ..analysis.dws import GEOMETRIES
    from ..analysis.report import DEFAULT_DWS, FIGURES

    p.add_argument("run_dirs", nargs="+", metavar="RUN_DIR",
                   help="run directories (or their trajectory.h5), sweep directories (their done members), or LAMMPS dump files")
    p.add_argument("--out", metavar="DIR", default=None, help="output folder (default RUN_DIR/analysis)")
    p.add_argument("--figures", default="all",
                   help=f"all, or a comma-separated subset of {','.join(FIGURES)} (default all)")
    p.add_argument("--msd-lag", type=float, default=0.1, metavar="S", help="fixed lag of Fig. 4 [s] (default 0.1)")
    p.add_argument("--fit-min", type=float, default=0.5, metavar="S", help="exponent fits over lags >= S [s] (default 0.5)")
    p.add_argument("--fit-max", type=float, default=None, metavar="S", help="and <= S [s] (default none)")
    p.add_argument("--error", choices=("stderr", "bootstrap"), default="stderr", help="ensemble uncertainty")
    p.add_argument("--dws-geometry", choices=GEOMETRIES, default=DEFAULT_DWS["geometry"])
    p.add_argument("--wavelength", type=float, default=DEFAULT_DWS["wavelength"], metavar="M", help="laser wavelength [m] (default 532e-9)")
    p.add_argument("--refractive-index", type=float, default=DEFAULT_DWS["refractive_index"], help="medium index (default 1, air)")
    p.add_argument("--dws-gamma", type=float, default=DEFAULT_DWS["gamma"], help="backscattering gamma (default 2)")
    p.add_argument("--thickness", type=float, default=None, metavar="M", help="sample thickness L [m] (transmission)")
    p.add_argument("--lstar", type=float, default=None, metavar="M", help="transport mean free path l* [m] (transmission)")
    p.add_argument("--dws-c", type=float, default=None, metavar="C", help="C [1/m^2] (linear geometry)")
    p.add_argument("--field-frames", type=int, default=10, metavar="K", help="frames averaged in the velocity fields")
    p.add_argument("--quiet", action="store_true", help="no progress bars")
    p.add_argument("--field-steps", type=int, default=None, metavar="N",
                   help="average the velocity fields over the frames of the last N time steps instead (the paper: 200)")
    p.add_argument("--experiment-phi", default=None, metavar="CSV",
                   help="measured phi(t) drawn on Fig. 1: a CSV file with the header t_s,phi (SI units)")
    p.add_argument("--experiment-msd", default=None, metavar="CSV",
                   help="measured MSD(lag) drawn on Fig. 3, ratios in summary.json: a CSV file with the header lag_s,msd_m2 (SI units)")
    d = p.add_argument_group("LAMMPS dumps", "a dump has no container motion and no recorded observables: the "
                             "packing fractions and the MSD are computed from its snapshots")
    d.add_argument("--dt", type=float, default=None, metavar="S",
                   help="the LAMMPS time step [s]: times = (step - first step) dt (default: the dump's ITEM: TIME; "
                        "needed for a dump without it)")
    d.add_argument("--amplitude", type=float, default=None, metavar="M",
                   help="container motion w = A sin(2 pi f t + phase): A [m] (default: w from the dump's box zlo)")
    d.add_argument("--frequency", type=float, default=None, metavar="HZ", help="f [Hz] of the container motion")
    d.add_argument("--phase", type=float, default=0.0, metavar="RAD", help="phase [rad] of the container motion (default 0)")
    d.add_argument("--box", default=None, metavar="XLO,XHI,YLO,YHI,ZLO,ZHI",
                   help="the container at rest [m] (default the dump's box of each snapshot)")
    d.add_argument("--waiting-times", default=None, metavar="S,S,..",
                   help="MSD waiting times [s] (default four over the first half of the dump)")


def dws_parameters(args) -> dict:
    """The keyword arguments of :class:`taichigran.analysis.dws.DWS` from the --dws-* options."""
    g = args.dws_geometry
    if g == "backscattering":
        return {"geometry": g, "wavelength": args.wavelength, "refractive_index": args.refractive_index, "gamma": args.dws_gamma}
    if g == "transmission":
        return {"geometry": g, "wavelength": args.wavelength, "refractive_index": args.refractive_index,
                "thickness": args.thickness, "transport_mean_free_path": args.lstar}
    return {"geometry": g, "coefficient": args.dws_c}


def run(args) -> int:
    from ..ui import track
    from ..sweep.analysis import expand_run_dirs

    paths = expand_run_dirs(args.run_dirs)
    dumps = {path: dump_run(path, args)
             for path in track([p for p in paths if is_dump(p)], "reading LAMMPS dumps", quiet=args.quiet)}
    runs = [dumps.get(path, path) for path in paths]
    if all(isinstance(r, str) for r in runs):
        given = [f"--{name.replace('_', '-')}" for name in ("dt", "amplitude", "frequency", "box", "waiting_times")
                 if getattr(args, name) is not None]
        if given:
            raise InputError(f"{', '.join(given)}: only for LAMMPS dumps, and no RUN_DIR is one")
    return analyze_and_report(runs, out_dir=args.out, figures=args.figures, msd_lag=args.msd_lag,
                              fit_window=(args.fit_min, args.fit_max), dws=dws_parameters(args), error=args.error,
                              field_frames=args.field_frames, field_steps=args.field_steps,
                              experiment_phi=args.experiment_phi, experiment_msd=args.experiment_msd,
                              quiet=args.quiet)


def is_dump(path) -> bool:
    """Whether ``path`` is a LAMMPS dump text file."""
    from ..io.lammps import file_kind

    return os.path.isfile(path) and file_kind(path) == "dump"


def dump_run(path, args):
    """The :class:`~taichigran.analysis.dump.DumpRun` of a dump file from the dump options."""
    from ..analysis.dump import DumpRun, SinusoidalMotion

    if (args.amplitude is None) != (args.frequency is None):
        raise InputError("the container motion needs both --amplitude and --frequency")
    motion = None if args.amplitude is None else SinusoidalMotion(args.amplitude, args.frequency, args.phase)
    box = None if args.box is None else numbers(args.box, "--box", count=6)
    tws = None if args.waiting_times is None else numbers(args.waiting_times, "--waiting-times")
    return DumpRun(path, dt=args.dt, motion=motion, box=box, waiting_times=tws)


def analyze_and_report(run_dirs, quiet: bool = False, **options) -> int:
    """:func:`taichigran.analysis.report.analyze` on checked run directories (and
    :class:`~taichigran.analysis.dump.DumpRun` dumps), with progress bars unless ``quiet``, then
    a list of what it wrote on stdout. ``options``: analyze's keyword arguments (its defaults
    where absent)."""
    from ..analysis.report import analyze
    from ..io.run_files import check_run_directory
    from ..ui import track

    for path in run_dirs:
        if isinstance(path, str):
            check_run_directory(path)
    try:
        summary = analyze(run_dirs, track=lambda items, what: track(items, what, quiet=quiet), **options)
    except OSError as exc:  # writing the figures or summary.json
        raise InputError(f"cannot write {exc.filename or 'the output'}: {exc.strerror or exc}") from None
    out = summary["out_dir"]
    print(f"analysis of {summary['n_runs']} run(s) in {len(summary['groups'])} ensemble(s) -> {out}")
    for name, paths in summary["figures"]["written"].items():
        print(f"  {name:10s} {os.path.basename(paths[0])} (+ .pdf)")
    for name, why in summary["figures"]["skipped"].items():
        print(f"  {name:10s} skipped: {why}")
    print(f"  summary    {os.path.join(out, 'summary.json')}")
    return ExitCode.OK
