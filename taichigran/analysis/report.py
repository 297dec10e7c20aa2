"""``taichigran analyze``: figures and ``summary.json`` from one run or an ensemble of runs.

>>> from taichigran.analysis.report import analyze
>>> summary = analyze(["runs/a_seed1", "runs/a_seed2"], out_dir="runs/analysis")

Runs whose configurations differ only by ``run.seed`` (and by run-time settings: arch, threads,
output) form one ensemble: its curves are averaged and its uncertainties are the standard error
over runs (or bootstrap). Every figure is drawn only when the data allows it; the others are
listed in ``summary["figures"]["skipped"]`` with the reason.

Choices made here (all recorded in summary.json under "parameters" and "notes"):

- translational metrics (MSD at the fixed lag, exponents, plateau, MSD/rMSD, DWS) use the MSD in
  the container frame (w(t) subtracted from z), the lab frame when the run lacks the offset; at
  the paper's lag 0.1 s = 10 shaking periods both frames agree up to the particles' own motion;
- the fixed lag (paper: 0.1 s) and the fit window (paper: dt > 0.5 s) fall back, for runs too
  short to reach them, to the longest lag reached and to the last decade of reached lags; the
  lag and window actually used label the figure and are written to the summary;
- the plateau MSD is the MSD where the local exponent is smallest, at the latest waiting time;
- the velocity-field figure subtracts the affine motion, each frame's mean particle velocity
  (MODEL.md section 7, the paper's Fig. 5a), averaged over the last ``field_frames`` frames;
  :class:`~.fields.VelocityField` subtracts the container velocity by default (section 6);
- predicted DWS curves use the backscattering geometry by default (see :mod:`.dws`).
"""

from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass, field

import numpy as np

from ..errors import InputError
from .data import RunData
from .dws import DWS, GEOMETRIES, rotational_displacement
from .ensemble import EnsembleAverage, common_time_grid
from .exponents import PowerLawFit, Regimes, lindemann_msd, msd_at_lag
from .fields import VelocityField
from .msd import MSDCurves
from .packing import PackingFraction

FIGURES = ("phi", "msd", "rmsd", "parameter", "fields", "dws")
FIGURE_FILES = {
    "phi": "fig1_packing_fraction",
    "profile": "fig1b_solid_fraction_profile",
    "msd": "fig2_msd",
    "rmsd": "fig3_msd_rmsd",
    "parameter": "fig4_parameter",
    "fields": "fig5_velocity_fields",
    "dws": "fig6_dws_g1",
}
DEFINITIONS = ("centers", "surfaces", "bulk")
DEFAULT_DWS = {"geometry": "backscattering", "wavelength": 532e-9, "refractive_index": 1.0, "gamma": 2.0}
# configuration keys that do not change the physics of a run (ensemble members may differ in them)
_RUNTIME_KEYS = {("run", "seed"), ("run", "arch"), ("run", "threads")}
_RUNTIME_SECTIONS = {"output"}


@dataclass
class _Run:
    data: RunData
    label: str
    params: dict
    key: tuple
    diameter: float | None
    phi: dict = field(default_factory=dict)  # definition -> (time (T,), value (T,))
    curves: MSDCurves | None = None
    notes: list = field(default_factory=list)


# ---- loading -------------------------------------------------------------------------------------
def _run_params(cfg) -> dict:
    if cfg is None:
        return {"amplitude": None, "frequency": None, "gamma": None, "xmu": None, "wall_xmu": None,
                "dense_start": False, "seed": None, "start_packing_fraction": None}
    return {
        "amplitude": cfg.shaking.amplitude,
        "frequency": cfg.shaking.frequency,
        "gamma": cfg.gamma,
        "xmu": cfg.contact.xmu,
        "wall_xmu": cfg.wall.xmu,
        "dense_start": bool(cfg.initial.source),
        "seed": cfg.run.seed,
        "start_packing_fraction": cfg.initial.at_packing_fraction or None,
    }


def _ensemble_key(cfg, label) -> tuple:
    if cfg is None:
        return ("run", label)
    items = []
    for section, table in cfg.to_dict().items():
        if section in _RUNTIME_SECTIONS:
            continue
        for key, value in table.items():
            if (section, key) in _RUNTIME_KEYS:
                continue
            if section == "initial" and key == "from":
                value = bool(value)  # dense starts from different source runs still form one ensemble
            items.append((section, key, json.dumps(value)))
    return tuple(items)


def _load(path, frame_fallback: bool = True) -> _Run:
    data = RunData(path)
    cfg = data.config
    run = _Run(data=data, label=data.label, params=_run_params(cfg), key=_ensemble_key(cfg, data.label), diameter=None)
    if len(data.radius):
        run.diameter = 2.0 * float(np.mean(data.radius))
    elif cfg is not None:
        run.diameter = cfg.particles.diameter
    # packing fraction: recorded observables, else computed from the frames
    for d in DEFINITIONS:
        series = data.observable(f"packing_fraction_{d}")
        if series is not None:
            t, v = np.asarray(series.time, float), np.asarray(series.value, float).reshape(-1)
            ok = np.isfinite(t) & (t >= 0) & np.isfinite(v)
            if ok.sum() >= 1:
                run.phi[d] = (t[ok], v[ok])
    if not run.phi and data.has_frames:
        fr = data.frames(fields=())
        pf = PackingFraction().compute(fr.position, fr.radius, fr.box_lo, fr.box_hi)
        ok = np.isfinite(fr.time) & (fr.time >= 0)
        for d in DEFINITIONS:
            run.phi[d] = (fr.time[ok], np.atleast_1d(getattr(pf, d))[ok])
        run.notes.append("packing fractions computed from the frames (no /observables/packing_fraction_*)")
    # (r)MSD: the on-the-fly accumulation, else the frames
    msd = data.msd
    if msd is not None and msd.translational is not None and np.any(np.isfinite(msd.translational)):
        run.curves = MSDCurves.from_on_the_fly(msd, run.diameter)
    elif frame_fallback and data.has_frames and data.n_frames() >= 3:
        shaking = data.frame_times() >= 0
        if shaking.sum() >= 3:
            fr = data.frames(np.nonzero(shaking)[0])
            tws = _frame_waiting_times(fr.time, cfg)
            try:
                run.curves = MSDCurves.from_frames(fr, waiting_times=tws)
                run.notes.append("MSD computed from the stored frames (no /observables/msd)")
            except InputError as exc:
                run.notes.append(f"no MSD from the frames: {exc}")
    return run


def _frame_waiting_times(times, cfg):
    t0, t1 = float(times[0]), float(times[-1])
    if cfg is not None:
        tws = [t for t in cfg.output.msd_waiting_times if t0 <= t <= t0 + 0.5 * (t1 - t0)]
        if tws:
            return tws
    return list(np.linspace(t0, t0 + 0.5 * (t1 - t0), 4))


# ---- grouping ---------------------------------------------------------------------------------
def _group_label(params, tex: bool) -> str:
    a, g, mu = params["amplitude"], params["gamma"], params["xmu"]
    if a is None:
        return ""
    if tex:
        text = rf"$A$ = {a:.2g} m, $\Gamma$ = {g:.2f}, $x_\mu$ = {mu:g}"
    else:
        text = f"A = {a:.2g} m, Gamma = {g:.2f}, xmu = {mu:g}"
    if params["dense_start"]:
        phi0 = params.get("start_packing_fraction")
        text += f", from phi = {phi0:.3f}" if (phi0 and not tex) else (rf", from $\phi$ = {phi0:.3f}" if phi0 else ", dense start")
    return text


def _groups(runs):
    order, groups = [], {}
    for r in runs:
        if r.key not in groups:
            groups[r.key] = []
            order.append(r.key)
        groups[r.key].append(r)
    out = [groups[k] for k in order]
    # paper's colour order: the largest amplitude first
    out.sort(key=lambda g: -(g[0].params["amplitude"] or 0.0))
    return out


# ---- per-ensemble quantities -----------------------------------------------------------------------
def _stat(values, averager) -> dict:
    v = np.asarray([x for x in values if x is not None and np.isfinite(x)], float)
    if len(v) == 0:
        return {"mean": None, "error": None, "n_runs": 0}
    if len(v) == 1:
        return {"mean": float(v[0]), "error": None, "n_runs": 1}
    avg = averager.compute(v[:, None])
    return {"mean": float(avg.mean[0]), "error": _f(avg.error[0]), "n_runs": int(len(v))}


def _f(x):
    if x is None:
        return None
    try:
        x = float(x)
    except (TypeError, ValueError):
        return None
    return x if math.isfinite(x) else None


def _translational_kind(curves: MSDCurves) -> str:
    c = curves.get("translational_container")
    if c is not None and np.any(np.isfinite(c)):
        return "translational_container"
    return "translational"


def _stack_curves(group, notes):
    """The group's runs with MSD curves on the first one's (waiting time, lag) grid."""
    with_curves = [r for r in group if r.curves is not None]
    if not with_curves:
        return []
    ref = with_curves[0].curves
    same = []
    for r in with_curves:
        c = r.curves
        if c.lags.shape == ref.lags.shape and c.waiting_times.shape == ref.waiting_times.shape \
                and np.allclose(c.lags, ref.lags, rtol=1e-6) and np.allclose(c.waiting_times, ref.waiting_times, atol=1e-9):
            same.append(r)
        else:
            notes.append(f"{r.label}: MSD lags or waiting times differ from {with_curves[0].label}; left out of the ensemble MSD")
    return same


def _mean_curves(members, kind, averager):
    stack = [r.curves.get(kind) for r in members if r.curves.get(kind) is not None]
    if not stack:
        return None, None
    if len(stack) == 1:
        return np.asarray(stack[0], float), None
    avg = averager.compute(np.stack(stack))
    return np.asarray(avg.mean), np.asarray(avg.error)


def _fit_window(lags_reached, window):
    """The window actually used and a note when the requested one is out of reach."""
    lo, hi = window
    lags_reached = np.asarray(lags_reached, float)
    if len(lags_reached) == 0:
        return window, None
    top = lags_reached.max()
    n_in = np.sum((lags_reached >= (lo or 0) * (1 - 1e-9)) & (lags_reached <= (hi if hi is not None else np.inf) * (1 + 1e-9)))
    if n_in >= 3:
        return window, None
    used = (top / 10.0, top)
    return used, (f"fewer than 3 lags in the fit window dt >= {lo:g} s (longest lag {top:.3g} s); "
                  f"fitted over the last decade of lags [{used[0]:.3g}, {used[1]:.3g}] s")


def _same_window(a, b) -> bool:
    return all((x is None and y is None) or (x is not None and y is not None and abs(x - y) <= 1e-9 * max(abs(y), 1e-300))
               for x, y in zip(a, b))


def _window_label(window) -> str:
    lo, hi = window
    if hi is None:
        return rf"$\Delta t \geq$ {lo:.3g} s"
    return rf"{lo:.3g} s $\leq \Delta t \leq$ {hi:.3g} s"


# ---- the analysis --------------------------------------------------------------------------------
def analyze(run_dirs, out_dir=None, figures="all", msd_lag: float = 0.1, fit_window=(0.5, None),
            dws: dict | None = None, error: str = "stderr", field_frames: int = 10, field_bins: int = 16) -> dict:
    """Analyse runs, write the figures and ``summary.json`` to ``out_dir``; return the summary.

    run_dirs: run directories (or trajectory.h5 files); out_dir: default RUN_DIR/analysis for
    one run, else COMMON_PARENT/analysis; figures: "all" or a subset of
    phi, msd, rmsd, parameter, fields, dws; msd_lag [s]: the fixed lag of Fig. 4 (paper 0.1 s);
    fit_window (lo, hi) [s] of the exponent fits (paper dt > 0.5 s); dws: parameters of
    :class:`~taichigran.analysis.dws.DWS` (default backscattering, 532 nm, n = 1, gamma = 2);
    error: "stderr" or "bootstrap" across runs; field_frames: the last frames averaged in
    the velocity fields; field_bins: bins across x."""
    if isinstance(run_dirs, (str, os.PathLike)):
        run_dirs = [run_dirs]
    run_dirs = [os.fspath(p) for p in run_dirs]
    if not run_dirs:
        raise InputError("no run directory given")
    wanted = _parse_figures(figures)
    if not (msd_lag > 0):
        raise InputError(f"msd_lag must be positive, got {msd_lag!r}")
    dws_params = dict(DEFAULT_DWS if dws is None else dws)
    dws_model = DWS(**dws_params)
    averager = EnsembleAverage(error=error)

    runs = [_load(p) for p in run_dirs]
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
    groups = _groups(runs)
    diameter = next((r.diameter for r in runs if r.diameter), None)
    lind = lindemann_msd(diameter) if diameter else None

    # the fixed lag actually used (paper 0.1 s), shared by all ensembles
    # the fixed lag actually used (paper 0.1 s), shared by all ensembles: the requested one, or,
    # when some waiting time does not reach it, the longest lag that every waiting time reaches
    reach = []
    for r in runs:
        if r.curves is None:
            continue
        c = r.curves.get(_translational_kind(r.curves))
        for row in c:
            ok = np.isfinite(row) & (row > 0)
            if ok.sum() >= 2:
                reach.append(float(r.curves.lags[ok].max()))
    lag_used = msd_lag
    if reach and min(reach) < msd_lag * (1 - 1e-9):
        lag_used = min(reach)
        notes.append(f"the fixed lag {msd_lag:g} s is not reached at every waiting time (shortest reach "
                     f"{lag_used:.3g} s); the MSD at a fixed lag is reported at {lag_used:.3g} s")

    summary_groups, prepared = [], []
    for index, group in enumerate(groups):
        gs, prep = _analyze_group(index, group, averager, lag_used, fit_window, dws_model, notes)
        prep["summary"] = gs
        summary_groups.append(gs)
        prepared.append(prep)

    written, skipped = {}, {}
    _draw_figures(wanted, prepared, groups, out_dir, lind, lag_used, dws_model, written, skipped,
                  field_frames, field_bins, notes, fit_window)
    notes = list(dict.fromkeys(notes))  # unique, in order

    summary = {
        "runs": [os.path.abspath(p) for p in run_dirs],
        "out_dir": os.path.abspath(out_dir),
        "n_runs": len(runs),
        "groups": summary_groups,
        "figures": {"written": written, "skipped": skipped},
        "parameters": {
            "msd_lag_requested": msd_lag,
            "msd_lag": lag_used,
            "fit_window_requested": list(fit_window),
            "error": error,
            "lindemann_msd": lind,
            "diameter": diameter,
            "dws": {**dws_model._params(), "k0": dws_model.k0, "linear_coefficient": dws_model.linear_coefficient},
        },
        "notes": notes,
    }
    with open(os.path.join(out_dir, "summary.json"), "w") as fh:
        json.dump(_jsonable(summary), fh, indent=2)
    return _jsonable(summary)


def _analyze_group(index, group, averager, lag_used, fit_window, dws_model, notes):
    first = group[0]
    params = first.params
    label = _group_label(params, tex=False) or first.label
    tex = _group_label(params, tex=True) or first.label
    gs = {
        "label": label,
        "runs": [r.data.directory for r in group],
        "n_runs": len(group),
        "parameters": {k: v for k, v in params.items() if k != "seed"},
        "seeds": [r.params["seed"] for r in group],
    }
    prep = {"index": index, "label": tex, "params": params, "group": group}

    # packing fraction (mean over runs on a common time grid)
    phi_mean, phi_err, final = {}, {}, {}
    grid = None
    for d in DEFINITIONS:
        series = [r.phi[d] for r in group if d in r.phi]
        if not series:
            continue
        final[d] = _stat([float(v[-1]) for _, v in series], averager)
        if all(len(t) >= 2 for t, _ in series):
            try:
                g, values = common_time_grid(series)
            except InputError:
                continue
            if grid is None:
                grid = g
            if len(g) != len(grid) or not np.allclose(g, grid):
                values = np.stack([np.interp(grid, g, v) for v in values])
            if len(values) > 1:
                avg = averager.compute(values)
                phi_mean[d], phi_err[d] = np.asarray(avg.mean), np.asarray(avg.error)
            else:
                phi_mean[d], phi_err[d] = values[0], None
    gs["final_phi"] = final
    prep["phi"] = None if grid is None else {"time": grid, "mean": phi_mean, "error": phi_err}

    # (r)MSD
    members = _stack_curves(group, notes)
    gs["msd_source"] = members[0].curves.source if members else None
    gs["msd_at_lag"] = []
    gs["exponent"] = []
    gs["plateau_msd"] = None
    gs["regimes"] = None
    gs["msd_rmsd_ratio"] = None
    gs["dws"] = None
    prep["curves"] = None
    if not members:
        return gs, prep
    ref = members[0].curves
    kind = _translational_kind(ref)
    gs["msd_frame"] = "container" if kind == "translational_container" else "lab"
    lags, tws = ref.lags, ref.waiting_times
    mean = {k: _mean_curves(members, k, averager) for k in ref.curves}
    phi_w = None
    if all(r.curves.packing_fraction is not None for r in members):
        phi_w = np.mean(np.stack([np.asarray(r.curves.packing_fraction, float) for r in members]), axis=0)
    elif prep["phi"] is not None and "centers" in prep["phi"]["mean"]:
        phi_w = np.interp(tws, prep["phi"]["time"], prep["phi"]["mean"]["centers"])
    prep["curves"] = {"lags": lags, "waiting_times": tws, "mean": mean, "phi_w": phi_w, "kind": kind}

    window_notes = set()
    for w, tw in enumerate(tws):
        per_run = [np.asarray(r.curves.get(kind)[w], float) for r in members]
        at_lag = _stat([msd_at_lag(lags, c, lag_used) for c in per_run], averager)
        reached = lags[np.isfinite(mean[kind][0][w])] if np.any(np.isfinite(mean[kind][0][w])) else np.zeros(0)
        window, note = _fit_window(reached, fit_window)
        if note:
            window_notes.add(note)
        fits = [PowerLawFit(window, min_points=3).compute(lags, c) for c in per_run]
        alphas = [f.alpha for f in fits]
        if len(members) > 1:
            alpha = _stat(alphas, averager)
        else:
            alpha = {"mean": _f(fits[0].alpha), "error": _f(fits[0].alpha_error), "n_runs": 1}
        pw = _f(phi_w[w]) if phi_w is not None else None
        gs["msd_at_lag"].append({"waiting_time": float(tw), "phi": pw, "lag": lag_used, **at_lag})
        gs["exponent"].append({"waiting_time": float(tw), "phi": pw, "window": list(window),
                               "n_points": int(fits[0].n_points), "alpha": alpha["mean"],
                               "alpha_error": alpha["error"], "n_runs": alpha["n_runs"]})
    notes.extend(sorted(window_notes))

    # plateau and regimes at the latest waiting time that has a curve
    last = _last_finite(mean[kind][0])
    if last is not None:
        reg = Regimes().compute(lags, mean[kind][0][last])
        plateaus = [Regimes().compute(lags, r.curves.get(kind)[last]).plateau for r in members]
        pst = _stat(plateaus, averager) if len(members) > 1 else {"mean": _f(reg.plateau), "error": None, "n_runs": 1}
        gs["plateau_msd"] = {"waiting_time": float(tws[last]), "lag": _f(reg.plateau_lag),
                             "mean": _f(reg.plateau), "error": pst["error"], "n_runs": len(members)}
        gs["regimes"] = {"waiting_time": float(tws[last]), **reg.as_dict()}

    # MSD / rMSD and the DWS link
    rot = mean.get("rotational", (None, None))[0]
    if rot is not None and np.any(np.nan_to_num(rot) > 0):
        ratios = []
        for w, tw in enumerate(tws):
            vals = []
            for r in members:
                m = msd_at_lag(lags, r.curves.get(kind)[w], lag_used)
                q = msd_at_lag(lags, r.curves.get("rotational")[w], lag_used)
                vals.append(m / q if (np.isfinite(m) and np.isfinite(q) and q > 0) else np.nan)
            ratios.append({"waiting_time": float(tw), "lag": lag_used, **_stat(vals, averager)})
        median = None
        if last is not None:
            m_last, q_last = mean[kind][0][last], rot[last]
            ok = np.isfinite(m_last) & np.isfinite(q_last) & (q_last > 0) & (m_last > 0)
            median = _f(np.median(m_last[ok] / q_last[ok])) if ok.any() else None
        gs["msd_rmsd_ratio"] = {
            "at_lag": ratios,
            "median_over_lags": median,
            "waiting_time": None if last is None else float(tws[last]),
        }
    elif params["xmu"] == 0:
        notes.append(f"{label}: frictionless (xmu = 0): no rotation, the rMSD and MSD/rMSD are undefined")
    if last is not None:
        sources = {"translational": mean[kind][0]}
        if rot is not None and np.any(np.nan_to_num(rot) > 0) and ref.diameter:
            sources["rotational"] = rotational_displacement(rot, ref.diameter)
        bp = mean.get("body_point", (None, None))[0]
        if bp is not None and np.any(np.nan_to_num(bp) > 0):
            sources["body_point"] = bp
        g1 = {src: dws_model.g1_of(c) for src, c in sources.items()}
        decays = {src: np.atleast_1d(dws_model.compute(lags, c).decay_time) for src, c in sources.items()}
        gs["dws"] = {
            "waiting_time": float(tws[last]),
            "decay_time": {src: _f(d[last]) for src, d in decays.items()},
            "decay_time_per_waiting_time": {src: [_f(x) for x in d] for src, d in decays.items()},
        }
        prep["g1"] = {"lags": lags, "waiting_times": tws, "g1": g1}
    return gs, prep


def _last_finite(curves):
    for w in range(len(curves) - 1, -1, -1):
        if np.sum(np.isfinite(curves[w]) & (curves[w] > 0)) >= 3:
            return w
    return None


# ---- figures -------------------------------------------------------------------------------------
def _draw_figures(wanted, prepared, groups, out_dir, lind, lag_used, dws_model, written, skipped,
                  field_frames, field_bins, notes, fit_window):
    from . import figures as fg

    def stem(name):
        return os.path.join(out_dir, FIGURE_FILES[name])

    if "phi" in wanted:
        entries = [{"label": p["label"], "index": p["index"], "n_runs": len(p["group"]), **p["phi"]}
                   for p in prepared if p["phi"] is not None and len(p["phi"]["time"]) >= 2]
        if entries:
            written["phi"] = fg.figure_packing_fraction(entries, stem("phi"))
        else:
            skipped["phi"] = "no packing-fraction time series with two or more points"
        profiles = _profiles(groups)
        if profiles:
            written["profile"] = fg.figure_profile(profiles, stem("profile"))
        else:
            skipped["profile"] = "no stored frames to compute the solid-fraction profile from"

    with_curves = [p for p in prepared if p["curves"] is not None]
    if "msd" in wanted:
        entries = []
        plain = [p for p in with_curves if not p["params"]["xmu"] and not p["params"]["dense_start"]]
        for p in plain or with_curves:
            c = p["curves"]
            lab = c["mean"].get("translational", (None, None))[0]
            cont = c["mean"].get("translational_container", (None, None))[0]
            if lab is None and cont is None:
                continue
            entries.append({"label": p["label"], "index": p["index"], "lags": c["lags"],
                            "waiting_times": c["waiting_times"], "lab": lab if lab is not None else cont,
                            "container": cont if lab is not None else None})
        if entries and any(np.sum(np.isfinite(e["lab"]) & (e["lab"] > 0)) >= 2 for e in entries):
            written["msd"] = fg.figure_msd(entries, stem("msd"), lindemann=lind)
        else:
            skipped["msd"] = "no MSD curves (no /observables/msd and fewer than 3 frames)"

    if "rmsd" in wanted:
        rot = [p for p in with_curves if _has_rot(p)]
        if rot:
            entries, inset = [], []
            amplitudes = {p["params"]["amplitude"] for p in rot}
            frictionless = [p for p in with_curves if not _has_rot(p) and p["params"]["xmu"] == 0]
            matching = [p for p in frictionless if p["params"]["amplitude"] in amplitudes]
            for p in rot + (matching or frictionless):
                c = p["curves"]
                kind = "dense" if p["params"]["dense_start"] else ("frictional" if _has_rot(p) else "frictionless")
                rmsd = c["mean"].get("rotational", (None, None))[0] if _has_rot(p) else None
                entries.append({"label": p["label"], "kind": kind, "lags": c["lags"], "waiting_times": c["waiting_times"],
                                "msd": c["mean"][c["kind"]][0], "rmsd": rmsd})
                if p in rot and p["phi"] is not None and "centers" in p["phi"]["mean"] and c["phi_w"] is not None:
                    ref = p["params"].get("start_packing_fraction")
                    inset.append({"time": p["phi"]["time"], "phi": p["phi"]["mean"]["centers"], "kind": kind,
                                  "marker_times": c["waiting_times"], "marker_phi": c["phi_w"], "reference": ref})
            if any(e["kind"] == "dense" for e in entries):
                refs = [p["params"].get("start_packing_fraction") for p in rot if p["params"]["dense_start"]]
                if inset and refs and refs[0]:
                    inset[0]["reference"] = refs[0]
            written["rmsd"] = fg.figure_msd_rmsd(entries, stem("rmsd"), inset=inset or None)
        else:
            skipped["rmsd"] = "no run with rotation (all runs frictionless, xmu = 0, or no rotational MSD recorded)"

    if "parameter" in wanted:
        points = _parameter_points(prepared)
        if len(points) >= 2:
            requested = [pt for pt in points if _same_window(pt["window"], fit_window)]
            if len(requested) == len(points):
                wl = "fit over " + _window_label(fit_window)
            elif requested:
                wl = "fit over " + _window_label(fit_window) + ", else the last lag decade"
            else:
                wl = "fit over the last decade of lags reached"
            written["parameter"] = fg.figure_parameter(points, stem("parameter"), lag_used, wl, lind)
        else:
            skipped["parameter"] = "needs at least two waiting times with a packing fraction and an MSD at the fixed lag"

    if "fields" in wanted:
        field, title, reason = _field(groups, field_frames, field_bins)
        if field is not None:
            written["fields"] = fg.figure_fields(field, stem("fields"), title)
            if field.angular_velocity_xz is None:
                notes.append("velocity fields: no angular velocities stored; only the translational panel drawn")
        else:
            skipped["fields"] = reason

    if "dws" in wanted:
        entries = [{"label": p["label"], "index": p["index"], **p["g1"]} for p in prepared if p.get("g1")]
        if entries:
            written["dws"] = fg.figure_dws(entries, stem("dws"), dws_model.describe())
        else:
            skipped["dws"] = "no MSD curves to predict g1 from"


def _has_rot(p) -> bool:
    c = p["curves"]
    r = c["mean"].get("rotational", (None, None))[0]
    return r is not None and np.any(np.nan_to_num(r) > 0)


def _parameter_points(prepared):
    points = []
    for p in prepared:
        gs = p.get("summary")
        if gs is None:
            continue
        for at, ex in zip(gs["msd_at_lag"], gs["exponent"]):
            if at["phi"] is None or (at["mean"] is None and ex["alpha"] is None):
                continue
            points.append({"phi": at["phi"], "msd": at["mean"] if at["mean"] is not None else np.nan,
                           "msd_error": at["error"], "alpha": ex["alpha"] if ex["alpha"] is not None else np.nan,
                           "alpha_error": ex["alpha_error"], "gamma": p["params"]["gamma"],
                           "frictional": bool(p["params"]["xmu"]), "window": ex["window"],
                           "ensemble": p["index"], "waiting_time": at["waiting_time"]})
    return points


def _profiles(groups):
    from .figures import waiting_time_colors

    run = groups[0][0]
    if not run.data.has_frames:
        return []
    times = run.data.frame_times()
    shaking = np.nonzero(np.isfinite(times) & (times >= 0))[0]
    picks = [int(shaking[0]), int(shaking[-1])] if len(shaking) >= 2 else ([0] if len(times) else [])
    colors = waiting_time_colors(len(picks), "Blues")
    out = []
    for k, c in zip(picks, colors):
        fr = run.data.frames(np.array([k]), fields=())
        lo = fr.box_lo[0] if fr.box_lo is not None else None
        hi = fr.box_hi[0] if fr.box_hi is not None else None
        pf = PackingFraction().compute(fr.position[0], fr.radius, lo, hi)
        prof = pf.profile
        floor = prof.bin_edges[0]
        z1, z2 = pf.bulk_range
        out.append({"label": rf"$t$ = {fr.time[0]:.3g} s, $\phi_\mathrm{{bulk}}$ = {pf.bulk:.3f}", "height": np.asarray(prof.bin_centers) - floor,
                    "fraction": prof.solid_fraction, "diameter": prof.diameter,
                    "plateau": (z1 - floor, z2 - floor, pf.bulk), "color": c})
    return out


def _field(groups, field_frames, field_bins):
    candidates = [g[0] for g in groups if g[0].params["xmu"]] + [g[0] for g in groups]
    for run in candidates:
        if not run.data.has_frames:
            continue
        n = run.data.n_frames()
        k = max(1, min(int(field_frames), n))
        fr = run.data.frames(np.arange(n - k, n), fields=("velocity", "angular_velocity"))
        if fr is None or fr.velocity is None:
            continue
        omega = fr.angular_velocity
        if omega is not None and not np.any(omega != 0):
            omega = None
        f = VelocityField(bins=field_bins, subtract="affine").compute(
            fr.position, fr.velocity, omega, fr.container_velocity,
            None if fr.box_lo is None else fr.box_lo[-1], None if fr.box_hi is None else fr.box_hi[-1])
        title = f"{run.label}: mean over {k} frames, t = {fr.time[0]:.3g}..{fr.time[-1]:.3g} s"
        return f, title, None
    return None, None, "no stored frames with velocities"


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
        return _f(obj)
    if isinstance(obj, (np.integer,)):
        return int(obj)
    if isinstance(obj, np.bool_):
        return bool(obj)
    return obj
