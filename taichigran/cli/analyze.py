"""``taichigran analyze RUN_DIR...``: the paper's figures and summary.json (numpy and matplotlib, no Taichi)."""

from __future__ import annotations

import os

from ..errors import ExitCode, InputError

NAME = "analyze"
HELP = "figures and summary.json from run directories"
DESCRIPTION = ("Write the paper's figures (PNG, PDF) and summary.json for one run or an ensemble of runs "
               "(runs differing only by seed are averaged).")


def add_arguments(p) -> None:
    from ..analysis.dws import GEOMETRIES
    from ..analysis.report import DEFAULT_DWS, FIGURES

    p.add_argument("run_dirs", nargs="+", metavar="RUN_DIR", help="run directories (or their trajectory.h5), or sweep directories (their done members)")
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
    from ..sweep.analysis import expand_run_dirs

    return analyze_and_report(expand_run_dirs(args.run_dirs), out_dir=args.out, figures=args.figures, msd_lag=args.msd_lag,
                              fit_window=(args.fit_min, args.fit_max), dws=dws_parameters(args), error=args.error,
                              field_frames=args.field_frames)


def analyze_and_report(run_dirs, **options) -> int:
    """:func:`taichigran.analysis.report.analyze` on checked run directories, then a list of what
    it wrote on stdout. ``options``: analyze's keyword arguments (its defaults where absent)."""
    from ..analysis.report import analyze
    from ..io.run_files import check_run_directory

    for path in run_dirs:
        check_run_directory(path)
    try:
        summary = analyze(run_dirs, **options)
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
