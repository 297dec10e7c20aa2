"""``taichigran analyze``: figures and ``summary.json`` from one run or an ensemble of runs.

>>> from taichigran.analysis.report import analyze
>>> summary = analyze(["runs/a_seed1", "runs/a_seed2"], out_dir="runs/analysis")

The steps have their own modules: :mod:`.grouping` reads the runs and forms the ensembles,
:mod:`.summary` computes each ensemble's statistics (the groups of summary.json and typed curves),
:mod:`.figure_choice` decides which figures the data allows and draws them with :mod:`.figures`.

Runs whose configurations differ only by ``run.seed`` (and by run-time settings: arch, threads,
output) form one ensemble: its curves are averaged and its uncertainties are the standard error
over runs (or bootstrap). Every figure is drawn only when the data allows it; the others are
listed in ``summary["figures"]["skipped"]`` with the reason.

Choices made here (all recorded in summary.json under "parameters" and "notes"):

- translational metrics (MSD at the fixed lag, exponents, plateau, MSD/rMSD, DWS) use the MSD in
  the container frame (its displacement u(t) subtracted), the lab frame when the run lacks the offset;
  the MSD at the fixed lag and the exponents are also given in the lab frame (positions as
  stored, the frame of LAMMPS ``compute msd`` and so of the paper's figures):
  ``msd_at_lag_lab``, ``exponent_lab``; the rMSD's exponents in ``exponent_rotational``;
- every packing fraction is given in all four definitions (:mod:`.packing`): Fig. 1a and the
  phi axis of Fig. 4 (``phi`` of ``msd_at_lag``) use the paper's (centres' bounding box), Fig.
  1b all; ``phi_at_waiting_times`` has every definition at each t_w; the compaction regimes
  (``phi_regimes``, :mod:`.compaction`) use the core definition (else bulk, else centres);
- the fixed lag (paper: 0.1 s) and the fit window (paper: dt > 0.5 s) fall back, for runs too
  short to reach them, to the longest lag reached and to the last decade of reached lags; the
  lag and window actually used label the figure and are written to the summary;
- the plateau MSD is the MSD where the local exponent is smallest, at the latest waiting time;
- the velocity-field figure subtracts the affine motion, each frame's mean particle velocity
  (docs/model.md section 7: figures, the paper's Fig. 5a), averaged over the last ``field_frames`` frames;
  :class:`~.fields.VelocityField` subtracts the container velocity by default (section 6);
- predicted DWS curves use the backscattering geometry by default (see :mod:`.dws`).
"""

from __future__ import annotations

import json
import os

import numpy as np

from ..errors import InputError
from ..io.files import written
from .dump import DumpRun
from .dws import DWS
from .ensemble import EnsembleAverage
from .experiment import ratios_at_experiment_lags, read_experiment_csv
from .exponents import lindemann_msd
from .figure_choice import FIGURE_FILES, FIGURES, draw_figures
from .grouping import DEFINITIONS, ensembles, load_run
from .summary import PHI_AXIS_DEFINITION, finite_or_none, summarize

__all__ = ["analyze", "FIGURES", "FIGURE_FILES", "DEFINITIONS", "DEFAULT_DWS"]

DEFAULT_DWS = {"geometry": "backscattering", "wavelength": 532e-9, "refractive_index": 1.0, "gamma": 2.0}


# ---- the analysis --------------------------------------------------------------------------------
def analyze(run_dirs, out_dir=None, figures="all", msd_lag: float = 0.1, fit_window=(0.5, None),
            dws: dict | None = None, error: str = "stderr", field_frames: int = 10, field_bins: int = 16,
            field_steps: int | None = None, experiment_phi=None, experiment_msd=None, track=None) -> dict:
    """Analyse runs, write the figures and ``summary.json`` to ``out_dir``; return the summary.

    run_dirs: run directories (or trajectory.h5 files, or LAMMPS dumps as :class:`~.dump.DumpRun`); out_dir: default RUN_DIR/analysis for
    one run, else COMMON_PARENT/analysis; figures: "all" or a subset of
    phi, msd, rmsd, parameter, fields, dws; msd_lag [s]: the fixed lag of Fig. 4 (paper 0.1 s);
    fit_window (lo, hi) [s] of the exponent fits (paper dt > 0.5 s); dws: parameters of
    :class:`~taichigran.analysis.dws.DWS` (default backscattering, 532 nm, n = 1, gamma = 2);
    error: "stderr" or "bootstrap" across runs; field_frames: the last frames averaged in
    the velocity fields; field_bins: bins across x; field_steps: the velocity fields' window in
    time steps instead (the paper: 200); experiment_phi, experiment_msd: measured curves (CSV
    files, :mod:`.experiment`) drawn on Figs. 1 and 3, with MSD_sim/MSD_exp and rMSD/MSD_exp at
    the experiment's lags in each group's "experiment"; track: ``track(items, description)``
    iterates over the runs read, the ensembles summarized and the figures drawn, showing the
    progress (such as :func:`taichigran.ui.track`; default plain iteration)."""
    if isinstance(run_dirs, (str, os.PathLike, DumpRun)):
        run_dirs = [run_dirs]
    run_dirs = [p if isinstance(p, DumpRun) else os.fspath(p) for p in run_dirs]
    if not run_dirs:
        raise InputError("no run directory given")
    wanted = _parse_figures(figures)
    if not (msd_lag > 0):
        raise InputError(f"msd_lag must be positive, got {msd_lag!r}")
    if field_steps is not None and not (int(field_steps) >= 1):
        raise InputError(f"field_steps must be >= 1, got {field_steps!r}")
    experiment = {kind: read_experiment_csv(path, kind) for kind, path in (("phi", experiment_phi), ("msd", experiment_msd))
                  if path is not None}
    dws_params = dict(DEFAULT_DWS if dws is None else dws)
    dws_model = DWS(**dws_params)
    averager = EnsembleAverage(error=error)

    track = track or (lambda items, description: items)
    runs = [load_run(p) for p in track(run_dirs, "reading runs")]
    if out_dir is None:
        dirs = [r.data.directory for r in runs]
        out_dir = os.path.join(dirs[0] if len(dirs) == 1 else os.path.commonpath([os.path.abspath(d) for d in dirs]), "analysis")
    out_dir = os.fspath(out_dir)
    try:
        os.makedirs(out_dir, exist_ok=True)
    except OSError as exc:
        raise InputError(f"cannot create the output folder {out_dir}: {exc.strerror}") from None

    notes = []
    for r in runs:
        notes.extend(f"{r.label}: {n}" for n in r.notes)
    groups = ensembles(runs)
    diameter = next((r.diameter for r in runs if r.diameter), None)
    lind = lindemann_msd(diameter) if diameter else None
    results = [summarize(i, g, averager, msd_lag, fit_window, dws_model, notes)
               for i, g in track(list(enumerate(groups)), "ensembles")]
    if "msd" in experiment:
        for r in results:
            r.summary["experiment"] = _experiment_ratios(experiment["msd"], r)
    written, skipped = draw_figures(wanted, results, groups, out_dir, lind, msd_lag, fit_window, dws_model,
                                    field_frames, field_bins, notes, experiment=experiment,
                                    field_steps=None if field_steps is None else int(field_steps), track=track)
    notes = list(dict.fromkeys(notes))  # unique, in order

    summary = {
        "runs": [os.path.abspath(p.path if isinstance(p, DumpRun) else p) for p in run_dirs],
        "out_dir": os.path.abspath(out_dir),
        "n_runs": len(runs),
        "groups": [r.summary for r in results],
        "figures": {"written": written, "skipped": skipped},
        "parameters": {
            "msd_lag": msd_lag,
            "fit_window": list(fit_window),
            "phi_axis_definition": PHI_AXIS_DEFINITION,
            "error": error,
            "lindemann_msd": lind,
            "field_steps": field_steps,
            "experiment": {kind: c.path for kind, c in experiment.items()},
            "diameter": diameter,
            "dws": {**dws_model._params(), "k0": dws_model.k0, "linear_coefficient": dws_model.linear_coefficient},
        },
        "notes": notes,
    }
    _write_json(os.path.join(out_dir, "summary.json"), summary)
    if len(results) > 1:  # a summary.json per ensemble too: ensembles/NN_LABEL/summary.json
        for i, r in enumerate(results):
            folder = os.path.join(out_dir, "ensembles", f"{i:02d}_{_slug(r.summary['label'])}")
            os.makedirs(folder, exist_ok=True)
            one = {**summary, "runs": r.summary["runs"], "n_runs": r.summary["n_runs"], "groups": [r.summary]}
            _write_json(os.path.join(folder, "summary.json"), one)
    return _jsonable(summary)


def _write_json(path: str, data: dict) -> None:
    """``path`` whole or not at all (a full disk: a WriteError naming it, the old file kept)."""
    with written(path) as tmp:
        with open(tmp, "w") as fh:
            json.dump(_jsonable(data), fh, indent=2)


def _experiment_ratios(curve, result) -> dict | None:
    """MSD_sim/MSD_exp (the frame of the metrics, ``msd_frame``) and rMSD/MSD_exp at the measured
    lags, per waiting time, for one ensemble (None without an MSD)."""
    msd = result.msd
    if msd is None:
        return None
    rmsd = msd.curve("rotational") if msd.has_rotation() else None
    return {"file": curve.path, "lags": curve.x, "msd_exp": curve.y,
            "msd_frame": "container" if msd.kind == "translational_container" else "lab",
            "at_waiting_times": ratios_at_experiment_lags(curve, msd.lags, msd.waiting_times, msd.translational, rmsd)}


def _slug(label: str) -> str:
    """A folder name from an ensemble label ("A = 3e-05 m, Gamma = 1.21, xmu = 0" -> "A_3e-05_m_Gamma_1.21_xmu_0")."""
    return "_".join("".join(c if c.isalnum() or c in ".-" else " " for c in label).split())


# ---- helpers ----------------------------------------------------------------------------------
def _parse_figures(figures):
    if figures is None or figures == "all":
        return set(FIGURES)
    names = figures.split(",") if isinstance(figures, str) else list(figures)
    names = {n.strip() for n in names if n.strip()}
    if "all" in names:
        return set(FIGURES)
    bad = sorted(names - set(FIGURES))
    if bad:
        raise InputError(f"unknown figure {bad[0]!r}; choose all or from {', '.join(FIGURES)}")
    return names


def _jsonable(obj):
    if isinstance(obj, dict):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return [_jsonable(v) for v in obj.tolist()]
    if isinstance(obj, (np.floating, float)):
        return finite_or_none(obj)
    if isinstance(obj, (np.integer,)):
        return int(obj)
    if isinstance(obj, np.bool_):
        return bool(obj)
    return obj
