"""Which of the paper's figures the data allows, and what each one draws.

:func:`draw_figures` builds the entries of :mod:`.figures` from the ensemble results
(:class:`~.summary.EnsembleResult`) and the runs, draws every wanted figure the data allows and
says why it skipped the others.
"""

from __future__ import annotations

import dataclasses
import os

import numpy as np

from . import figures as fg
from .fields import VelocityField
from .figure_style import waiting_time_colors
from .packing import PackingFraction
from .summary import PHI_AXIS_DEFINITION
from .user_observables import entries_of, figure_observables

#: the figures ``analyze(figures=...)`` chooses from
FIGURES = ("phi", "msd", "rmsd", "parameter", "fields", "dws", "observables")
#: file stems of the figures (``profile`` comes with ``phi``)
FIGURE_FILES = {
    "phi": "fig1_packing_fraction",
    "profile": "fig1b_solid_fraction_profile",
    "msd": "fig2_msd",
    "rmsd": "fig3_msd_rmsd",
    "parameter": "fig4_parameter",
    "fields": "fig5_velocity_fields",
    "dws": "fig6_dws_g1",
    "observables": "observables",
}


def draw_figures(wanted, results, ensembles, out_dir, lindemann, lag_used, fit_window, dws_model,
                 field_frames, field_bins, notes, experiment=None, field_steps=None, track=None) -> tuple[dict, dict]:
    """Draw the ``wanted`` figures into ``out_dir``; returns (written: name -> [png, pdf],
    skipped: name -> reason). ``results``: one :class:`~.summary.EnsembleResult` per ensemble;
    ``experiment``: {"phi", "msd"} -> :class:`~.experiment.ExperimentCurve` or None, drawn on
    Figs. 1 and 3; ``field_steps``: the Fig. 5 window in time steps (else ``field_frames``);
    track: ``track(items, description)`` iterates over the figure names as they are drawn
    (default plain iteration)."""
    experiment = experiment or {}
    written, skipped = {}, {}

    def stem(name):
        return os.path.join(out_dir, FIGURE_FILES[name])

    with_msd = [r for r in results if r.msd is not None]
    names = [name for name in FIGURES if name in wanted]
    for name in (names if track is None else track(names, "figures")):
        _draw(name, written, skipped, stem, results, ensembles, with_msd, lindemann, lag_used, fit_window, dws_model,
              field_frames, field_bins, notes, experiment, field_steps, set(wanted) != set(FIGURES))
    return written, skipped


def _draw(name, written, skipped, stem, results, ensembles, with_msd, lindemann, lag_used, fit_window, dws_model,
          field_frames, field_bins, notes, experiment, field_steps, by_name) -> None:
    """Draw the figure ``name`` into ``written`` (or say in ``skipped`` why not; by_name: the
    figures were asked for by name, not as "all")."""
    if name == "phi":
        entries = [fg.PhiEntry(label=r.label, index=r.index, n_runs=len(r.ensemble.runs), time=r.phi.time,
                               mean=r.phi.mean, error=r.phi.error)
                   for r in results if r.phi is not None and len(r.phi.time) >= 2]
        if entries:
            written["phi"] = fg.figure_packing_fraction(entries, stem("phi"), experiment=experiment.get("phi"),
                                                        definition=PHI_AXIS_DEFINITION)
        else:
            skipped["phi"] = "no packing-fraction time series with two or more points"
        profiles = _profiles(ensembles)
        if profiles:
            written["profile"] = fg.figure_profile(profiles, stem("profile"))
        else:
            skipped["profile"] = "no stored frames to compute the solid-fraction profile from"

    if name == "msd":
        entries = []
        plain = [r for r in with_msd if not r.params.xmu and not r.params.dense_start]
        for r in plain or with_msd:
            lab, cont = r.msd.curve("translational"), r.msd.curve("translational_container")
            if lab is None and cont is None:
                continue
            entries.append(fg.MSDEntry(label=r.label, index=r.index, lags=r.msd.lags, waiting_times=r.msd.waiting_times,
                                       lab=lab if lab is not None else cont, container=cont if lab is not None else None))
        if entries and any(np.sum(np.isfinite(e.lab) & (e.lab > 0)) >= 2 for e in entries):
            written["msd"] = fg.figure_msd(entries, stem("msd"), lindemann=lindemann)
        else:
            skipped["msd"] = "no MSD curves (no /observables/msd and fewer than 3 frames)"

    if name == "rmsd":
        rot = [r for r in with_msd if r.msd.has_rotation()]
        if rot:
            entries, inset = _msd_rmsd_entries(rot, with_msd)
            written["rmsd"] = fg.figure_msd_rmsd(entries, stem("rmsd"), inset=inset, experiment=experiment.get("msd"))
        else:
            if experiment.get("msd") is not None:
                notes.append("the measured MSD is drawn on Fig. 3, which needs a run with rotation: not drawn")
            skipped["rmsd"] = "no run with rotation (all runs frictionless, xmu = 0, or no rotational MSD recorded)"

    if name == "parameter":
        points, fallback = _parameter_points(results)
        if len(points) >= 2:
            wl = "fit over " + (_window_label(fit_window) if not fallback else "the last decade of lags reached "
                                "(no waiting time reaches " + _window_label(fit_window) + ")")
            written["parameter"] = fg.figure_parameter(points, stem("parameter"), lag_used, wl, lindemann,
                                                       phi_definition=PHI_AXIS_DEFINITION)
        else:
            skipped["parameter"] = "needs at least two waiting times with a packing fraction and an MSD at the fixed lag"

    if name == "fields":
        field, title, reason = _field(ensembles, field_frames, field_bins, field_steps, notes)
        if field is not None:
            written["fields"] = fg.figure_fields(field, stem("fields"), title)
            if field.angular_velocity_xz is None:
                notes.append("velocity fields: no angular velocities stored; only the translational panel drawn")
        else:
            skipped["fields"] = reason

    if name == "dws":
        entries = [fg.G1Entry(label=r.label, index=r.index, lags=r.g1.lags, waiting_times=r.g1.waiting_times, g1=r.g1.g1)
                   for r in results if r.g1 is not None]
        if entries:
            written["dws"] = fg.figure_dws(entries, stem("dws"), dws_model.describe())
        else:
            skipped["dws"] = "no MSD curves to predict g1 from"

    if name == "observables":  # the user observables ([hooks] observable), where there are any
        entries = entries_of(ensembles)
        if entries:
            written["observables"] = figure_observables(entries, stem("observables"))
        elif by_name:
            skipped["observables"] = "no user observables in the runs (a preset's [hooks.NAME] observable)"


def _msd_rmsd_entries(rot, with_msd):
    """Fig. 3: the ensembles with rotation, and the frictionless ones (those at the same
    amplitudes when there are any) for comparison; the inset's phi(t) of the rotating ones."""
    entries, inset = [], []
    amplitudes = {r.params.amplitude for r in rot}
    frictionless = [r for r in with_msd if not r.msd.has_rotation() and r.params.xmu == 0]
    matching = [r for r in frictionless if r.params.amplitude in amplitudes]
    for r in rot + (matching or frictionless):
        m, rotating = r.msd, r.msd.has_rotation()
        kind = "dense" if r.params.dense_start else ("frictional" if rotating else "frictionless")
        entries.append(fg.MSDRMSDEntry(label=r.label, kind=kind, lags=m.lags, waiting_times=m.waiting_times,
                                       msd=m.translational, rmsd=m.curve("rotational") if rotating else None))
        if r in rot and r.phi is not None and PHI_AXIS_DEFINITION in r.phi.mean and m.phi_w is not None:
            inset.append(fg.PhiInset(time=r.phi.time, phi=r.phi.mean[PHI_AXIS_DEFINITION], kind=kind, marker_times=m.waiting_times,
                                     marker_phi=m.phi_w, reference=r.params.start_packing_fraction,
                                     definition=PHI_AXIS_DEFINITION))
    if any(e.kind == "dense" for e in entries):
        refs = [r.params.start_packing_fraction for r in rot if r.params.dense_start]
        if inset and refs and refs[0]:
            inset[0] = dataclasses.replace(inset[0], reference=refs[0])
    return entries, inset or None


def _parameter_points(results):
    """Fig. 4: one point per (ensemble, t_w) with a packing fraction and an MSD at the fixed lag or
    an exponent; (points, fallback). The exponents are those of the fit window; only when no
    ensemble has one there, those of the last decade of lags reached (fallback True), and the
    figure says so."""
    fallback = not any(ex["alpha"] is not None for r in results for ex in r.summary["exponent"])
    key = "exponent_last_decade" if fallback else "exponent"
    points = []
    for r in results:
        gs = r.summary
        for at, ex in zip(gs["msd_at_lag"], gs[key]):
            if at["phi"] is None or (at["mean"] is None and ex["alpha"] is None):
                continue
            points.append(fg.ParameterPoint(
                phi=at["phi"], msd=at["mean"] if at["mean"] is not None else np.nan, msd_error=at["error"],
                alpha=ex["alpha"] if ex["alpha"] is not None else np.nan, alpha_error=ex["alpha_error"],
                gamma=r.params.gamma, frictional=bool(r.params.xmu), window=ex["window"], ensemble=r.index,
                waiting_time=at["waiting_time"]))
    return points, fallback


def _window_label(window) -> str:
    lo, hi = window
    if hi is None:
        return rf"$\Delta t \geq$ {lo:.3g} s"
    return rf"{lo:.3g} s $\leq \Delta t \leq$ {hi:.3g} s"


def _profiles(ensembles):
    """Fig. 1b: the first run's solid-fraction profile at the first and last shaking frames."""
    run = ensembles[0].runs[0]
    if not run.data.has_frames:
        return []
    times = run.data.frame_times()
    shaking = np.nonzero(np.isfinite(times) & (times >= 0))[0]
    picks = [int(shaking[0]), int(shaking[-1])] if len(shaking) >= 2 else ([0] if len(times) else [])
    colors = waiting_time_colors(len(picks), "Blues")
    out = []
    for k, c in zip(picks, colors):
        fr = run.data.frames(np.array([k]), fields=())
        pf = PackingFraction().compute(fr.position[0], fr.radius, None if fr.box is None else fr.box[0])
        prof = pf.profile
        floor = prof.bin_edges[0]
        z1, z2 = pf.bulk_range
        out.append(fg.ProfileEntry(
            label=rf"$t$ = {fr.time[0]:.3g} s, $\phi_\mathrm{{bulk}}$ = {pf.bulk:.3f}",
            height=np.asarray(prof.bin_centers) - floor, fraction=prof.solid_fraction, diameter=prof.diameter,
            plateau=(z1 - floor, z2 - floor, pf.bulk), color=c))
    return out


def _field(ensembles, field_frames, field_bins, field_steps=None, notes=None):
    """Fig. 5: the velocity fields of the first frictional run with frames (else any run), averaged
    over the last ``field_frames`` frames, or, with ``field_steps``, over the frames within the
    last ``field_steps`` time steps (run.dt) of the run (the paper: 200 steps)."""
    candidates = [g.runs[0] for g in ensembles if g.params.xmu] + [g.runs[0] for g in ensembles]
    for run in candidates:
        if not run.data.has_frames:
            continue
        n = run.data.n_frames()
        k = max(1, min(int(field_frames), n))
        window = ""
        if field_steps is not None and run.data.config is not None:
            times = run.data.frame_times()
            span = field_steps * run.data.config.run.dt
            k = max(1, int(np.sum(times >= times[-1] - span * (1 + 1e-9))))
            window = f"{field_steps} steps ({span:.3g} s), "
            if k == 1 and notes is not None:
                notes.append(f"velocity fields: the last {field_steps} steps ({span:.3g} s) hold one stored frame "
                             f"(frames every {run.data.config.output.frame_interval:g} s): an instantaneous field; store "
                             f"frames every step at the end for a true {field_steps}-step mean (docs/reproduction.md)")
        fr = run.data.frames(np.arange(n - k, n), fields=("velocity", "angular_velocity"))
        if fr is None or fr.velocity is None:
            continue
        omega = fr.angular_velocity
        if omega is not None and not np.any(omega != 0):
            omega = None
        f = VelocityField(bins=field_bins, subtract="affine").compute(
            fr.position, fr.velocity, omega, fr.container_velocity, None if fr.box is None else fr.box[-1])
        title = f"{run.label}: mean over {window}{k} frames, t = {fr.time[0]:.3g}..{fr.time[-1]:.3g} s"
        return f, title, None
    return None, None, "no stored frames with velocities"
